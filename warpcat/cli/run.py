"""``warpcat run``: one run, its EN 50318 table (or one JSON object), and optionally its traces
as CSV, its plot and its rerun recording."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from warpcat.cli import common, options
from warpcat.design.presets import PRESETS
from warpcat.dynamics.batch import run_batch
from warpcat.errors import DesignError
from warpcat.post import en50318 as en
from warpcat.post import spread
from warpcat.post.row import ranges, row, statistics
from warpcat.post.spectrum import plot, run_spectrum
from warpcat.viz.recording import statistics_text


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", choices=sorted(PRESETS), default=None)
    options.add_design_options(p)
    p.add_argument("--speed", type=float, help="pantograph speed [km/h]")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--strict", action="store_true", help="exit status 1 when a quantity is outside its range or the run is flagged"
    )
    p.add_argument("--trace", metavar="OUT.csv", help="write the recorded traces as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="plot the filtered force and its spectrum")
    p.add_argument(
        "--repeats",
        type=int,
        metavar="N",
        help="repeat the run N times under speed perturbations of k x 1e-9 and give each statistic's spread "
        "against its discretisation uncertainty (where contact is lost one run may not decide it)",
    )
    p.add_argument(
        "--pantograph",
        metavar="NAME",
        help="a pantograph model of the library (two-stage-en50318, three-stage-benchmark); the contact "
        "stiffness stays the design's",
    )


def run(args) -> int:
    if args.repeats is not None and args.repeats < 1:
        raise DesignError("--repeats", args.repeats, "must be an integer >= 1")
    design, source = common.load(args)
    design = common.apply(design, args)
    speed = design.run.speed_kmh
    rec = options.recording(args, design, {0: f"{speed:g}_kmh"}, source)
    x0, _ = design.span_range()
    whole = bool(args.trace or args.plot or rec)  # traces and pictures to the line's end; the statistics alike
    snaps = rec.snapshots(x0) if rec else None
    result = run_batch(design, device=args.device, progress=not args.json, snapshots=snaps, whole=whole)
    if not result.ran(0):
        print(f"warpcat: run failed: {result.messages.get(0)}", file=sys.stderr)
        return 2
    flagged = common.warn_flagged(result, [f"{speed:g} km/h"])
    stats = en.run_statistics(result, 0)
    checks = en.check_ranges(stats, speed)
    tables, tol, tables2, tol2 = None, None, None, None
    second = design.run.second_analysis
    if args.repeats is not None and args.repeats > 1:
        tables, tol, tables2, tol2 = repeat_tables(design, speed, source, args.repeats, args.device)
    if args.json:
        bad = None if result.bad_step is None or result.bad_step[0] < 0 else int(result.bad_step[0])
        out = row(result, 0, stats) | {"ranges": ranges(stats, speed), "first_unconverged_step": bad, "design": source}
        out["spectrum"] = run_spectrum(result, 0)
        out["pantographs"] = [pantograph_entry(result, q) for q in range(result.npanto)]
        if second is not None:  # each pantograph's statistics over the second analysis section
            out["second_analysis"] = {
                "start_m": second[0],
                "end_m": second[1],
                "pantographs": [en.section_statistics(result.pantograph(q), 0, *second) for q in range(result.npanto)],
            }
            if tables2 is not None:
                out["second_analysis"]["repeats"] = {"spread": tables2, "uncertainty_from": tol2 and tol2[1]}
        if tables is not None:
            out["repeats"] = {"runs": args.repeats, "perturbation": spread.PERTURBATION, "spread": tables}
        print(json.dumps(out, indent=2))
    else:
        for q in range(result.npanto):
            if result.npanto > 1:
                print(f"pantograph {q + 1} of {result.npanto}, {design.train[q].offset:g} m behind the first:")
            print(en.format_table(speed, stats if q == 0 else en.run_statistics(result.pantograph(q), 0)))
        if second is not None:
            for q in range(result.npanto):
                r = result.pantograph(q)
                who = f", pantograph {q + 1}" if result.npanto > 1 else ""
                title = f"second analysis section {second[0]:g}-{second[1]:g} m{who}, {speed:g} km/h"
                print(en.values_table(title, en.section_statistics(r, 0, *second)))
        print(
            f"integrator {result.integrator}, dt {result.dt:.3g} s, "
            f"{result.mesh.elements_between_droppers} elements between droppers; "
            f"step 3 took {result.wall_s:.1f} s"
        )
    if args.trace:
        write_trace(result, 0, args.trace)
    if args.plot:
        plot(result, 0, args.plot, f"{source}, {speed:g} km/h, {result.integrator}")
        print(f"wrote {args.plot}", file=sys.stderr)
        for q in range(1, result.npanto):  # a train: each trailing pantograph's beside it
            stem = Path(args.plot)
            path = stem.with_name(f"{stem.stem}-pantograph{q + 1}{stem.suffix}")
            title = f"{source}, {speed:g} km/h, {result.integrator}, pantograph {q + 1}"
            plot(result.pantograph(q), 0, path, title)
            print(f"wrote {path}", file=sys.stderr)
    if tables is not None and not args.json:
        print(f"\n{args.repeats} runs, the speed off by k x {spread.PERTURBATION:g} relative:")
        for q, t in enumerate(tables):
            print(f"pantograph {q + 1}:" if len(tables) > 1 else "")
            print(spread.render(t, tol and tol[1]))
        for q, t in enumerate(tables2 or []):
            who = f", pantograph {q + 1}" if len(tables2) > 1 else ""
            print(f"second analysis section {second[0]:g}-{second[1]:g} m{who}:")
            print(spread.render(t, tol2 and tol2[1]))
    elif tables is None and not args.json and lost_contact(result, second):
        print(
            "a pantograph lost contact: one run's extremes may be one draw of a distribution; "
            "--repeats 8 gives each statistic's spread (docs/acceptance.md)",
            file=sys.stderr,
        )
    shown = None
    if rec and tables is not None:  # the statistics panel says what one run decides
        shown = {0: statistics_text(result, 0, source) + "\n\n" + spread_text(args.repeats, tables, tol and tol[1])}
    options.close_recording(rec, result, shown)
    outside = checks is not None and not all(c.passed for c in checks)
    return 1 if (args.strict and (flagged or outside)) else 0


def repeat_tables(design, speed: float, source: str, repeats: int, device: str) -> tuple:
    """The run repeated under perturbations of its speed: (each pantograph's spread table, the
    uncertainty it is set against), and the same over the second analysis section against its
    own (None, None where the design has none)."""
    repeat = run_batch(design, {"speed_kmh": spread.speeds(speed, repeats)}, device=device)
    tol = spread.uncertainty(source, repeat.integrator, speed)
    tables = [spread.spread(spread.repeat_statistics(repeat, q), tol and tol[0]) for q in range(repeat.npanto)]
    second = design.run.second_analysis
    if second is None:
        return tables, tol, None, None
    tol2 = spread.uncertainty(source, repeat.integrator, speed, second=True)
    tables2 = [
        spread.spread(spread.repeat_statistics(repeat, q, second), tol2 and tol2[0]) for q in range(repeat.npanto)
    ]
    return tables, tol, tables2, tol2


def lost_contact(result, second: list[float] | None) -> bool:
    """Whether a pantograph of variant 0 lost contact in the analysis section or the second one."""
    for q in range(result.npanto):
        r = result.pantograph(q)
        if r.n_loss[0] > 0 or (second is not None and en.section_statistics(r, 0, *second)["contact_loss_pct"] > 0):
            return True
    return False


def spread_text(repeats: int, tables: list[dict], where: str | None) -> str:
    """The spread tables of a repeated run, as Markdown."""
    text = f"**{repeats} runs, the speed off by k × {spread.PERTURBATION:g} relative**: what one run decides\n\n"
    for q, t in enumerate(tables):
        text += (f"Pantograph {q + 1}:\n\n" if len(tables) > 1 else "") + spread.render(t, where) + "\n"
    return text


def pantograph_entry(result, q: int) -> dict:
    """Pantograph q's entry of `run --json`: its offset, statistics (the top level's names),
    ranges and spectrum (variant 0)."""
    r = result.pantograph(q)
    stats = en.run_statistics(r, 0)
    checks = en.check_ranges(stats, float(r.speed_kmh[0]))
    return (
        {"pantograph": q + 1, "offset_m": float(result.design.train[q].offset)}
        | {"static_contact_force_N": float(r.static_contact_force[0])}
        | statistics(stats)
        | {
            "en50318_pass": None if checks is None else all(c.passed for c in checks),
            "ranges": ranges(stats, float(r.speed_kmh[0])),
            "spectrum": run_spectrum(r, 0),
        }
    )


def write_trace(result, v: int, path: str) -> None:
    """CSV of one variant's record: time, the first pantograph's position, its contact force
    raw/filtered, every stage of the train, and each trailing pantograph's force raw/filtered."""
    n = result.nrec(v)
    fs, cut = 1.0 / result.record_dt, result.design.run.filter_hz
    filt = en.lowpass(result.fc[v, :n], fs, cut)
    x = result.sample_x(v)
    ns = result.panto.shape[2]
    more = [result.pantograph(q).fc[v, :n] for q in range(1, result.npanto)]
    more_filt = [en.lowpass(f, fs, cut) for f in more]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["t_s", "x_m", "contact_force_N", "contact_force_filtered_N"]
            + [f"stage{k}_y_m" for k in range(ns)]
            + [f"pantograph{q + 2}_{c}" for q in range(len(more)) for c in ("contact_force_N", "filtered_N")]
        )
        for j in range(n):
            w.writerow(
                [f"{(j + 0.5) * result.record_dt:.6f}", f"{x[j]:.4f}", f"{result.fc[v, j]:.4f}", f"{filt[j]:.4f}"]
                + [f"{result.panto[v, j, k]:.6f}" for k in range(ns)]
                + [f"{series[j]:.4f}" for pair in zip(more, more_filt) for series in pair]
            )
