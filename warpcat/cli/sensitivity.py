"""``warpcat sensitivity``: the effect of the assumed inputs and of the modelling assumptions."""

from __future__ import annotations

import argparse

from warpcat.cli import blocks, common, options
from warpcat.studies.sensitivity import render, sensitivity_study


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", metavar="FILE.toml")
    p.add_argument("--elements", type=int, help="elements between droppers (default: the Newmark default)")
    options.add_results_option(p)


def run(args) -> int:
    design, _ = common.load(args)
    data = sensitivity_study(design, elements=common.elements_option(args.elements))
    blocks.save(args, "sensitivity", data)  # the figures first: a long study is never lost to a table
    print(render(data))
    return 0
