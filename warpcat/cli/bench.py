"""``warpcat bench``: variant-steps per second, setup time and memory for batch sizes,
integrators and cases; with --rerun-cost or --train-cost only that measurement."""

from __future__ import annotations

import argparse
import json
import os
import re
import sys

from warpcat.cli import blocks, common, options
from warpcat.errors import DesignError
from warpcat.publish.results import command_line, provenance
from warpcat.studies import rerun_cost, train_cost
from warpcat.studies.bench import bench, check_options, full_run_name, render


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", metavar="FILE.toml", help="a design file (default: the preset)")
    p.add_argument(
        "--batches", type=int, nargs="+", default=None, help="batch sizes (default 1 16 256 1024, +10000 on a GPU)"
    )
    p.add_argument("--steps", type=int, default=200, help="time steps per measurement (default 200)")
    p.add_argument(
        "--integrators", nargs="+", default=None, metavar="NAME", help="newmark and/or explicit (default both)"
    )
    p.add_argument(
        "--cases",
        nargs="+",
        default=None,
        metavar="CASE",
        help="speed-spread (speeds 200..300 km/h over the batch) and/or monte-carlo (dropper-length "
        "errors N(0, 5 mm), 250 km/h) (default both)",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=os.cpu_count() or 1,
        help=f"CPU threads a batch is split over (default all cores: {os.cpu_count() or 1})",
    )
    p.add_argument("--device", default="cpu")
    p.add_argument("--no-reference", action="store_true", help="skip the SciPy reference")
    p.add_argument(
        "--rerun-cost",
        action="store_true",
        help="only the cost of a rerun recording of the reference run: time and size, with and without "
        "geometry (results file rerun-cost)",
    )
    p.add_argument(
        "--train-cost",
        action="store_true",
        help="only the cost per variant-step of line-55m (20 spans) with one and two pantographs against the "
        "reference line (results file train-cost)",
    )
    p.add_argument(
        "--full-run",
        action="store_true",
        help="run every variant until its answer is complete instead of --steps (results file "
        "bench-full-INTEGRATOR; bench-full for both)",
    )
    p.add_argument("--no-ceiling", action="store_true", help="skip the plain-C ceiling")
    p.add_argument(
        "--name",
        metavar="NAME",
        help="results file NAME.json (default bench, or bench-full-INTEGRATOR with --full-run; "
        "the README's 10 000-variant memory check: bench-10000)",
    )
    p.add_argument("--json", action="store_true", help="print the results file (JSON) instead of the tables")
    options.add_results_option(p)


def _log(line: str) -> None:
    print(line, file=sys.stderr)


def run(args) -> int:
    if args.train_cost:
        data = train_cost.measure(log=_log)
        blocks.save(args, "train-cost", data)
        print(json.dumps(data, indent=1) if args.json else train_cost.render(data))
        return 0
    if args.rerun_cost:
        design, _ = common.load(args)
        data = rerun_cost.measure(design, log=_log)
        blocks.save(args, "rerun-cost", data)
        print(json.dumps(data, indent=1) if args.json else rerun_cost.render(data))
        return 0
    steps = None if args.full_run else args.steps
    if args.name is not None and not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", args.name):
        raise DesignError("--name", args.name, "must be a file name of letters, digits, '_', '.' and '-'")
    check_options(args.batches, steps, args.threads, args.cases, args.integrators)  # before loading
    design, _ = common.load(args)
    data = bench(
        design,
        batches=args.batches,
        steps=steps,
        device=args.device,
        reference=not args.no_reference,
        threads=args.threads,
        cases=args.cases,
        integrators=args.integrators,
        log=_log,
        with_ceiling=not args.no_ceiling,
    )
    name = args.name or (full_run_name(data["integrators"]) if args.full_run else "bench")
    blocks.save(args, name, data)  # the figures first
    stamped = {"provenance": provenance(command_line()), **data}  # the processor, as the results file has it
    if args.json:
        print(json.dumps(stamped, indent=1, allow_nan=False))
    else:
        print(render(stamped))
    return 0
