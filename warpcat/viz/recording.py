"""rerun recordings of runs (.rrd, or a live viewer): the traces as scalars on two timelines,
`time` [s] and `position_mm` (the pantograph's position along the line, in mm), the wire
geometry from the kernels' snapshots (warpcat.viz.geometry), the statistics as a table, and a
blueprint, so the viewer opens with the views laid out and their ranges set. rerun is
imported only here, and only when a recording is asked for.

Entity paths, per logged variant LABEL:
  LABEL/force/raw, LABEL/force/filtered      contact force [N]
  LABEL/force/en50318/actual_{max,min}       the EN 50318:2002 ranges of the actual maximum and
                                             minimum over the analysis section, where the
                                             speed is tabulated (two lines each: the range)
  LABEL/force/analysis_section               a bar at 0 N over the analysis section
  LABEL/force/second_analysis_section        and over the second one (run.second_analysis)
  LABEL/pantograph/{head,frame,...}          pantograph stage positions [mm]
  LABEL/uplift_mm/mast_K                     CW displacement from step 1 at every mast [mm]
  LABEL/droppers/span_SS/dropper_D           forces of the droppers near the pantograph [N]
  LABEL/wires/...                            geometry (warpcat.viz.geometry)
  LABEL/statistics                           the EN 50318 table (Markdown)
  LABEL/spectrum/...                         the contact-force PSD over the analysis section
                                             (warpcat.viz.spectrum; static)
  LABEL/view                                 what the blueprint of LABEL needs (warpcat view)

The blueprint cannot place rerun's time cursor (rerun removed that in 0.27): the viewer opens
at the first instant of the position timeline. That is where an engineer looks: the analysis
section's start, with the wires as they were at the run-in's last frame. The run-in is logged on
the `time` timeline alone (GeometrySettings.run_in, `--rrd-run-in`, keeps it on the position
timeline too; the viewer then opens at the run's start, on the static state). The analysis
section is the time selection, and Play loops over it, PLAY_MM_PER_S along the line per second.
"""

from __future__ import annotations

import atexit
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from warpcat.checks import check_writable_file
from warpcat.dynamics.snapshots import SnapshotRequest
from warpcat.post import en50318 as en
from warpcat.post.spectrum import run_spectrum
from warpcat.publish.tables import markdown_table
from warpcat.viz.frame import bounds
from warpcat.viz.geometry import (
    PANTOGRAPH_COLORS,
    POSITION,
    GeometrySettings,
    WireFrame,
    WireSink,
    pantograph_name,
    send_rows,
    time_columns,
    wire_frame,
)
from warpcat.viz.spectrum import H as SPECTRUM_H
from warpcat.viz.spectrum import W as SPECTRUM_W
from warpcat.viz.spectrum import log_spectrum

PLAY_MM_PER_S = 20_000
"""Playback rate of the position timeline: 20 m of line per second at 1x (a 60 m span in 3 s;
0.29 of real time at 250 km/h). rerun advances a sequence timeline `fps` steps a second."""
POSITION_AXIS = f"x: position [mm]; Play: {PLAY_MM_PER_S / 1000:g} m of line/s"
"""What the position axis and Play's rate are, in the near plots' titles: the time panel shows
the rate as frames per second of the millimetre timeline (20 000 FPS)."""
LEGEND_ROOM = 0.45
"""Share of a plot's height kept free of data at its top, where its legend goes."""
DROPPER_HALF_WINDOW_M = 8.0
"""Half the width of the dropper-force plot around the pantograph [m]."""
RAW, FILTERED = (150, 150, 150), PANTOGRAPH_COLORS[0]
EN_MAX, EN_MIN, SECTION, SECOND = (0, 0, 0), (86, 180, 233), (0, 158, 115), (240, 228, 66)
"""The EN 50318 ranges of the actual maximum (black) and minimum (sky blue) and the analysis
section's bar (bluish green) and the second analysis section's (yellow): apart from every
pantograph's colour."""
PANTO_STAGES = ("head", "frame", "third stage")
TRAIN = PANTOGRAPH_COLORS[1:]
"""The trailing pantographs' colours (the first's is FILTERED), as in the wire view."""
WIRES = ((230, 159, 0), (0, 114, 178))
"""The force on each tension section's contact wire (orange, blue; a third section takes the
first again)."""
REFERENCE = "en50318-2002"
"""The preset whose statistics EN 50318:2002's Validation 1 ranges judge."""


def label_path(label: str) -> str:
    """An entity-path part for a label (no slashes or spaces)."""
    return "".join(c if c.isalnum() or c in "_-." else "_" for c in label)


@dataclass
class VariantView:
    """What the blueprint of one logged variant needs; logged at LABEL/view so that `warpcat
    view` can lay out merged recordings. Positions in mm (the timeline's unit)."""

    name: str
    title: str
    """The wire view's title (exaggeration and window)."""
    wire_x: tuple[float, float]
    wire_y: tuple[float, float]
    span_mm: int
    """Half the width of the plots around the cursor: one span."""
    run_mm: tuple[int, int]
    """The position timeline's range: from the analysis section's start (the run's start where
    the run-in is kept) to the run's end."""
    analysis_mm: tuple[int, int]
    force_y: tuple[float, float]
    dropper_y: tuple[float, float]
    uplift_y: tuple[float, float]
    panto_y: tuple[float, float]
    analysis_masts: tuple[str, ...] = ()
    """Entity names of the masts whose uplift the statistics take."""
    second_mm: tuple[int, int] = (0, 0)
    """The second analysis section (start, end); (0, 0) where the design has none."""
    statistics: str = ""
    """JSON: the speed [km/h] and the first pantograph's statistics (empty: none), for the
    comparison's table."""

    def log(self, rec) -> None:
        import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

        rec.log(f"{self.name}/view", rr.AnyValues(**{k: [v] for k, v in asdict(self).items()}), static=True)

    @classmethod
    def from_row(cls, row: dict) -> VariantView:
        def one(v):  # a batch of one value
            v = v[0]
            return tuple(v) if isinstance(v, list) else v

        return cls(**{k: one(row[k]) for k in cls.__dataclass_fields__ if k in row})  # older files: fewer


def headroom(lo: float, hi: float) -> tuple[float, float]:
    """A y range in which data from lo to hi leave the top LEGEND_ROOM of the plot free."""
    lo = min(lo, 0.0)
    hi = hi if hi > lo else lo + 1.0
    return (lo, lo + (hi - lo) / (1.0 - LEGEND_ROOM))


class Recording:
    """One rerun recording: `path` (.rrd) and/or a viewer spawned live (`spawn`). `labels`
    maps each logged batch variant to its name. The blueprint (a tab per name, or `layout`) is
    sent when the recording closes, once the plots' ranges are known (and, to a live viewer,
    a first one at the start). A campaign logs several batches into one recording: pass their
    labels to snapshots() and log_result() batch by batch."""

    def __init__(
        self,
        labels: dict[int, str],
        path: str | Path | None = None,
        spawn: bool = False,
        settings: GeometrySettings | None = None,
        design=None,
        application_id: str = "warpcat",
        layout=None,
        source: str | None = None,
    ):
        import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

        self.settings = settings or GeometrySettings()
        self.settings.check()
        self.design = design
        self.source = source
        """The design's preset name or file, named in the statistics panel."""
        c = design.catenary if design is not None else None
        self.frame = wire_frame(
            self.settings, c.encumbrance if c else 1.2, c.length if c else 600.0, design.behind if design else 0.0
        )
        self.labels = {v: label_path(s) for v, s in labels.items()}
        self.path = Path(path) if path is not None else None
        self.application_id = application_id
        self.layout = layout
        self.views: dict[str, VariantView] = {}
        self.sinks: list[WireSink] = []
        self.rec = rr.RecordingStream(application_id)
        sinks = []
        if self.path is not None:
            check_writable_file("--rrd", self.path)
            sinks.append(rr.FileSink(str(self._partial)))
        if spawn:
            rr.spawn(connect=False)
            sinks.append(rr.GrpcSink())
        if not sinks:
            raise ValueError("a recording needs a file or a viewer")
        self.rec.set_sinks(*sinks)
        self.closed = False
        if self.path is not None:
            atexit.register(self._abandon)
        if spawn and layout is not None:
            rr.send_blueprint(layout, recording=self.rec)

    def _abandon(self) -> None:
        """At exit without close() (an error, Ctrl-C): the data logged so far, without the
        blueprint, go to the recording's path rather than stay in the .partial file."""
        if not self.closed and self._partial.exists():
            try:
                self.rec.flush()
                os.replace(self._partial, self.path)
            except OSError:
                pass

    @property
    def _partial(self) -> Path:
        """The file the data go to until close() writes the recording, blueprint first."""
        return self.path.with_name(self.path.name + ".partial")

    def snapshots(self, x0: float, labels: dict[int, str] | None = None, design=None):
        """The SnapshotRequest that logs the geometry of the labelled variants of a batch of
        `design` (default: the recording's) during its run (pantograph start x0 [m]; default
        labels: the recording's)."""
        labels = self.labels if labels is None else {v: label_path(s) for v, s in labels.items()}
        design = design or self.design
        a0 = design.run.analysis_range(design.catenary)[0] if design is not None else None
        sink = WireSink(self.rec, labels, x0, self.settings, self.frame, opens_at=a0)
        self.sinks.append(sink)
        return SnapshotRequest(variants=list(labels), sink=sink, fps=self.settings.fps)

    def log_result(self, result, tables: dict[int, str] | None = None, labels: dict[int, str] | None = None) -> None:
        """The traces and statistics of the labelled variants of a BatchResult."""
        labels = self.labels if labels is None else {v: label_path(s) for v, s in labels.items()}
        for v, name in labels.items():
            if result.ran(v):
                top = max((s.dropper_max.get(v, 0.0) for s in self.sinks if s.labels.get(v) == name), default=0.0)
                a0 = result.design.run.analysis_range(result.design.catenary)[0]
                start = None if self.settings.run_in else int(np.rint(a0 * 1000.0))
                view = log_traces(self.rec, result, v, name, (tables or {}).get(v), self.frame, top, self.source, start)
                if view is not None:
                    self.views[name] = view

    def close(self) -> None:
        """Send the blueprint and write the file: the blueprint goes first, so that a viewer
        lays the views out while the data are still loading."""
        import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)
        from rerun.chunk import RrdReader  # lazy: rerun only for a recording (warpcat report imports this module)

        self.closed = True
        if self.path is not None:
            atexit.unregister(self._abandon)
        if self.layout is not None:
            bp = self.layout
        elif self.views:
            bp = blueprint(list(self.views.values()))
        else:
            bp = None
        self.rec.flush()
        if self.path is None:
            if bp is not None:
                rr.send_blueprint(bp, recording=self.rec)
            self.rec.disconnect()
            return
        if bp is not None:
            rr.send_blueprint(bp, recording=self.rec)  # to a live viewer, if there is one
        rec_id = self.rec.get_recording_id()
        self.rec.disconnect()
        out = rr.RecordingStream(self.application_id, recording_id=rec_id, send_properties=False)
        out.save(str(self.path), default_blueprint=bp)
        reader = RrdReader(str(self._partial))
        rr.send_chunks(reader.stream(store=reader.recordings()[0]), recording=out)
        out.flush()
        out.disconnect()
        self._partial.unlink()


def statistics_text(result, v: int, source: str | None = None) -> str:
    """The statistics panel of variant v of the design `source` (a preset name or a file; None:
    not named): the EN 50318:2002 Validation 1 table where the reference model ran, else each
    pantograph's statistics in a column of one table; or why there are none."""
    design = result.design
    a0, a1 = design.run.analysis_range(design.catenary)
    speed = float(result.speed_kmh[v])
    x_end = float(result.sample_x(v)[result.nrec(v) - 1]) if result.nrec(v) else 0.0
    if x_end < a1:
        return (
            f"no statistics: the run stopped at x = {x_end:.1f} m, before the end of the analysis "
            f"section ({a0:g}..{a1:g} m)"
        )
    stats = [en.run_statistics(result if q == 0 else result.pantograph(q), v) for q in range(result.npanto)]
    if result.npanto == 1 and source in (REFERENCE, None) and design.run.second_analysis is None:
        return en.statistics_table(speed, stats[0])
    names = [pantograph_name(q, p.offset) for q, p in enumerate(design.train)] if result.npanto > 1 else ["value"]

    def table(stats):
        rows = [[en.SHORT_LABELS[k]] + [en.STATISTICS[k].format(s[k]) for s in stats] for k in en.EN50318]
        return markdown_table(["quantity", *names], rows, align="l" + "r" * len(names))

    head = f"**{source or 'this design'}, {speed:g} km/h**, analysis section {a0:g}–{a1:g} m"
    md = [head, "", table(stats)]
    second = design.run.second_analysis
    if second is not None and x_end >= second[1]:
        pantographs = [result if q == 0 else result.pantograph(q) for q in range(result.npanto)]
        md += [
            "",
            f"**second analysis section {second[0]:g}–{second[1]:g} m**",
            "",
            table([en.section_statistics(r, v, *second) for r in pantographs]),
        ]
    if source == REFERENCE:
        md.append("\nEN 50318:2002's ranges judge one pantograph on this line; a train is not Validation 1.")
    else:
        md.append(
            "\nEN 50318:2002's ranges belong to its reference model (`en50318-2002`), not to this line: "
            "`warpcat assess` checks the acceptance criteria."
        )
    return "\n".join(md)


def log_traces(
    rec,
    result,
    v: int,
    name: str,
    table: str | None = None,
    frame: WireFrame | None = None,
    dropper_top: float = 0.0,
    source: str | None = None,
    start_mm: int | None = None,
) -> VariantView | None:
    """Variant v's contact force (raw, filtered, EN ranges of the extremes), pantograph stages,
    uplift at the masts and statistics, under `name`; returns what its blueprint needs. The
    rows before start_mm [mm] (the run-in) go on the `time` timeline alone (None: none)."""
    import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

    design = result.design
    run, cat = design.run, design.catenary
    n = result.nrec(v)
    if n == 0:
        return None
    t_mid = (np.arange(n) + 0.5) * result.record_dt
    x_mid = result.sample_x(v)
    t_end = (np.arange(n) + 1.0) * result.record_dt  # the stages and masts are taken at the interval's end
    x0, _ = design.span_range()
    x_end = x0 + result.speed_kmh[v] / 3.6 * t_end
    a0, a1 = run.analysis_range(cat)
    sp = result.speed_kmh[v] / 3.6
    at_section = time_columns(np.array([(a0 - x0) / sp, (a1 - x0) / sp]), np.array([a0, a1]))
    fc = result.fc[v, :n]
    filtered = en.lowpass(fc, 1.0 / result.record_dt, run.filter_hz)
    for part, values, color, width, label in (
        ("raw", fc, RAW, 1.0, "raw"),
        ("filtered", filtered, FILTERED, 2.0, ("P1 " if result.npanto > 1 else "") + f"filtered {run.filter_hz:g} Hz"),
    ):
        path = f"{name}/force/{part}"
        rec.log(path, rr.SeriesLines(names=label, colors=[color], widths=[width]), static=True)
        send_rows(rec, path, t_mid, x_mid, lambda r, y=values: rr.Scalars.columns(scalars=y[r]), start_mm)
    speed = en.tabulated_speed(float(result.speed_kmh[v]))
    limits = []
    if speed is not None:
        for key, color, what in (("max_N", EN_MAX, "max"), ("min_N", EN_MIN, "min")):
            low, high = en.RANGES_2002[speed][key]
            limits += [low, high]
            path = f"{name}/force/en50318/actual_{what}"
            label = f"EN actual {what} {low:g}–{high:g} N"
            rec.log(path, rr.SeriesLines(names=[label, label], colors=[color, color], widths=[1.5, 1.5]), static=True)
            rr.send_columns(
                path,
                indexes=at_section,
                columns=rr.Scalars.columns(scalars=np.array([[low, high], [low, high]], dtype=np.float64)),
                recording=rec,
            )
    trailing = []
    for q in range(1, result.npanto):
        r = result.pantograph(q)
        fq = en.lowpass(r.fc[v, :n], 1.0 / result.record_dt, run.filter_hz)
        trailing.append(fq)
        path = f"{name}/force/train/pantograph_{q + 1}"
        label = f"{pantograph_name(q, design.train[q].offset)} filtered {run.filter_hz:g} Hz"
        rec.log(path, rr.SeriesLines(names=label, colors=[TRAIN[(q - 1) % len(TRAIN)]], widths=[2.0]), static=True)
        send_rows(rec, path, t_mid, x_mid, lambda r, y=fq: rr.Scalars.columns(scalars=y[r]), start_mm)
    if result.wires is not None:  # a line of several sections: the first pantograph's force on each wire
        for c in range(result.wires.shape[2]):
            fw = en.lowpass(result.wires[v, 0, c, :n], 1.0 / result.record_dt, run.filter_hz)
            path = f"{name}/force/wires/section_{c + 1}"
            label = f"on section {c + 1}'s CW, filtered {run.filter_hz:g} Hz"
            rec.log(path, rr.SeriesLines(names=label, colors=[WIRES[c % len(WIRES)]], widths=[1.5]), static=True)
            send_rows(rec, path, t_mid, x_mid, lambda r, y=fw: rr.Scalars.columns(scalars=y[r]), start_mm)
    path = f"{name}/force/analysis_section"
    rec.log(
        path, rr.SeriesLines(names=f"analysis section {a0:g}–{a1:g} m", colors=[SECTION], widths=[5.0]), static=True
    )
    rr.send_columns(path, indexes=at_section, columns=rr.Scalars.columns(scalars=[0.0, 0.0]), recording=rec)
    if run.second_analysis is not None:  # a second analysis section (an overlap): a bar of its own
        b0, b1 = run.second_analysis
        path = f"{name}/force/second_analysis_section"
        label = f"second analysis section {b0:g}–{b1:g} m"
        rec.log(path, rr.SeriesLines(names=label, colors=[SECOND], widths=[5.0]), static=True)
        at_second = time_columns(np.array([(b0 - x0) / sp, (b1 - x0) / sp]), np.array([b0, b1]))
        rr.send_columns(path, indexes=at_second, columns=rr.Scalars.columns(scalars=[0.0, 0.0]), recording=rec)
    panto_mm = 1000.0 * result.panto[v, :n].astype(np.float64)
    first = np.concatenate([[0], np.cumsum([len(p.stages) for p in design.train])])
    for q in range(result.npanto):
        for k in range(first[q + 1] - first[q]):
            stage = PANTO_STAGES[k] if k < len(PANTO_STAGES) else f"stage {k}"
            label = stage if result.npanto == 1 else f"pantograph {q + 1} {stage}"
            path = f"{name}/pantograph/{label}".replace(" ", "_")
            rec.log(path, rr.SeriesLines(names=label), static=True)
            y = panto_mm[:, first[q] + k]
            send_rows(rec, path, t_end, x_end, lambda r, y=y: rr.Scalars.columns(scalars=y[r]), start_mm)
    mast_x = result.mesh.x[result.mesh.mast_nodes]
    inside = set(int(m) for m in en.analysis_masts(result.mesh, design))
    uplift_mm = 1000.0 * result.mast[v, :n].astype(np.float64)
    analysis_masts = []
    for k in range(uplift_mm.shape[1]):
        m = int(result.masts[k])
        path = f"{name}/uplift_mm/mast_{m:02d}"
        rec.log(path, rr.SeriesLines(names=f"mast at {mast_x[m]:g} m"), static=True)
        y = uplift_mm[:, k]
        send_rows(rec, path, t_end, x_end, lambda r, y=y: rr.Scalars.columns(scalars=y[r]), start_mm)
        if m in inside:
            analysis_masts.append(f"mast_{m:02d}")
    if table is None:
        table = statistics_text(result, v, source)
    if x_mid[-1] >= a1:
        log_spectrum(rec, name, run_spectrum(result, v), 2.0 * run.filter_hz)
    rec.log(f"{name}/statistics", rr.TextDocument(table, media_type=rr.MediaType.MARKDOWN), static=True)
    frame = frame or wire_frame(GeometrySettings(), cat.encumbrance, cat.length, design.behind)
    in_masts = [k for k in range(uplift_mm.shape[1]) if int(result.masts[k]) in inside] or list(
        range(uplift_mm.shape[1])
    )
    view = VariantView(
        name=name,
        title=frame.title(),
        wire_x=tuple(frame.x_range),
        wire_y=tuple(frame.y_range),
        span_mm=int(round(1000 * float(np.max(cat.layout().lengths)))),
        run_mm=(int(round(1000 * x0)) if start_mm is None else start_mm, int(round(1000 * x_end[-1]))),
        analysis_mm=(int(round(1000 * a0)), int(round(1000 * a1))),
        force_y=headroom(
            float(min(np.min(fc), *(np.min(f) for f in trailing), 0.0)),
            float(max(np.max(fc), *(np.max(f) for f in trailing), *limits, 0.0)),
        ),
        dropper_y=headroom(0.0, dropper_top),
        uplift_y=headroom(float(np.min(uplift_mm[:, in_masts])), float(np.max(uplift_mm[:, in_masts]))),
        panto_y=headroom(float(np.min(panto_mm)), float(np.max(panto_mm))),
        analysis_masts=tuple(analysis_masts),
        second_mm=(0, 0) if run.second_analysis is None else tuple(int(round(1000 * b)) for b in run.second_analysis),
        statistics=json.dumps({"speed_kmh": float(result.speed_kmh[v]), "stats": en.run_statistics(result, v)})
        if x_mid[-1] >= a1
        else "",
    )
    view.log(rec)
    return view


def run_range(views: list[VariantView]) -> str:
    """The overview plots' title: the positions they span [m]."""
    lo, hi = min(v.run_mm[0] for v in views), max(v.run_mm[1] for v in views)
    return f"run {lo / 1000:.0f}–{hi / 1000:.0f} m"


def cursor_window(half_mm: int):
    """A plot's x axis from half_mm before the time cursor to half_mm after it."""
    import rerun.blueprint as rrb  # lazy: rerun only for a recording (warpcat report imports this module)

    return rrb.TimeAxis(
        view_range=rrb.TimeRange(
            start=rrb.TimeRangeBoundary.cursor_relative(seq=-half_mm),
            end=rrb.TimeRangeBoundary.cursor_relative(seq=half_mm),
        )
    )


def _plot(origin: str, name: str, x_axis, y: tuple[float, float], contents=None, legend: bool = True):
    import rerun.blueprint as rrb  # lazy: rerun only for a recording (warpcat report imports this module)

    return rrb.TimeSeriesView(
        origin=origin,
        contents=contents if contents is not None else "$origin/**",
        name=name,
        axis_x=x_axis,
        axis_y=rrb.ScalarAxis(range=list(y), zoom_lock=False),
        plot_legend=rrb.PlotLegend(corner="RightTop", visible=legend),
    )


def wire_view(view: VariantView):
    """The 2D view of a variant's wires, bounded to the drawing."""
    import rerun.blueprint as rrb  # lazy: rerun only for a recording (warpcat report imports this module)

    return rrb.Spatial2DView(
        origin=f"{view.name}/wires",
        name=f"{view.name}: {view.title}",
        visual_bounds=rrb.VisualBounds2D(x_range=list(view.wire_x), y_range=list(view.wire_y)),
    )


def force_near(view: VariantView, contents=None, name: str | None = None):
    """The contact force within a span either side of the pantograph."""
    v = view.name
    return _plot(
        f"{v}/force",
        name or f"contact force [N] ± one span of the pantograph; {POSITION_AXIS}",
        cursor_window(view.span_mm),
        view.force_y,
        contents
        if contents is not None
        else ["+ $origin/**", "- $origin/analysis_section", "- $origin/second_analysis_section"],
    )


def force_overview(view: VariantView):
    """The filtered force over the position timeline (from the analysis section, or the whole
    run), the analysis section marked."""
    import rerun.blueprint as rrb  # lazy: rerun only for a recording (warpcat report imports this module)

    v = view.name
    a0, a1 = view.analysis_mm
    second = ""
    b0, b1 = view.second_mm
    if b1 > b0:
        second = f", yellow: second {b0 / 1000:g}–{b1 / 1000:g} m"
    axis = rrb.TimeAxis(
        view_range=rrb.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seq=view.run_mm[0]),
            end=rrb.TimeRangeBoundary.absolute(seq=view.run_mm[1]),
        )
    )
    return _plot(
        f"{v}/force",
        f"{run_range([view])} [N]; green: analysis {a0 / 1000:g}–{a1 / 1000:g} m{second}; black/sky blue: EN max/min",
        axis,
        (view.force_y[0], view.force_y[0] + (view.force_y[1] - view.force_y[0]) * (1 - LEGEND_ROOM)),
        ["$origin/filtered", "$origin/train/**", "$origin/analysis_section", "$origin/second_analysis_section"]
        + ["$origin/en50318/**"],
        legend=False,
    )


def variant_views(view: VariantView):
    """The views of one variant: wires on top; the force near the pantograph and over the whole
    run; the statistics, the nearest droppers' forces, and the uplift and pantograph below."""
    import rerun.blueprint as rrb  # lazy: rerun only for a recording (warpcat report imports this module)

    v = view.name
    sections = "analysis sections" if view.second_mm[1] > view.second_mm[0] else "analysis section"
    stats = rrb.TextDocumentView(origin=f"{v}/statistics", name=f"statistics ({sections})")
    drops = _plot(
        f"{v}/droppers",
        "forces of the droppers nearest the pantograph [N]",
        cursor_window(int(1000 * DROPPER_HALF_WINDOW_M)),
        view.dropper_y,
    )
    masts = [f"$origin/{m}" for m in view.analysis_masts] or None
    uplift = _plot(
        f"{v}/uplift_mm",
        "CW uplift, masts [mm]",  # tab titles short enough to show whole
        cursor_window(view.span_mm),
        view.uplift_y,
        masts,
    )
    panto = _plot(f"{v}/pantograph", "pantograph [mm]", cursor_window(view.span_mm), view.panto_y)
    spectrum = rrb.Spatial2DView(
        origin=f"{v}/spectrum",
        name="spectrum",
        visual_bounds=bounds(SPECTRUM_W, SPECTRUM_H),
    )
    return rrb.Vertical(
        wire_view(view),
        rrb.Horizontal(force_near(view), force_overview(view), column_shares=[3, 2]),
        rrb.Horizontal(stats, drops, rrb.Tabs(uplift, panto, spectrum), column_shares=[2, 2, 2]),
        row_shares=[3.6, 3, 3.4],
        name=v,
    )


def time_panel(view: VariantView):
    """The time panel on the position timeline: paused at the start, the analysis section
    selected and looped by Play at PLAY_MM_PER_S."""
    import rerun.blueprint as rrb  # lazy: rerun only for a recording (warpcat report imports this module)

    return rrb.TimePanel(
        timeline=POSITION,
        fps=float(PLAY_MM_PER_S),
        play_state="paused",
        loop_mode="selection",
        time_selection=rrb.components.AbsoluteTimeRange(*view.analysis_mm),
        state="collapsed",
    )


def blueprint_of(layout, first: VariantView):
    """A Blueprint: `layout` in the viewport, side panels collapsed, the time panel set."""
    import rerun.blueprint as rrb  # lazy: rerun only for a recording (warpcat report imports this module)

    return rrb.Blueprint(
        layout,
        time_panel(first),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        auto_layout=False,
        auto_views=False,
    )


def blueprint(views: list[VariantView]):
    """One tab per variant."""
    import rerun.blueprint as rrb  # lazy: rerun only for a recording (warpcat report imports this module)

    tabs = [variant_views(w) for w in views]
    return blueprint_of(tabs[0] if len(tabs) == 1 else rrb.Tabs(*tabs), views[0])
