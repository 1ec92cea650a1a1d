"""One reader for the tables of TOML input files: designs, campaigns and optimisations.

A table is read key by key. A key it does not allow is refused with the closest allowed name and
the list of allowed keys; a value's type is checked before its range (a boolean is never a
number, nor is a string), and the range is worded as warpcat.checks words it, with its unit.
Every refusal is a DesignError naming the dotted field, e.g.
``bounds.presag_mm[1] = True: true is a boolean; must be a number [mm]``.
"""

from __future__ import annotations

import difflib
import json

from warpcat.checks import check_between, check_choice, check_count, check_int_range, is_int
from warpcat.errors import DesignError


def dotted(where: str, key) -> str:
    """The dotted field of `key` in the table at `where` ('' for the top of the file)."""
    return f"{where}.{key}" if where else str(key)


def spelled(value) -> str:
    """The value as a TOML file spells it: true, "20", 1.5, [0, 1]."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(spelled(v) for v in value) + "]"
    return repr(value)


def kind_of(value) -> str:
    """What a TOML value is, in words: a boolean, a string, an integer, a number, a list, a table."""
    if isinstance(value, bool):
        return "a boolean"
    for tp, words in ((str, "a string"), (int, "an integer"), (float, "a number"), (list, "a list"), (dict, "a table")):
        if isinstance(value, tp):
            return words
    return f"a {type(value).__name__}"


def type_error(field: str, value, wanted: str, unit: str = "") -> DesignError:
    """The refusal of a value of the wrong type: `"20" is a string; must be a number [mm]`."""
    given = "is a table" if isinstance(value, dict) else f"{spelled(value)} is {kind_of(value)}"
    return DesignError(field, value, f"{given}; must be {wanted}" + (f" [{unit}]" if unit else ""))


def refuse_unknown(table: dict, allowed, where: str, retired: dict | None = None) -> None:
    """Refuse a key of `table` that is not in `allowed`, naming the closest allowed key and the
    allowed list; `retired` maps a dotted field that files once had to what to do instead."""
    allowed = list(allowed)
    for key in table:
        field = dotted(where, key)
        if retired and field in retired:
            raise DesignError(field, table[key], retired[field])
        if key not in allowed:
            near = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.0)
            raise DesignError(
                field,
                table[key],
                f"unknown key; allowed: {allowed}" + (f"; did you mean '{near[0]}'?" if near else ""),
            )


def number(field: str, value, unit: str = "", *, finite: bool = True, **bounds) -> float:
    """A number [unit] as a float (an integer is taken; a boolean or a string is refused by its
    type), finite and within `bounds` (above, at_least, below, at_most: warpcat.checks.check_between).
    `finite=False` and no bounds: the type alone is checked (the range is the design's own check)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise type_error(field, value, "a number", unit)
    if finite or bounds:
        check_between(field, value, unit, **bounds)
    return float(value)


def integer(field: str, value, low: int | None = None, high: int | None = None) -> int:
    """An integer (a boolean, a string or a number with a fraction part is refused by its type),
    low..high (high None: >= low)."""
    if not is_int(value):
        raise type_error(field, value, "an integer")
    if low is not None and high is not None:
        return check_int_range(field, value, low, high)
    if low is not None:
        return check_count(field, value, low)
    return value


def boolean(field: str, value) -> bool:
    """true or false."""
    if not isinstance(value, bool):
        raise type_error(field, value, "true or false")
    return value


def string(field: str, value, choices: tuple | None = None) -> str:
    """A string, one of `choices` when given."""
    if not isinstance(value, str):
        raise type_error(field, value, "a string" if choices is None else f"one of {choices}")
    if choices is not None:
        check_choice(field, value, tuple(choices))
    return value


class Table:
    """One table of a TOML file, its keys checked against `allowed` (refuse_unknown) and its values
    read by type; `where` is its dotted name ('' at the top of the file), `what` the words of the
    refusal of a value that is not a table."""

    def __init__(self, data, where: str, allowed, what: str = "must be a TOML table", retired: dict | None = None):
        if not isinstance(data, dict):
            raise DesignError(where or "FILE", data, what)
        refuse_unknown(data, allowed, where, retired)
        self.data = data
        self.where = where

    def __contains__(self, key: str) -> bool:
        return key in self.data

    def __bool__(self) -> bool:
        return bool(self.data)

    def field(self, key: str) -> str:
        """The dotted field of `key`."""
        return dotted(self.where, key)

    def get(self, key: str, default=None):
        """The value at `key` as the file gives it (default when absent)."""
        return self.data.get(key, default)

    def table(self, key: str, allowed, what: str = "must be a TOML table") -> Table:
        """The sub-table at `key` (an empty one when absent)."""
        return Table(self.data.get(key, {}), self.field(key), allowed, what)

    def number(self, key: str, default, unit: str = "", **bounds) -> float:
        """The number at `key` [unit] (default when absent), finite and within `bounds` (number)."""
        return default if key not in self.data else number(self.field(key), self.data[key], unit, **bounds)

    def integer(self, key: str, default, low: int | None = None, high: int | None = None) -> int:
        """The integer at `key` (default when absent), low..high."""
        return default if key not in self.data else integer(self.field(key), self.data[key], low, high)

    def boolean(self, key: str, default) -> bool:
        """true or false at `key` (default when absent)."""
        return default if key not in self.data else boolean(self.field(key), self.data[key])

    def string(self, key: str, default, choices: tuple | None = None) -> str:
        """The string at `key` (default when absent), one of `choices` when given."""
        return default if key not in self.data else string(self.field(key), self.data[key], choices)
