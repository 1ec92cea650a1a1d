"""``warpcat sweep``: run a campaign file (grid or Monte Carlo) into a directory, resumable, and
optionally its rerun recording when done."""

from __future__ import annotations

import argparse
import sys

from warpcat.campaigns.files import load
from warpcat.campaigns.runner import describe, sweep
from warpcat.checks import check_count
from warpcat.cli import options
from warpcat.viz.campaign import log_campaign


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE.toml", help="a campaign file, e.g. sweeps/speed_tension.toml")
    p.add_argument("--out", metavar="DIR", help="campaign directory (default campaigns/NAME)")
    p.add_argument(
        "--resume", action="store_true", help="insist on resuming DIR (rerunning the same command resumes anyway)"
    )
    p.add_argument("--retry-failed", action="store_true", help="run the chunks recorded as failed again")
    p.add_argument("--workers", type=int, metavar="N", help="run on a local Dask cluster of N worker processes")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--device", default="cpu", help="Warp device of the runs, e.g. cpu or cuda:0")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--plan", action="store_true", help="print the plan (variants, chunks, estimated time) and stop")
    p.add_argument("--yes", action="store_true", help="start a campaign whose estimate is beyond 24 h")
    g = p.add_argument_group("rerun recording")
    g.add_argument(
        "--rrd",
        nargs="?",
        const="",
        metavar="FILE.rrd",
        help="when done: scatter plots of every variant and full traces of the worst, best and nominal "
        "ones (default file DIR/campaign.rrd)",
    )
    g.add_argument(
        "--rrd-worst",
        type=int,
        default=3,
        metavar="K",
        help="worst variants traced, by sigma and by the actual minimum (default 3)",
    )
    g.add_argument("--spawn", action="store_true", help="open the rerun viewer on the campaign when done")
    g.add_argument("--rrd-fps", type=float, default=25.0, metavar="F", help="geometry frames per simulated second")
    g.add_argument(
        "--rrd-window",
        type=float,
        default=150.0,
        metavar="M",
        help="width of the wire view around the pantograph [m]; 0: the whole line",
    )
    g.add_argument(
        "--rrd-vscale", type=float, default=None, metavar="K", help="vertical exaggeration (default: fills the panel)"
    )
    options.add_run_in_option(g)


def run(args) -> int:
    if args.rrd is not None or args.spawn:
        options.geometry_settings(args)  # refused before the campaign runs
        check_count("--rrd-worst", args.rrd_worst, low=0)
    s = sweep(
        args.file,
        args.out,
        resume=args.resume,
        workers=args.workers,
        scheduler=args.scheduler,
        device=args.device,
        retry_failed=args.retry_failed,
        progress=not args.quiet,
        plan=True,
        plan_only=args.plan,
        yes=args.yes,
    )
    if s.planned:
        return 0
    print(describe(s))
    if args.rrd is not None or args.spawn:
        path = (args.rrd or str(s.out / "campaign.rrd")) if args.rrd is not None else None
        settings = options.geometry_settings(args)
        written = log_campaign(s.out, load(args.file), path, k=args.rrd_worst, spawn=args.spawn, settings=settings)
        if written is not None:
            print(f"wrote {written} ({written.stat().st_size / 1e6:.1f} MB)", file=sys.stderr)
    return 0 if s.complete and not s.failed else 1
