"""``warpcat docs``: copy the tables rendered from the results files into README.md and the pages
of docs/ (the blocks and their render functions: warpcat.cli.blocks); with --check only compare
them."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from warpcat.cli import blocks
from warpcat.publish.results import RESULTS_DIR

RESULTS_HELP = "the results files to copy (default results/)"
"""The help of `warpcat docs --results`."""


def add_arguments(p: argparse.ArgumentParser, results_help: str = RESULTS_HELP) -> None:
    """--page, --results and --check (`warpcat report` says what its --results means with a DIR)."""
    p.add_argument(
        "--page",
        action="append",
        metavar="FILE.md",
        help="only this page (repeatable; default: README.md and docs/*.md)",
    )
    p.add_argument("--results", metavar="DIR", help=results_help)
    p.add_argument(
        "--check", action="store_true", help="exit status 1 when a page differs from what the results files render"
    )


def run(args) -> int:
    results = args.results or str(RESULTS_DIR)
    targets = [Path(p) for p in args.page] if args.page else blocks.pages()
    if args.check:
        stale = [(page, name) for page in targets for name in blocks.stale_blocks(page, results)]
        for page, name in stale:
            print(f"warpcat {args.command}: {page}: block '{name}' differs from {results}", file=sys.stderr)
        return 1 if stale else 0
    for page in targets:
        changed = blocks.update(page, results)
        print(f"{page}: {len(changed)} block(s) rewritten" + (f": {', '.join(changed)}" if changed else ""))
    return 0
