"""The checks every option and field goes through: one wording of each rule, so that a bad
value anywhere is refused the same way, naming the field (or option), the value and the
allowed range."""

from __future__ import annotations

import errno
import math
import tempfile
from pathlib import Path

from warpcat.errors import DesignError, describe_os_error


def is_int(value) -> bool:
    """A whole number (not a bool)."""
    return isinstance(value, int) and not isinstance(value, bool)


def check_count(field: str, value, low: int = 1, each: bool = False) -> int:
    """An integer >= low (`each`: one of several values given for the field)."""
    if not (is_int(value) and value >= low):
        raise DesignError(field, value, ("each " if each else "") + f"must be an integer >= {low}")
    return value


def check_int_range(field: str, value, low: int, high: int) -> int:
    """An integer low..high."""
    if not (is_int(value) and low <= value <= high):
        raise DesignError(field, value, f"must be an integer {low}..{high}")
    return value


def check_positive(field: str, value, unit: str) -> float:
    """A finite number > 0 [unit]."""
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0):
        raise DesignError(field, value, f"must be a finite number > 0 {unit}".rstrip())
    return value


def check_between(field: str, value, unit: str = "", *, above=None, at_least=None, below=None, at_most=None) -> float:
    """A finite number [unit] within the bounds given: > above or >= at_least, < below or <= at_most
    (none given: any finite number)."""
    low = above if above is not None else at_least
    high = below if below is not None else at_most
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (above is None or value > above) and (at_least is None or value >= at_least)
    ok = ok and (below is None or value < below) and (at_most is None or value <= at_most)
    if not ok:
        if low is not None and high is not None:
            rng = f"in {'(' if above is not None else '['}{low:g}, {high:g}{')' if below is not None else ']'}"
        elif low is not None:
            rng = f"{'>' if above is not None else '>='} {low:g}"
        elif high is not None:
            rng = f"{'<' if below is not None else '<='} {high:g}"
        else:
            rng = ""
        raise DesignError(field, value, " ".join(w for w in ("must be a finite number", rng, unit) if w))
    return value


def check_choice(field: str, value, choices: tuple) -> str:
    """One of `choices`."""
    if value not in choices:
        raise DesignError(field, value, f"must be one of {choices}")
    return value


def check_nonnegative(field: str, value, unit: str) -> float:
    """A finite number >= 0 [unit]."""
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value >= 0):
        raise DesignError(field, value, f"must be a finite number >= 0 {unit}".rstrip())
    return value


def _probe(directory: Path) -> str | None:
    """Why a file cannot be made in `directory` (None: it can): a file is made and removed, so
    that a read-only file system or a full quota is found even by root."""
    try:
        with tempfile.NamedTemporaryFile(dir=directory, prefix=".warpcat-check-"):
            pass
    except OSError as e:
        return "no file can be made there" if e.errno == errno.ENOENT else describe_os_error(e)
    return None


def check_writable_file(option: str, path) -> None:
    """An output file: its directory exists and takes a new file, and it is not a directory."""
    p = Path(path)
    if p.is_dir():
        raise DesignError(option, str(path), "is a directory; give a file name")
    if not p.parent.is_dir():
        raise DesignError(option, str(path), f"must be in an existing directory ({p.parent} does not exist)")
    why = _probe(p.parent)
    if why is not None:
        raise DesignError(option, str(path), f"cannot be written: {why} in {p.parent}")


def check_writable_dir(option: str, path) -> None:
    """An output directory: it, or the nearest directory above it that exists, takes a new file."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise DesignError(option, str(path), "is a file; give a directory")
    here = p
    while not here.exists():
        here = here.parent
    why = _probe(here)
    if why is not None:
        raise DesignError(option, str(path), f"cannot be written: {why} in {here}")
