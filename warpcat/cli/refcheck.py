"""``warpcat refcheck``: the kernels against the float64 references on a preset, every pantograph."""

from __future__ import annotations

import argparse
import sys

from warpcat.checks import check_count
from warpcat.cli import blocks, options
from warpcat.design.presets import PRESETS
from warpcat.studies.reference_check import check, render


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", choices=sorted(PRESETS), default="line-55m-double")
    p.add_argument(
        "--steps", type=int, default=16000, help="steps of each integrator (Newmark 0.25 ms, explicit its stable step)"
    )
    options.add_results_option(p)


def run(args) -> int:
    check_count("--steps", args.steps)
    data = check(args.preset, steps=args.steps, log=lambda line: print(line, file=sys.stderr))
    blocks.save(args, f"refcheck-{args.preset}", data)
    print(render(data))
    return 0
