"""Results files: every table in the README and docs/ is rendered from a JSON file that a command wrote.

A study command (``warpcat validate``, ``convergence``, ``sensitivity``, ``bench``,
``formfind-study``) given ``--results DIR`` writes ``DIR/NAME.json`` (the figures and how they
were obtained) and one Markdown file per table, ``DIR/BLOCK.md``, rendered by the functions it
is given: the table of blocks, their results files and their render functions is the command
layer's (warpcat.cli.blocks), and ``warpcat docs`` copies the tables into README.md and
docs/*.md. This module imports nothing of warpcat above it.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
from collections.abc import Callable, Mapping
from pathlib import Path

from warpcat import __version__
from warpcat.errors import DesignError

RESULTS_DIR = Path(__file__).resolve().parents[2] / "results"
"""The results files of the README (a checkout's top-level results/ folder)."""

Render = Callable[[dict], str]
"""A block's render function: the data of its results file -> the block's Markdown."""


def git_commit() -> str | None:
    """The commit of the source tree warpcat runs from (`-dirty` with changes), or None when
    it is not a git checkout."""
    try:
        return (
            subprocess.run(
                ["git", "describe", "--always", "--dirty"],
                capture_output=True,
                text=True,
                cwd=Path(__file__).parent,
                timeout=10,
            ).stdout.strip()
            or None
        )
    except (OSError, subprocess.SubprocessError):
        return None


def provenance(command: str) -> dict:
    """How a results file was made: command, time, version, commit, machine."""
    commit = git_commit()
    return {
        "command": command,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "warpcat": __version__,
        "commit": commit,
        "python": platform.python_version(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "processor": processor(),
    }


def processor() -> str | None:
    """The CPU's model name (timings differ between processors of the same machine kind)."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def command_line() -> str:
    """The command that is running, as a user would type it."""
    return "warpcat " + " ".join(sys.argv[1:]) if sys.argv and sys.argv[0].endswith("warpcat") else " ".join(sys.argv)


def save(
    directory: str | Path,
    name: str,
    data: dict,
    *,
    blocks: Mapping[str, Render] | None = None,
    command: str | None = None,
) -> list[Path]:
    """Write NAME.json and the Markdown blocks rendered from it into `directory`, BLOCK.md for
    each `blocks` entry BLOCK -> render function (in that order); returns the paths written."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    data = {"provenance": provenance(command or command_line()), **data}
    path = d / f"{name}.json"
    path.write_text(json.dumps(data, indent=1, allow_nan=True) + "\n")
    written = [path]
    for block, fn in (blocks or {}).items():
        md = d / f"{block}.md"
        md.write_text(markdown(fn, data))
        written.append(md)
    return written


def load(name: str, directory: str | Path = RESULTS_DIR) -> dict:
    """The data of results file NAME.json (DesignError naming the command that writes it when
    it is missing)."""
    path = Path(directory) / f"{name}.json"
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise DesignError(
            "results",
            str(path),
            f"not found; a study command writes it (see docs/performance.md: --results {Path(directory).name})",
        ) from None


def markdown(fn: Render, data: dict) -> str:
    """A block's text as written into BLOCK.md and between a page's markers: `fn(data)` ending
    in one newline."""
    return fn(data).rstrip() + "\n"


def render(fn: Render, name: str, directory: str | Path = RESULTS_DIR) -> str:
    """Markdown of a block rendered by `fn` from results file NAME.json in `directory`."""
    return markdown(fn, load(name, directory))


def fmt(x: float, digits: int = 2) -> str:
    """A figure for a table: fixed digits, a real minus sign."""
    return f"{x:.{digits}f}".replace("-", "−")
