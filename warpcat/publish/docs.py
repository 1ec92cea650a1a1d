"""``warpcat report``: copy the tables rendered from the results files into README.md and the
pages of docs/.

A generated block in a page reads

    <!-- results:BLOCK -->
    ... generated, do not edit ...
    <!-- /results:BLOCK -->

and everything between the markers is replaced by ``results.render(BLOCK)``. This module
imports every module that registers a renderer, so it sits above the studies and campaigns.
"""

from __future__ import annotations

import re
from pathlib import Path

from warpcat.campaigns import report as _campaign_report  # noqa: F401  (registers renderers)
from warpcat.optimise import outputs as _optimise  # noqa: F401
from warpcat.publish import results as res
from warpcat.studies import assumptions as _assumptions  # noqa: F401
from warpcat.studies import bench as _bench  # noqa: F401
from warpcat.studies import convergence as _convergence  # noqa: F401
from warpcat.studies import formfind as _formfind  # noqa: F401
from warpcat.studies import reference_check as _reference_check  # noqa: F401
from warpcat.studies import rerun_cost as _rerun_cost  # noqa: F401
from warpcat.studies import sensitivity as _sensitivity  # noqa: F401
from warpcat.studies import train_cost as _train_cost  # noqa: F401
from warpcat.studies import validation as _validation  # noqa: F401

BLOCK = re.compile(r"(<!-- results:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /results:(?P=name) -->)", re.S)
ROOT = res.RESULTS_DIR.parent
"""The checkout whose README.md and docs/ hold the generated blocks."""


def pages(root: str | Path = ROOT) -> list[Path]:
    """The pages with generated blocks: README.md and docs/*.md."""
    root = Path(root)
    return [root / "README.md"] + sorted((root / "docs").glob("*.md"))


def blocks(text: str) -> list[str]:
    """Names of the generated blocks in a page's text, in order."""
    return [m.group("name") for m in BLOCK.finditer(text)]


def refresh(text: str, directory: str | Path = res.RESULTS_DIR) -> str:
    """`text` with every generated block rendered anew from the results files in `directory`."""

    def sub(m):
        return m.group(1) + res.render(m.group("name"), directory) + m.group(4)

    return BLOCK.sub(sub, text)


def stale_blocks(page: str | Path, directory: str | Path = res.RESULTS_DIR) -> list[str]:
    """Blocks of a page whose text differs from what their results files render."""
    text = Path(page).read_text()
    return [m.group("name") for m in BLOCK.finditer(text) if m.group("body") != res.render(m.group("name"), directory)]


def update(page: str | Path, directory: str | Path = res.RESULTS_DIR) -> list[str]:
    """Rewrite a page's generated blocks; returns the names of those that changed."""
    stale = stale_blocks(page, directory)
    if stale:
        p = Path(page)
        p.write_text(refresh(p.read_text(), directory))
    return stale
