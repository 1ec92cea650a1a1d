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

from warpcat.campaigns import files as cp
from warpcat.campaigns.report import _columns, inputs_of
from warpcat.campaigns.runner import read_table
from warpcat.dynamics.batch import run_batch
from warpcat.post.statistics import STATISTICS
from warpcat.viz.frame import bounds, log_frame, scale
from warpcat.viz.geometry import GeometrySettings
from warpcat.viz.recording import Recording, blueprint_of, label_path, variant_views

SCATTER_STATS = {
    k: STATISTICS[k].short_label
    for k in ("std_N", "sigma_over_fm", "stat_min_N", "min_N", "max_N", "uplift_mm", "contact_loss_pct")
}
"""Statistics drawn against the inputs, with their axis titles (warpcat.post.statistics)."""
PLOT_W, PLOT_H = 100.0, 70.0
"""Scatter plots are drawn in a PLOT_W x PLOT_H box, each axis scaled to its data, with tick
labels in the data's units (rerun's 2D views keep one aspect ratio); y is drawn upward."""
POINT, PICKED = (70, 130, 200), (230, 40, 40)


def pick(cols: dict, nominal: bool, k: int = 3) -> dict[int, str]:
    """Campaign variant id -> label of the variants to trace: worst k by sigma, worst k by the
    actual minimum, the best by sigma / Fm, and the nominal (sample 0 of grid point 0) when the
    campaign has one. A variant picked for several reasons names them all."""
    ok = np.flatnonzero(np.array([s in ("ok", "not_converged") for s in cols["status"]]))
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


def tick_text(t: float) -> str:
    """A tick label: four significant digits, thousands grouped, no exponent in 1e-3..1e7."""
    if t == 0 or 1e-3 <= abs(t) < 1e7:
        digits = max(0, 3 - int(np.floor(np.log10(abs(t))))) if t else 0
        return f"{t:,.{digits}f}".replace(",", " ")
    return f"{t:.3e}"


def log_scatter(
    rec, path: str, x: np.ndarray, y: np.ndarray, xname: str, yname: str, variants: np.ndarray, picked: dict[int, str]
) -> None:
    """One scatter plot: a point per variant (picked ones red, labelled on hover), a frame with
    three ticks on each axis labelled in data units, and the axis titles."""
    m = np.isfinite(x) & np.isfinite(y)
    if not m.any():
        return
    x, y, variants = x[m], y[m], variants[m]
    xl, xh = float(np.min(x)), float(np.max(x))
    yl, yh = float(np.min(y)), float(np.max(y))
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
    xticks = [(float(px(t)), tick_text(t)) for t in np.linspace(xl, xh, 3)]
    yticks = [(float(py(t)), tick_text(t)) for t in np.linspace(yl, yh, 3)]
    log_frame(rec, path, PLOT_W, PLOT_H, xticks, yticks, xname, yname)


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
                    origin=f"campaign/scatter/{s}/{label_path(i)}", name=f"{title} vs {i}", visual_bounds=box
                )
                for s, title in SCATTER_STATS.items()
            ],
            grid_columns=4,
            name=f"every variant: vs {short_input(i)}",
        )
        for i in inputs
    ]
    rec = Recording({}, path=path, spawn=spawn, settings=settings, design=camp.design)
    names = [label_path(n) for n in picked.values()]
    rec.rec.log(
        "campaign/summary",
        rr.TextDocument(f"campaign {camp.name}: {len(cols['variant'])} variants finished; traced: " + ", ".join(names)),
        static=True,
    )
    variants = cols["variant"].astype(int)
    for s, title in SCATTER_STATS.items():
        for i, x in inputs.items():
            path = f"campaign/scatter/{s}/{label_path(i)}"
            log_scatter(rec.rec, path, x, cols[s].astype(float), short_input(i), title, variants, picked)
    full = camp.table()
    ids = np.array(sorted(picked), dtype=int)
    for chunk in camp.chunks(full, variants=ids):
        job = camp.job(chunk, full, threads=threads)
        labels = {j: picked[int(v)] for j, v in enumerate(job.variants)}
        x0, _ = job.design.span_range()
        r = run_batch(job.design, job.overrides, threads=threads, snapshots=rec.snapshots(x0, labels))
        rec.log_result(r, labels=labels)
    views = [rec.views[n] for n in names if n in rec.views]
    every = scatter_tabs or [rrb.TextDocumentView(origin="campaign/summary", name="campaign")]
    if views:
        rec.layout = blueprint_of(rrb.Tabs(*every, *[variant_views(v) for v in views]), views[0])
    else:
        rec.layout = rrb.Blueprint(rrb.Tabs(*every), collapse_panels=True)
    rec.close()
    return rec.path
