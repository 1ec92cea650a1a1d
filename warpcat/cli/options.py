"""Options that several commands share: the design and run options, the rerun recording and
--results, and the reading of the --rrd-* options into a recording."""

from __future__ import annotations

import argparse
import sys

from warpcat.dynamics.integrators import NAMES as INTEGRATORS
from warpcat.errors import DesignError
from warpcat.viz.geometry import GeometrySettings
from warpcat.viz.recording import Recording


def add_design_options(p: argparse.ArgumentParser) -> None:
    """--design, --integrator, --dt, --elements, --device and the rerun recording."""
    p.add_argument("--design", metavar="FILE.toml", help="a design file (default: the preset)")
    p.add_argument("--integrator", choices=list(INTEGRATORS), help="time integrator")
    p.add_argument("--dt", type=float, help="time step [s] (default: the integrator's)")
    p.add_argument("--elements", type=int, help="elements between droppers (default: the integrator's)")
    p.add_argument("--device", default="cpu", help="Warp device, e.g. cpu or cuda:0")
    add_rerun_options(p)


def add_rerun_options(p: argparse.ArgumentParser) -> None:
    """The rerun recording of one batch: --rrd, --spawn and the --rrd-* geometry settings."""
    g = p.add_argument_group("rerun recording")
    g.add_argument("--rrd", metavar="FILE.rrd", help="log traces, wire geometry and statistics to a rerun recording")
    g.add_argument("--spawn", action="store_true", help="open the rerun viewer and stream the run to it live")
    g.add_argument(
        "--rrd-fps", type=float, default=25.0, metavar="F", help="geometry frames per simulated second (default 25)"
    )
    g.add_argument(
        "--rrd-window",
        type=float,
        default=150.0,
        metavar="M",
        help="width of the wire view around the pantograph [m]; 0: the whole line (default 150)",
    )
    g.add_argument(
        "--rrd-vscale",
        type=float,
        default=None,
        metavar="K",
        help="vertical exaggeration of the wire view (default: the one that fills the panel, e.g. 20 for 150 m)",
    )
    add_run_in_option(g)


def add_run_in_option(g) -> None:
    """--rrd-run-in: the recording's position timeline from the run's start."""
    g.add_argument(
        "--rrd-run-in",
        action="store_true",
        help="keep the run-in on the position timeline: the viewer opens at the run's start "
        "(default: at the analysis section; the run-in is on the time timeline)",
    )


def add_results_option(p: argparse.ArgumentParser) -> None:
    """--results DIR of a study command."""
    p.add_argument(
        "--results",
        metavar="DIR",
        help="write the results file (JSON) and its Markdown tables into DIR (the README's: results/)",
    )


def recording(args, design, labels: dict[int, str], source: str | None = None) -> Recording | None:
    """The rerun Recording asked for on the command line (--rrd and/or --spawn) of the design
    `source` (preset name or file), or None."""
    if not (args.rrd or args.spawn):
        return None
    return Recording(
        labels, path=args.rrd, spawn=args.spawn, settings=geometry_settings(args), design=design, source=source
    )


def geometry_settings(args) -> GeometrySettings:
    """The --rrd-* options, checked (an error names the option)."""
    settings = GeometrySettings(
        fps=args.rrd_fps, window_m=args.rrd_window, vscale=args.rrd_vscale, run_in=args.rrd_run_in
    )
    try:
        settings.check()
    except DesignError as e:
        raise DesignError("--" + e.field.replace("_", "-"), e.value, e.allowed) from None
    return settings


def close_recording(rec: Recording | None, result, tables: dict[int, str] | None = None) -> None:
    """Log the batch's result into the recording and close it (naming the file written)."""
    if rec is None:
        return
    rec.log_result(result, tables)
    rec.close()
    if rec.path is not None:
        print(f"wrote {rec.path} ({rec.path.stat().st_size / 1e6:.1f} MB)", file=sys.stderr)
