"""The generated blocks of README.md and docs/*.md: which results file and which render
function make each (BLOCKS), the study commands' ``--results DIR``, and ``warpcat docs``'s copy
of the tables into the pages.

A generated block in a page reads

    <!-- results:BLOCK -->
    ... generated, do not edit ...
    <!-- /results:BLOCK -->

and everything between the markers is replaced by the Markdown that BLOCK's render function
makes from its results file.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from warpcat.campaigns import report as campaign_report
from warpcat.optimise import outputs as optimise_outputs
from warpcat.publish import results as res
from warpcat.studies import (
    acceptance,
    assumptions,
    bench,
    convergence,
    formfind,
    reference_check,
    rerun_cost,
    sensitivity,
    train_cost,
    validation,
)

_LINE = convergence.SECOND_LINE
_SECTIONS = convergence.SECTIONS_LINE

BLOCKS: dict[str, tuple[str, res.Render]] = {
    "validation-newmark": ("validation-newmark", validation.render_newmark),
    "validation-explicit": ("validation-explicit", validation.render_explicit),
    "convergence-mesh": ("convergence", convergence.render_mesh),
    "convergence-dt": ("convergence", convergence.render_dt),
    "convergence-uncertainty": ("convergence", convergence.render_uncertainty),
    "convergence-gap": ("convergence", convergence.render_gap),
    f"{_LINE}-convergence-mesh": (f"convergence-{_LINE}", convergence.render_mesh),
    f"{_LINE}-convergence-dt": (f"convergence-{_LINE}", convergence.render_dt),
    f"{_LINE}-convergence-uncertainty": (f"convergence-{_LINE}", convergence.render_uncertainty),
    f"{_SECTIONS}-convergence-overlap": (f"convergence-{_SECTIONS}", convergence.render_second),
    "assumptions": ("sensitivity", assumptions.render),
    "sensitivity": ("sensitivity", sensitivity.render),
    "formfind-runs": ("formfind", formfind.render_runs),
    "formfind-gradient": ("formfind", formfind.render_gradient),
    "formfind-linear": ("formfind", formfind.render_linear),
    **{
        name: (name, bench.render)
        for name in ("bench", "bench-10000", "bench-xeon", "bench-epyc-avx2", "bench-zen5")
        + ("bench-full", "bench-full-explicit", "bench-full-newmark")
    },
    "rerun-cost": ("rerun-cost", rerun_cost.render),
    "train-cost": ("train-cost", train_cost.render),
    **{f"refcheck-{p}": (f"refcheck-{p}", reference_check.render) for p in reference_check.PRESETS},
    **{f"campaign-{c}": (f"campaign-{c}", campaign_report.render_block) for c in campaign_report.SHIPPED},
    **{f"optimise-{o}": (f"optimise-{o}", optimise_outputs.tables) for o in optimise_outputs.SHIPPED},
    "gradient-check-en50318-250": ("gradient-check-en50318-250", optimise_outputs.render_gradient_check),
    **{f"assess-{a}": (f"assess-{a}", acceptance.render) for a in acceptance.SHIPPED},
    "criteria-table": (f"assess-{acceptance.SHIPPED[0]}", acceptance.render_table),
    "acceptance-dropper_tolerance_mc": ("campaign-dropper_tolerance_mc", campaign_report.render_acceptance),
}
"""Block name -> (results file name, function rendering the block from that file's data)."""

MARKERS = re.compile(r"(<!-- results:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /results:(?P=name) -->)", re.S)
ROOT = res.RESULTS_DIR.parent
"""The checkout whose README.md and docs/ hold the generated blocks."""


def of_file(name: str) -> dict[str, res.Render]:
    """The blocks rendered from results file NAME.json: block name -> render function."""
    return {block: fn for block, (source, fn) in BLOCKS.items() if source == name}


def save(args, name: str, data: dict) -> None:
    """With --results DIR: write the results file NAME.json and its tables there."""
    if args.results:
        for path in res.save(args.results, name, data, blocks=of_file(name)):
            print(f"wrote {path}", file=sys.stderr)


def render(block: str, directory: str | Path = res.RESULTS_DIR) -> str:
    """Markdown of block `block` from its results file in `directory`."""
    name, fn = BLOCKS[block]
    return res.render(fn, name, directory)


def pages(root: str | Path = ROOT) -> list[Path]:
    """The pages with generated blocks: README.md and docs/*.md."""
    root = Path(root)
    return [root / "README.md"] + sorted((root / "docs").glob("*.md"))


def block_names(text: str) -> list[str]:
    """Names of the generated blocks in a page's text, in order."""
    return [m.group("name") for m in MARKERS.finditer(text)]


def refresh(text: str, directory: str | Path = res.RESULTS_DIR) -> tuple[str, list[str]]:
    """`text` with every generated block rendered anew from the results files in `directory`, and
    the names of the blocks whose text changed."""
    stale = []

    def sub(m):
        body = render(m.group("name"), directory)
        if body != m.group("body"):
            stale.append(m.group("name"))
        return m.group(1) + body + m.group(4)

    return MARKERS.sub(sub, text), stale


def stale_blocks(page: str | Path, directory: str | Path = res.RESULTS_DIR) -> list[str]:
    """Blocks of a page whose text differs from what their results files render."""
    return refresh(Path(page).read_text(), directory)[1]


def update(page: str | Path, directory: str | Path = res.RESULTS_DIR) -> list[str]:
    """Rewrite a page's generated blocks (each rendered once); returns the names of those that
    changed."""
    p = Path(page)
    text, stale = refresh(p.read_text(), directory)
    if stale:
        p.write_text(text)
    return stale
