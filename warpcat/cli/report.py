"""``warpcat report DIR``: a campaign's report.md, plots and summary. Without DIR, the old form of
``warpcat docs``: a note on stderr, then the same."""

from __future__ import annotations

import argparse
import sys

from warpcat.campaigns.report import report_dir
from warpcat.cli import docs


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "campaign",
        nargs="?",
        metavar="DIR",
        help="a campaign directory: write report.md and plots there and print the summary",
    )
    docs.add_arguments(
        p,
        results_help="without DIR: the results files to copy (default results/); with a campaign DIR: also "
        "write the campaign's figures there as campaign-NAME.json (the README's: results)",
    )


def run(args) -> int:
    if args.campaign:
        print(report_dir(args.campaign, args.results))
        return 0
    print("warpcat: note: `warpcat report` without DIR is now `warpcat docs`", file=sys.stderr)
    return docs.run(args)
