"""``warpcat optimise``: optimise a line's dropper lengths, pre-sag and tensions for its contact
force (resumable), or (--check-gradient) compare its gradient with central differences."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from warpcat.campaigns.lock import DirectoryLock
from warpcat.cli import blocks
from warpcat.optimise import spec as ospec
from warpcat.optimise.driver import Optimisation, check_gradient
from warpcat.optimise.outputs import write_outputs


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE.toml", help="the optimisation file")
    p.add_argument("--out", metavar="DIR", help="its directory (default optimise/NAME); rerunning resumes it")
    p.add_argument(
        "--check-gradient",
        action="store_true",
        help="only compare the gradient with central differences at two other step sizes",
    )
    p.add_argument("--no-rrd", action="store_true", help="no rerun recording of nominal against optimised")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--results", metavar="DIR", help="also write the summary as a results file (docs tables)")


def _log(m: str) -> None:
    print(m, file=sys.stderr)


def run(args) -> int:
    spec = ospec.load(args.file)
    out = Path(args.out or f"optimise/{spec.name}")
    with DirectoryLock(out, command="warpcat optimise"):
        if args.check_gradient:
            data = check_gradient(spec, log=_log)
            (out / "gradient-check.json").write_text(json.dumps(data, indent=1))
            blocks.save(args, f"gradient-check-{spec.name}", data)
            return 0
        opt = Optimisation(spec, out, log=_log, progress=not args.quiet)
        summary = opt.run()
        summary = write_outputs(opt.problem, summary, out, log=_log, rrd=not args.no_rrd)
        blocks.save(args, f"optimise-{spec.name}", summary)
        if args.results:  # the pictures beside the results file, for the docs
            plots = Path(args.results) / "plots"
            plots.mkdir(parents=True, exist_ok=True)
            for png in ("objective", "traces", "robustness"):
                if (out / f"{png}.png").exists():
                    shutil.copyfile(out / f"{png}.png", plots / f"optimise-{spec.name}-{png}.png")
        print(
            f"optimise: {spec.objective} {summary['f0']:.5g} -> {summary['f']:.5g}; "
            f"{out / 'optimised.toml'}, {out / 'report.md'}"
        )
    return 0
