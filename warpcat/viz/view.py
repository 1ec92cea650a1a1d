"""`warpcat view`: open recordings in the rerun viewer; several recordings (or chosen variants
of them) are merged into one, each under its own name, with a blueprint that compares them on
the `position_mm` timeline: the wire views side by side, the filtered contact forces on one
plot near the pantograph and one over the whole run, the heads, and each variant's own tab.
The module is imported only to read or write recordings, so it imports rerun at its top."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from warpcat.errors import DesignError
from warpcat.post import en50318 as en
from warpcat.publish.tables import markdown_table
from warpcat.viz.recording import (
    LEGEND_ROOM,
    POSITION_AXIS,
    VariantView,
    blueprint_of,
    cursor_window,
    label_path,
    run_range,
    variant_views,
    wire_view,
)


def _variants(chunks) -> dict[str, VariantView]:
    """Variant labels of a warpcat recording's chunks (the entities with a force trace), with
    what their blueprint needs (LABEL/view)."""
    found: dict[str, VariantView] = {}
    for c in chunks:
        parts = c.entity_path.strip("/").split("/")
        if len(parts) == 2 and parts[1] == "view":
            found[parts[0]] = VariantView.from_row(c.to_record_batch().to_pylist()[0])
    return found


COMPARE_COLORS = ((230, 90, 30), (40, 120, 220), (40, 170, 90), (170, 60, 200), (200, 170, 20))
"""The filtered force's colour of each compared variant, in order."""


def compare_blueprint(views: list[VariantView]):
    """The comparison tab first (the wire views, the filtered forces overlaid near the
    pantograph and over the whole run, a colour each), then one tab per variant."""
    first = views[0]
    span = max(v.span_mm for v in views)
    colors = {v.name: COMPARE_COLORS[k % len(COMPARE_COLORS)] for k, v in enumerate(views)}
    series = {
        f"/{v.name}/force/filtered": rr.SeriesLines(names=v.name, colors=[colors[v.name]], widths=[2.0]).visualizer()
        for v in views
    }
    lo = min(v.force_y[0] for v in views)
    hi = max(v.force_y[1] for v in views)
    near = rrb.TimeSeriesView(
        origin="/",
        contents=[f"/{v.name}/force/filtered" for v in views],
        name=f"filtered contact force [N] ± one span of the pantograph; {POSITION_AXIS}",
        axis_x=cursor_window(span),
        axis_y=rrb.ScalarAxis(range=[lo, hi]),
        plot_legend=rrb.PlotLegend(corner="RightTop"),
        overrides=series,
    )
    whole = rrb.TimeSeriesView(
        origin="/",
        contents=[f"/{v.name}/force/filtered" for v in views]
        + [f"/{v.name}/force/analysis_section" for v in views]
        + [f"/{v.name}/force/second_analysis_section" for v in views if v.second_mm[1] > v.second_mm[0]]
        + [f"/{v.name}/force/en50318/**" for v in views],
        name=f"{run_range(views)} [N]; bars: sections, lines: EN ranges",
        axis_x=rrb.TimeAxis(
            view_range=rrb.TimeRange(
                start=rrb.TimeRangeBoundary.absolute(seq=min(v.run_mm[0] for v in views)),
                end=rrb.TimeRangeBoundary.absolute(seq=max(v.run_mm[1] for v in views)),
            )
        ),
        axis_y=rrb.ScalarAxis(range=[lo, lo + (hi - lo) * (1 - LEGEND_ROOM)]),
        plot_legend=rrb.PlotLegend(visible=False),
        overrides=series,
    )
    forces = rrb.Horizontal(near, whole, column_shares=[3, 2])
    table = rrb.TextDocumentView(origin="/compare/statistics", name="statistics (analysis section), a column a run")
    below = rrb.Horizontal(forces, table, column_shares=[3, 1])
    if len(views) <= 2:  # each wire view the full width, as in a run's own tab; together a third of the height
        wires, shares = [wire_view(v) for v in views], [1] * len(views) + [2 * len(views)]
    else:
        wires, shares = [rrb.Grid(*[wire_view(v) for v in views], grid_columns=2)], [1, 2]
    compare = rrb.Vertical(*wires, below, row_shares=shares, name="compare")
    tabs = [compare] + [variant_views(v) for v in views]
    return blueprint_of(rrb.Tabs(*tabs), first)


def statistics_table(views: list[VariantView]) -> str:
    """The compared runs' statistics (each one's first pantograph) in one Markdown table, a
    column a run, with the EN 50318:2002 range where every run is at the same tabulated speed."""
    runs = [(v.name, json.loads(v.statistics)) for v in views if v.statistics]
    if not runs:
        return "no statistics: no run reached the end of its analysis section"
    speeds = {round(d["speed_kmh"], 9) for _, d in runs}
    tab = en.tabulated_speed(speeds.pop()) if len(speeds) == 1 else None
    head = ["quantity"] + (["EN range"] if tab else []) + [name for name, _ in runs]
    rows = []
    for k in en.EN50318:
        rng = []
        if tab:
            lo, hi = en.RANGES_2002[tab][k]
            rng = [f"{lo:g}–{hi:g}" if lo != hi else f"{lo:g}"]
        rows.append([en.SHORT_LABELS[k]] + rng + [en.STATISTICS[k].format(d["stats"][k]) for _, d in runs])
    missing = [v.name for v in views if not v.statistics]
    note = f"\n\nno statistics: {', '.join(missing)}" if missing else ""
    where = f"EN 50318:2002 ranges at {tab} km/h" if tab else "no EN range (the speeds differ or are not tabulated)"
    return f"**{len(runs)} runs**, {where}\n\n" + markdown_table(head, rows) + note


def log_statistics_table(rec, views: list[VariantView]) -> None:
    """The comparison's statistics table (statistics_table) into the recording stream `rec`."""
    table = rr.TextDocument(statistics_table(views), media_type=rr.MediaType.MARKDOWN)
    rec.log("compare/statistics", table, static=True)


def merge(files: list[str | Path], out: str | Path, variants: list[str] | None = None) -> list[str]:
    """Write the chosen variants of `files` into one recording `out` (entity paths prefixed by
    the file's name when there are several files); returns the names in it."""
    files = [Path(f) for f in files]
    for f in files:
        if not f.is_file():
            raise DesignError("FILE", str(f), "must be an existing .rrd recording")
    prefixes = _prefixes(files)
    chunks = {f: RrdReader(str(f)).stream().to_chunks() for f in files}  # each file read once
    found = {f: _variants(chunks[f]) for f in files}
    chosen: dict[str, tuple[Path, str, VariantView]] = {}
    for f, pre in zip(files, prefixes):
        for label, st in found[f].items():
            name = f"{pre}_{label}" if pre else label
            if variants is None or label in variants or name in variants:
                chosen[name] = (f, label, st)
    if not chosen:
        raise DesignError(
            "--variants",
            variants,
            "must name variants in the recordings, e.g. " + ", ".join(sorted(n for f in files for n in found[f])),
        )
    names = list(chosen)
    rec = rr.RecordingStream("warpcat")
    views = [replace(chosen[n][2], name=n) for n in names]
    rec.save(str(out), default_blueprint=compare_blueprint(views))
    for name, (f, label, _) in chosen.items():
        for c in chunks[f]:
            parts = c.entity_path.strip("/").split("/")
            if parts[0] == label:
                if parts[1:] != ["view"]:
                    rr.send_chunks(c.with_entity_path("/" + "/".join([name] + parts[1:])), recording=rec)
    for v in views:
        v.log(rec)
    log_statistics_table(rec, views)
    rec.flush()
    rec.disconnect()
    return names


def _prefixes(files: list[Path]) -> list[str]:
    if len(files) == 1:
        return [""]
    stems = [label_path(f.stem) for f in files]
    return [s if stems.count(s) == 1 else f"{s}{k}" for k, s in enumerate(stems)]


def open_viewer(path: str | Path) -> subprocess.Popen:
    """Start the rerun viewer on a recording (rerun-sdk's own executable)."""
    return subprocess.Popen([sys.executable, "-m", "rerun", str(path)])
