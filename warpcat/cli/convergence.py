"""``warpcat convergence``: mesh and time-step convergence and the uncertainty of the defaults,
or (--rederive) the uncertainty and the gap derived again from the runs of a results file."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from warpcat.cli import blocks, common, options
from warpcat.design.presets import PRESETS
from warpcat.dynamics.integrators import NAMES as INTEGRATORS
from warpcat.post import en50318 as en
from warpcat.studies.convergence import (
    convergence_study,
    derive,
    render_dt,
    render_gap,
    render_mesh,
    render_second,
    render_uncertainty,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", metavar="FILE.toml")
    p.add_argument("--preset", choices=sorted(PRESETS), default=None)
    p.add_argument("--speeds", type=float, nargs="+", default=list(en.SPEEDS))
    p.add_argument("--integrators", nargs="+", choices=list(INTEGRATORS), default=list(INTEGRATORS))
    p.add_argument(
        "--meshes",
        type=int,
        nargs="+",
        default=[4, 8, 15, 30, 60, 120],
        help="elements between droppers (must include the defaults, 30 and 60)",
    )
    p.add_argument(
        "--dts",
        type=float,
        nargs="+",
        default=[5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5],
        help="Newmark time steps [s] (must include the default 1.25e-4)",
    )
    p.add_argument(
        "--rederive",
        metavar="FILE.json",
        help="recompute the uncertainty and the gap from the runs stored in a results file",
    )
    options.add_results_option(p)


def run(args) -> int:
    if args.rederive:
        data = json.loads(Path(args.rederive).read_text())
        made = data.pop("provenance", {})
        data = derive(data)
        data.setdefault("runs_made_by", made)
    else:
        design, _ = common.load(args)
        data = convergence_study(
            design, speeds=args.speeds, integrators=args.integrators, meshes=args.meshes, newmark_dts=args.dts
        )
    if args.rederive:
        name = Path(args.rederive).stem  # the file it read: a preset's study keeps its name
    elif getattr(args, "preset", None) in (None, "en50318-2002"):
        name = "convergence"
    else:
        name = f"convergence-{args.preset}"
    blocks.save(args, name, data)  # the figures first: a long study is never lost to a table
    renders = (render_mesh, render_dt, render_uncertainty, render_gap)
    if any("second" in r for rows in data["mesh"].values() for r in rows):
        renders += (render_second,)
    for render in renders:
        print(render(data))
        print()
    return 0
