"""A campaign in rerun (`warpcat sweep FILE --rrd`): the worst K variants by sigma and by the
actual minimum force, the best one (lowest sigma / Fm) and the nominal one are run again with
full traces and geometry; every variant appears as one point in a scatter of each statistic
against each varied input (per-dropper draws as their rms over the line). Never every trace:
a 1 000-variant campaign gives at most 2 K + 2 traced variants. The module is imported only
when a campaign is recorded, so it imports rerun at its top."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from warpcat.campaigns import compliance
from warpcat.campaigns import files as cp
from warpcat.campaigns.report import _columns, inputs_of
from warpcat.campaigns.runner import read_table
from warpcat.design import paths as fl
from warpcat.design.units import unit
from warpcat.dynamics.batch import run_batch
from warpcat.post import en50318 as en
from warpcat.post.statistics import STATISTICS
from warpcat.viz.frame import bounds, log_frame, scale
from warpcat.viz.geometry import GeometrySettings
from warpcat.viz.recording import REFERENCE, Recording, blueprint_of, label_path, variant_views

SCATTER_STATS = {
    k: STATISTICS[k].short_label
    for k in ("std_N", "sigma_over_fm", "stat_min_N", "min_N", "max_N", "uplift_mm", "contact_loss_pct")
}
"""Statistics drawn against the inputs, with their axis titles (warpcat.post.statistics)."""
PLOT_W, PLOT_H = 100.0, 70.0
"""Scatter plots are drawn in a PLOT_W x PLOT_H box, each axis scaled to its data, with tick
labels in the data's units (rerun's 2D views keep one aspect ratio); y is drawn upward."""
POINT, PICKED = (0, 114, 178), (213, 94, 0)
QUALITY, EN, ACCEPTANCE = (230, 159, 0), (0, 158, 115), (204, 121, 167)
"""The colours of a scatter's limit lines: the quality criteria, the EN 50318:2002 ranges (the
reference model at a tabulated speed) and the acceptance criteria of [acceptance]."""
PER_WORST = 8
"""A campaign traces at most one worst variant by each measure per this many variants."""
SHOWN_IN_MM = (fl.LENGTH_ERROR,)
"""Inputs in metres that users think of in millimetres: drawn in mm."""


def pick(cols: dict, nominal: bool, k: int = 3) -> dict[int, str]:
    """Campaign variant id -> label of the variants to trace: worst k by sigma, worst k by the
    actual minimum, the best by sigma / Fm, and the nominal (sample 0 of grid point 0) when the
    campaign has one. A variant picked for several reasons names them all. A small campaign
    gets fewer worst ones: at most one in PER_WORST variants with statistics (at least one)."""
    ok = np.flatnonzero(np.array([s in ("ok", "not_converged") for s in cols["status"]]))
    k = min(k, max(1, len(ok) // PER_WORST))
    variant = cols["variant"].astype(int)
    roles: dict[int, list[str]] = {}
    if nominal:
        first = ok[(cols["sample"][ok] == 0) & (cols["grid_point"][ok] == 0)]
        if len(first):
            roles.setdefault(int(variant[first[0]]), []).append("nominal")
    if len(ok):
        roles.setdefault(int(variant[ok[np.argmin(cols["sigma_over_fm"][ok])]]), []).append("best_sigma_over_fm")
    for key, order, name in (("std_N", -1, "worst_sigma"), ("min_N", 1, "worst_min_force")):
        for i, r in enumerate(ok[np.argsort(order * cols[key][ok], kind="stable")][:k]):
            roles.setdefault(int(variant[r]), []).append(f"{name}_{i + 1}")
    return {v: "+".join(r) + f"_v{v}" for v, r in roles.items()}


def tick_text(t: float, step: float | None = None) -> str:
    """A tick label: as many decimals as the ticks' step needs (four significant digits without
    one), thousands grouped, no exponent in 1e-3..1e7."""
    if t == 0 or 1e-3 <= abs(t) < 1e7:
        if step is not None:
            digits = max(0, -int(np.floor(np.log10(step) + 1e-9)))
        else:
            digits = max(0, 3 - int(np.floor(np.log10(abs(t))))) if t else 0
        return f"{t:,.{digits}f}".replace(",", " ")
    return f"{t:.3e}"


def nice_ticks(lo: float, hi: float, most: int = 5) -> tuple[np.ndarray, float]:
    """Round ticks covering [lo, hi]: multiples of a step of 1, 2, 2.5 or 5 times a power of ten,
    at most `most` of them, the first at or below lo and the last at or above hi; and the step."""
    if not hi > lo:
        lo, hi = lo - 0.5 * max(abs(lo), 1.0), hi + 0.5 * max(abs(hi), 1.0)
    p = 10.0 ** np.floor(np.log10((hi - lo) / (most - 1)))
    for step in (m * p * d for d in (1.0, 10.0) for m in (1.0, 2.0, 2.5, 5.0)):
        first, last = np.floor(lo / step + 1e-9) * step, np.ceil(hi / step - 1e-9) * step
        if round((last - first) / step) + 1 <= most:
            break
    n = int(round((last - first) / step)) + 1
    return first + step * np.arange(n), float(step)


def limits(key: str, speed_kmh: float | None, reference: bool, acceptance: list) -> list[tuple[float, str, tuple]]:
    """The limit lines of a scatter of statistic `key`: (value, label, colour) of its quality
    criterion, of the EN 50318:2002 range where the reference model ran at one tabulated speed,
    and of each [acceptance] criterion on it ((statistic, op, limit, assumed) tuples)."""
    out = []
    c = STATISTICS[key].criterion
    if c is not None:
        out.append((float(c.limit), f"{c.op} {c.limit:g} (quality)", QUALITY))
    if reference and speed_kmh is not None and key in en.RANGES_2002.get(speed_kmh, {}):
        lo, hi = en.RANGES_2002[speed_kmh][key]
        for v in dict.fromkeys((float(lo), float(hi))):
            out = _add(out, v, f"EN {lo:g}–{hi:g}" if hi != lo else f"EN {lo:g}", EN)
    for stat, op, limit, assumed in acceptance:
        if stat == key:
            out = _add(out, float(limit), f"{op} {limit:g} (TSI{', assumed' if assumed else ''})", ACCEPTANCE)
    return out


def _add(lines: list, value: float, label: str, color) -> list:
    """The limit lines with one more; a value already drawn takes the new label beside its own."""
    for i, (v, text, c) in enumerate(lines):
        if abs(v - value) <= 1e-12 * max(1.0, abs(v)):
            return lines[:i] + [(v, f"{text}; {label}", c)] + lines[i + 1 :]
    return lines + [(value, label, color)]


def log_scatter(
    rec,
    path: str,
    x: np.ndarray,
    y: np.ndarray,
    xname: str,
    yname: str,
    variants: np.ndarray,
    picked: dict[int, str],
    lines: list[tuple[float, str, tuple]] = (),
) -> None:
    """One scatter plot: a point per variant (picked ones in vermillion, labelled on hover), a
    frame with round ticks on each axis labelled in data units, the axis titles, and the limit
    lines `lines` ((value, label, colour)) across it, the y axis reaching them."""
    m = np.isfinite(x) & np.isfinite(y)
    if not m.any():
        return
    x, y, variants = x[m], y[m], variants[m]
    xt, xstep = nice_ticks(float(np.min(x)), float(np.max(x)))
    values = [float(np.min(y)), float(np.max(y))] + [v for v, _, _ in lines]
    yt, ystep = nice_ticks(min(values), max(values))
    xl, xh, yl, yh = xt[0], xt[-1], yt[0], yt[-1]
    px, py = scale(xl, xh, PLOT_W), scale(yl, yh, PLOT_H, up=True)
    hot = np.array([int(v) in picked for v in variants])
    colors = np.where(hot[:, None], [PICKED], [POINT])
    labels = [picked.get(int(v), f"variant {int(v)}") for v in variants]
    rec.log(
        f"{path}/points",
        rr.Points2D(
            np.column_stack([px(x), py(y)]),
            colors=colors,
            labels=labels,
            radii=np.where(hot, rr.Radius.ui_points(5.0), rr.Radius.ui_points(3.0)),
            show_labels=False,
        ),
        static=True,
    )
    xticks = [(float(px(t)), tick_text(t, xstep)) for t in xt]
    yticks = [(float(py(t)), tick_text(t, ystep)) for t in yt]
    log_frame(rec, path, PLOT_W, PLOT_H, xticks, yticks, xname, yname)
    if lines:
        rec.log(
            f"{path}/limits",
            rr.LineStrips2D(
                [[[0.0, float(py(v))], [PLOT_W, float(py(v))]] for v, _, _ in lines],
                colors=[c for _, _, c in lines],
                radii=rr.Radius.ui_points(1.5),
            ),
            static=True,
        )
        rec.log(
            f"{path}/limit_labels",
            rr.Points2D(
                [[0.5 * PLOT_W, float(py(v)) - 2.5] for v, _, _ in lines],
                labels=[t for _, t, _ in lines],
                colors=[c for _, _, c in lines],
                radii=rr.Radius.ui_points(0.1),
                show_labels=True,
            ),
            static=True,
        )


def input_axis(name: str, design) -> tuple[str, float]:
    """An input's axis title with its unit (design/spec.py), and the factor its values are drawn
    at (1000 for an input in metres that users think of in mm)."""
    path = name.split(" (", 1)[0]
    u = unit(design, path)
    factor = 1.0
    if u == "m" and path in SHOWN_IN_MM:
        u, factor = "mm", 1000.0
    title = short_input(path) + (" rms" if "(rms" in name else "")
    return (f"{title} [{u}]" if u else title), factor


def acceptance_limits(camp: cp.Campaign) -> list[tuple[str, str, float, bool]]:
    """(statistic, op, limit, assumed) of each binding criterion of the campaign's [acceptance]
    (none without one)."""
    if not camp.acceptance:
        return []
    out = []
    for res in compliance.resolved(camp.acceptance, camp.design)[2]:
        c = res.criterion
        if c is not None and c.binding:
            out.append((res.rule.statistic, c.op, float(c.limit), bool(c.assumed)))
    return out


def short_input(name: str) -> str:
    """An input's axis title: its last dotted part (and what is taken of it)."""
    return name.rsplit(".", 1)[-1]


def scatter_inputs(cols: dict, manifest: dict) -> dict[str, np.ndarray]:
    """The varied inputs as scalars: each grid or [[vary]] input, per-dropper draws as their rms."""
    return {k: v for k, v in inputs_of(cols, manifest).items() if not re.search(r"\[\d+\]$", k)}


def log_campaign(
    out: str | Path,
    camp: cp.Campaign,
    path: str | Path | None,
    *,
    k: int = 3,
    spawn: bool = False,
    settings: GeometrySettings | None = None,
    threads: int | None = None,
) -> Path | None:
    """Scatter plots of the finished variants of campaign directory `out` and the traces of the
    picked ones into the recording `path` (and/or a spawned viewer); returns the path."""
    out = Path(out)
    table = read_table(out)
    if table is None:
        raise ValueError(f"{out}: no finished chunk to log")
    cols = _columns(table)
    manifest = json.loads((out / "manifest.json").read_text())
    picked = pick(cols, camp.nominal, k)
    inputs = scatter_inputs(cols, manifest)
    settings = settings or GeometrySettings()
    box = bounds(PLOT_W, PLOT_H)
    scatter_tabs = [
        rrb.Grid(
            *[
                rrb.Spatial2DView(
                    origin=f"campaign/scatter/{s}/{label_path(i)}",
                    name=f"{title} vs {input_axis(i, camp.design)[0]}",
                    visual_bounds=box,
                )
                for s, title in SCATTER_STATS.items()
            ],
            grid_columns=4,
            name=f"every variant: vs {short_input(i)}",
        )
        for i in inputs
    ]
    rec = Recording({}, path=path, spawn=spawn, settings=settings, design=camp.design, source=camp.design_source)
    names = [label_path(n) for n in picked.values()]
    rec.rec.log(
        "campaign/summary",
        rr.TextDocument(f"campaign {camp.name}: {len(cols['variant'])} variants finished; traced: " + ", ".join(names)),
        static=True,
    )
    variants = cols["variant"].astype(int)
    speeds = {float(v) for v in np.asarray(cols.get("speed_kmh", []), dtype=float) if np.isfinite(v)}
    speed = en.tabulated_speed(speeds.pop()) if len(speeds) == 1 else None
    reference = camp.design_source == REFERENCE
    accept = acceptance_limits(camp)
    for s, title in SCATTER_STATS.items():
        lines = limits(s, speed, reference, accept)
        for i, x in inputs.items():
            path = f"campaign/scatter/{s}/{label_path(i)}"
            xname, factor = input_axis(i, camp.design)
            log_scatter(rec.rec, path, x * factor, cols[s].astype(float), xname, title, variants, picked, lines)
    full = camp.table()
    ids = np.array(sorted(picked), dtype=int)
    for chunk in camp.chunks(full, variants=ids):
        job = camp.job(chunk, full, threads=threads)
        labels = {j: picked[int(v)] for j, v in enumerate(job.variants)}
        x0, _ = job.design.span_range()
        r = run_batch(job.design, job.overrides, threads=threads, snapshots=rec.snapshots(x0, labels, job.design))
        rec.log_result(r, labels=labels)
    views = [rec.views[n] for n in names if n in rec.views]
    every = scatter_tabs or [rrb.TextDocumentView(origin="campaign/summary", name="campaign")]
    if views:
        rec.layout = blueprint_of(rrb.Tabs(*every, *[variant_views(v) for v in views]), views[0])
    else:
        rec.layout = rrb.Blueprint(rrb.Tabs(*every), collapse_panels=True)
    rec.close()
    return rec.path
