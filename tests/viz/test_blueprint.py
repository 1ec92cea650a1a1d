"""The recordings as a user first sees them, read back from the files: the blueprint's time
panel and the views' ranges, the legends' room above the data, and the geometry drawn upward
(rerun's 2D y points down, so a height h is logged at -vscale h)."""

import collections

import numpy as np
import pyarrow as pa
import pytest

from warpcat.cli.main import main
from warpcat.design.io import design_to_toml
from warpcat.design.presets import preset
from warpcat.design.sections import Overlap, Sections

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from warpcat.viz.geometry import CW_AWAY_COLOR, CW_COLOR  # noqa: E402
from warpcat.viz.recording import LEGEND_ROOM, PLAY_MM_PER_S  # noqa: E402

FAST = ["--elements", "4", "--dt", "1e-3"]
SPAN_MM, RUN_MM, ANALYSIS_MM = 60_000, (30_000, 570_000), (240_000, 360_000)
"""The reference line: 60 m spans, the run from 30 to 570 m, the analysis section 240-360 m."""


def _boundary(u: pa.UnionArray) -> tuple[str, int | None]:
    names = {code: u.type[i].name for i, code in enumerate(u.type.type_codes)}
    return names[u.type_codes[0].as_py()], u.to_pylist()[0]


def blueprint(path) -> tuple[dict, dict]:
    """(views, time panel): view id -> {name, class, origin, x (view range boundaries), y (scalar
    axis range), bounds (2D), legend, contents}, and the time panel's fields."""
    reader = RrdReader(str(path))
    assert len(reader.blueprints()) == 1
    parts: dict[str, dict] = collections.defaultdict(dict)
    for c in reader.stream(store=reader.blueprints()[0]).to_chunks():
        rb = c.to_record_batch()
        for n in rb.schema.names:
            if ":" not in n or n.startswith("rerun.controls"):
                continue
            if n == "TimeAxis:view_range":
                s = rb.column(n).values
                parts[c.entity_path][n] = (_boundary(s.field("start")), _boundary(s.field("end")))
            else:
                parts[c.entity_path][n] = rb.column(n).to_pylist()[0]
    views = {}
    for ent, d in list(parts.items()):
        if "ViewBlueprint:display_name" in d:
            views[ent] = {
                "name": d["ViewBlueprint:display_name"][0],
                "class": d["ViewBlueprint:class_identifier"][0],
                "origin": d["ViewBlueprint:space_origin"][0],
                "x": parts.get(ent + "/TimeAxis", {}).get("TimeAxis:view_range"),
                "y": (parts.get(ent + "/ScalarAxis", {}).get("ScalarAxis:range") or [None])[0],
                "bounds": (parts.get(ent + "/VisualBounds2D", {}).get("VisualBounds2D:range") or [None])[0],
                "legend": (parts.get(ent + "/PlotLegend", {}).get("PlotLegend:visible") or [None])[0],
                "contents": parts.get(ent + "/ViewContents", {}).get("ViewContents:query", ["$origin/**"]),
            }
    panel = {k.split(":")[1]: v[0] for k, v in parts["/time_panel"].items()}
    return views, panel


def entities(path) -> dict[str, list]:
    reader = RrdReader(str(path))
    out = collections.defaultdict(list)
    for c in reader.stream(store=reader.recordings()[0]).to_chunks():
        out[c.entity_path].append(c)
    return out


def rows(chunks, suffix: str):
    """(position [mm] or None, value) of the column ending in `suffix`, by position."""
    out = []
    for c in chunks:
        rb = c.to_record_batch()
        name = next((n for n in rb.schema.names if n.endswith(suffix)), None)
        if name is None:
            continue
        x = rb.column("position_mm").to_pylist() if "position_mm" in rb.schema.names else [None] * rb.num_rows
        out += list(zip(x, rb.column(name).to_pylist()))
    return sorted(out, key=lambda r: (r[0] is not None, r[0] or 0))


def named(views: dict, name: str) -> dict:
    """The (first) view of that name: a comparison shows a run's wires in two tabs."""
    found = [v for v in views.values() if v["name"] == name]
    assert found, name
    return found[0]


def shown(view: dict, entity: str) -> bool:
    """Whether the view's contents query takes the entity (rules: [+|-] $origin/path[/**])."""
    take = False
    for rule in view["contents"]:
        sign, _, pattern = rule.rpartition(" ")
        pattern = pattern.replace("$origin", "/" + view["origin"].strip("/")).replace("//", "/")
        hit = entity.startswith(pattern[:-2]) if pattern.endswith("/**") else entity == pattern
        if hit:
            take = sign != "-"
    return take


def scalars(chunks) -> np.ndarray:
    return np.array([v for _, row in rows(chunks, ":scalars") for v in row], dtype=float)


def check_time_panel(panel: dict) -> None:
    assert panel["timeline"] == "position_mm"
    assert panel["fps"] == PLAY_MM_PER_S  # Play moves 20 m of line a second
    assert panel["play_state"] == 1 and panel["loop_mode"] == 2  # paused; Play loops the selection
    assert (panel["time_selection"]["min"], panel["time_selection"]["max"]) == ANALYSIS_MM


def check_upward(ents: dict, label: str, vscale: float = 15.0) -> None:
    """At every frame: the messenger above the contact wire at every node, each dropper from
    the messenger down to the contact wire, the pantograph's head under the contact wire (or
    into it by at most 10 mm, the contact's penetration) and its frame below the head."""
    cw = rows(ents[f"/{label}/wires/contact_wire"], ":strips")
    mw = rows(ents[f"/{label}/wires/messenger_wire"], ":strips")
    drops = rows(ents[f"/{label}/wires/droppers"], ":strips")
    panto = rows(ents[f"/{label}/wires/pantograph"], ":strips")
    assert len(cw) == len(mw) == len(drops) == len(panto) > 1
    for (_, c), (_, m), (_, d), (_, p) in zip(cw, mw, drops, panto):
        c, m = np.array(c[0]), np.array(m[0])
        assert np.all(m[:, 1] < c[:, 1])  # drawn y down: the messenger is higher at every node
        for seg in d:
            (x0, y_cw), (x1, y_mw) = seg
            assert x0 == x1 and y_mw < y_cw  # each dropper hangs from the messenger down to the CW
        head, frame = np.array(p[0]), np.array(p[1])
        assert frame[-1][1] > head[0][1]  # the roof below the head
        wire = np.interp(head[:, 0].mean(), c[:, 0], c[:, 1])
        assert head[0][1] >= wire - vscale * 0.010


def first_position(ents: dict) -> int:
    """The first instant of the position timeline [mm], where the viewer opens."""
    return min(
        min(c.to_record_batch().column("position_mm").to_pylist())
        for cs in ents.values()
        for c in cs
        if not c.is_static and "position_mm" in c.timeline_names
    )


def timed(chunks, suffix: str, position: bool | None = None) -> list[tuple[float, object]]:
    """(time [s], value) of the column ending in `suffix` in the rows on the time timeline;
    position True/False: only those also on / not on the position timeline."""
    out = []
    for c in chunks:
        if c.is_static or "time" not in c.timeline_names:
            continue
        if position is not None and ("position_mm" in c.timeline_names) != position:
            continue
        rb = c.to_record_batch()
        name = next(n for n in rb.schema.names if n.endswith(suffix))
        out += list(zip(np.array(rb.column("time").cast(pa.int64()).to_pylist()) / 1e9, rb.column(name).to_pylist()))
    return sorted(out, key=lambda r: r[0])


def check_opening(ents: dict, label: str, speed_kmh: float) -> None:
    """At the analysis section's start, the first instant, the wires are drawn: the frame
    taken last before it (or at it), the same frame as on the time timeline."""
    cw = ents[f"/{label}/wires/contact_wire"]
    on = [(x, v) for x, v in rows(cw, ":strips") if x is not None]
    assert on[0][0] == ANALYSIS_MM[0] and on[1][0] > ANALYSIS_MM[0], label
    v = speed_kmh / 3.6
    t_frame = np.floor((ANALYSIS_MM[0] - RUN_MM[0]) / 1000 / v * 25 + 1e-9) / 25  # 25 frames a second
    same = [value for t, value in timed(cw, ":strips") if abs(t - t_frame) < 1e-6]
    assert same == [on[0][1]], label


def check_run_in(ents: dict, label: str) -> None:
    """The rows before the analysis section are on the time timeline alone: the raw force at
    every record sample of the run, the frames of the wires from time 0, without a gap."""
    for path, part, per_s in (
        (f"/{label}/force/raw", ":scalars", 1000),
        (f"/{label}/wires/contact_wire", ":strips", 25),
    ):
        t_in = [t for t, _ in timed(ents[path], part, position=False)]
        t_on = [t for t, _ in timed(ents[path], part, position=True)]
        assert t_in and t_on and max(t_in) < min(t_on), path
        np.testing.assert_allclose(np.diff(t_in + t_on), 1.0 / per_s, atol=2e-9, err_msg=path)  # whole ns


def check_plots(views: dict, ents: dict, label: str) -> None:
    """Each plot's x range (a span around the cursor, or the position timeline from its first
    instant to the run's end), and its legend's room:
    the data stay below the top LEGEND_ROOM of a plot that shows a legend."""
    plots = {v["name"]: v for v in views.values() if v["class"] == "TimeSeries" and v["origin"].startswith(label)}
    near = {n: v for n, v in plots.items() if v["x"][0][0] == "CursorRelative"}
    whole = {n: v for n, v in plots.items() if v["x"][0][0] == "Absolute"}
    assert len(near) == 4 and len(whole) == 1, plots
    for n, v in near.items():
        half = -v["x"][0][1]
        assert v["x"] == (("CursorRelative", -half), ("CursorRelative", half)), n
        assert half == (SPAN_MM if "dropper" not in n else 8_000), n
    ((_, w),) = whole.items()
    own = first_position({e: cs for e, cs in ents.items() if e.startswith(f"/{label}/")})
    assert w["x"][0][1] == own and w["x"][1][1] >= 0.99 * RUN_MM[1]
    assert w["legend"] is False
    for n, v in near.items():
        lo, hi = v["y"]
        data = np.concatenate([scalars(cs) for e, cs in ents.items() if shown(v, e)])
        assert data.size and lo <= data.min() and data.max() <= lo + (hi - lo) * (1 - LEGEND_ROOM) + 1e-9, n


@pytest.fixture(scope="module")
def run_rrd(tmp_path_factory):
    path = tmp_path_factory.mktemp("bp") / "run.rrd"
    assert main(["run", "--speed", "250", "--rrd", str(path)] + FAST) == 0
    return path


def test_run_opens_on_the_wires_with_the_ranges_set(run_rrd):
    views, panel = blueprint(run_rrd)
    check_time_panel(panel)
    ents = entities(run_rrd)
    # the viewer opens at the first instant of the position timeline: the analysis section's
    # start, with the wires drawn there (frames 2.78 m apart at 250 km/h: the run-in's last one)
    assert first_position(ents) == ANALYSIS_MM[0]
    check_opening(ents, "250_kmh", 250.0)
    # the run-in before it is on the time timeline alone, every trace and frame of it
    check_run_in(ents, "250_kmh")
    wires = named(views, "250_kmh: wires, heights ×15 (150 m around the pantograph)")
    assert wires["class"] == "2D" and wires["origin"] == "250_kmh/wires"
    check_upward(ents, "250_kmh")
    # the bounds hold the drawing: 150 m window, the messenger's top and the scale's labels
    b = wires["bounds"]
    assert b["x_range"][0] < -75 and b["x_range"][1] > 75
    ys = [y for _, strips in rows(ents["/250_kmh/wires/messenger_wire"], ":strips") for y in np.array(strips[0])[:, 1]]
    assert b["y_range"][0] < min(ys) and b["y_range"][1] > 0.45 * 15
    # the height scale: 0 mm at the CW's design level, 1200 mm at the messenger's height
    labels = dict(
        zip(
            rows(ents["/250_kmh/wires/scale/labels"], ":labels")[0][1],
            [tuple(p) for p in rows(ents["/250_kmh/wires/scale/labels"], ":positions")[0][1]],
        )
    )
    assert labels["0 mm"][1] == 0 and labels["1200 mm"][1] == pytest.approx(-15 * 1.2)
    check_plots(views, ents, "250_kmh")
    spec = named(views, "spectrum")
    assert spec["class"] == "2D" and spec["origin"] == "250_kmh/spectrum"
    line = np.array(rows(ents["/250_kmh/spectrum/psd"], ":strips")[0][1][0])
    assert np.all(np.diff(line[:, 0]) > 0) and line[:, 1].max() <= 0  # frequency rightward, PSD upward from 0
    stats = named(views, "statistics (analysis section)")
    assert stats["class"] == "TextDocument"
    text = rows(ents["/250_kmh/statistics"], ":text")[0][1][0]
    assert text.count("\n| ") == 9  # a header and the eight quantities, one row each


def test_the_run_in_kept_opens_at_the_run_start(tmp_path):
    path = tmp_path / "in.rrd"
    assert main(["run", "--speed", "250", "--rrd", str(path), "--rrd-run-in"] + FAST) == 0
    views, panel = blueprint(path)
    check_time_panel(panel)
    ents = entities(path)
    assert first_position(ents) == RUN_MM[0]  # the static state at the run's start
    assert all("position_mm" in c.timeline_names for cs in ents.values() for c in cs if not c.is_static)
    check_plots(views, ents, "250_kmh")


def test_comparison_opens_on_both_runs(run_rrd, tmp_path):
    other = tmp_path / "fast.rrd"
    assert main(["run", "--speed", "300", "--rrd", str(other)] + FAST) == 0
    merged = tmp_path / "m.rrd"
    assert main(["view", str(run_rrd), str(other), "--out", str(merged), "--no-viewer"]) == 0
    views, panel = blueprint(merged)
    check_time_panel(panel)
    ents = entities(merged)
    assert first_position(ents) == ANALYSIS_MM[0]  # where every run has its wires drawn
    for label, speed in (("run_250_kmh", 250.0), ("fast_300_kmh", 300.0)):
        assert named(views, f"{label}: wires, heights ×15 (150 m around the pantograph)")["origin"] == f"{label}/wires"
        check_opening(ents, label, speed)
        check_upward(ents, label)
        check_plots(views, ents, label)  # each run's own tab
    near = named(
        views, "filtered contact force [N] ± one span of the pantograph; x: position [mm]; Play: 20 m of line/s"
    )
    assert near["x"] == (("CursorRelative", -SPAN_MM), ("CursorRelative", SPAN_MM))
    data = np.concatenate([scalars(ents[f"/{lb}/force/filtered"]) for lb in ("run_250_kmh", "fast_300_kmh")])
    lo, hi = near["y"]
    assert lo <= data.min() and data.max() <= lo + (hi - lo) * (1 - LEGEND_ROOM)
    # over the runs: each run's analysis section and EN ranges beside its force
    whole = next(v for v in views.values() if v["name"].endswith(" m [N]; bars: sections, lines: EN ranges"))
    for label in ("run_250_kmh", "fast_300_kmh"):
        assert shown(whole, f"/{label}/force/analysis_section") and shown(whole, f"/{label}/force/en50318/actual_max")
    # one statistics table, a column a run, each run's own values
    table = named(views, "statistics (analysis section), a column a run")
    assert table["class"] == "TextDocument" and table["origin"] == "/compare/statistics"
    text = rows(ents["/compare/statistics"], ":text")[0][1][0]
    assert "| quantity | run_250_kmh | fast_300_kmh |" in text and text.count("\n| ") == 9
    for label, speed in (("run_250_kmh", 250), ("fast_300_kmh", 300)):
        own = rows(ents[f"/{label}/statistics"], ":text")[0][1][0]
        sigma = next(line for line in own.splitlines() if line.startswith("| σ [N]")).split("|")[3].strip()
        assert sigma in next(line for line in text.splitlines() if line.startswith("| σ [N]")), speed


def test_campaign_scatters_and_worst_variants_upward(tmp_path):
    from test_sweep import write

    path = write(tmp_path, chunk=5, extra="nominal = true")
    out = tmp_path / "c"
    assert main(["sweep", str(path), "--out", str(out), "--quiet", "--rrd", "--rrd-worst", "1"]) == 0
    rrd = out / "campaign.rrd"
    views, panel = blueprint(rrd)
    ents = entities(rrd)
    import pyarrow.parquet as pq

    t = pq.read_table(out / "table.parquet").to_pydict()
    # sigma against the speed: the largest sigma is drawn highest, the fastest variant furthest right
    pts = np.array(rows(ents["/campaign/scatter/std_N/run.speed_kmh/points"], ":positions")[0][1])
    std, speed = np.array(t["std_N"]), np.array(t["run.speed_kmh"])
    assert pts[np.argmax(std), 1] == pts[:, 1].min() and pts[np.argmin(std), 1] == pts[:, 1].max()
    assert pts[np.argmax(speed), 0] == pts[:, 0].max()
    assert named(views, "σ [N] vs speed_kmh [km/h]")["class"] == "2D"
    axes = rows(ents["/campaign/scatter/std_N/run.speed_kmh/axes"], ":labels")[0][1]
    assert "σ [N]" in axes and "speed_kmh [km/h]" in axes and "220" in axes and "260" in axes
    # round ticks on both axes; the dropper errors in mm
    ticks = [float(a.replace(" ", "")) for a in axes if a.replace(" ", "").replace(".", "").lstrip("-").isdigit()]
    assert all(abs(t / 10 - round(t / 10)) < 1e-9 for t in ticks if t >= 200)
    errs = next(
        k for k in ents if k.startswith("/campaign/scatter/std_N/") and "length_error" in k and k.endswith("/axes")
    )
    assert "length_error rms [mm]" in rows(ents[errs], ":labels")[0][1]
    # sigma / Fm: the quality criterion's line across the plot, within the y axis drawn
    lim = rows(ents["/campaign/scatter/sigma_over_fm/run.speed_kmh/limit_labels"], ":labels")[0][1]
    assert lim == ["<= 0.3 (quality)"]
    line = np.array(rows(ents["/campaign/scatter/sigma_over_fm/run.speed_kmh/limits"], ":strips")[0][1][0])
    assert line[0, 1] == line[1, 1] and -70.0 - 1e-9 <= line[0, 1] <= 1e-9
    traced = sorted({p.strip("/").split("/")[0] for p in ents if p.endswith("/force/raw")})
    assert traced
    for label in traced:
        check_upward(ents, label)
    assert panel["timeline"] == "position_mm" and panel["fps"] == PLAY_MM_PER_S


def test_a_train_names_each_pantograph_in_its_colour_and_its_statistics_side_by_side(tmp_path):
    path = tmp_path / "train.rrd"
    args = ["run", "--preset", "line-55m-double", "--speed", "300", "--rrd", str(path), "--elements", "4"]
    assert main(args + ["--dt", "5e-4"]) == 0
    views, _ = blueprint(path)
    ents = entities(path)
    from warpcat.viz.geometry import PANTOGRAPH_COLORS

    # the wire view: each contact point labelled, in its pantograph's colour
    c = ents["/300_kmh/wires/contact_point"]
    labels = [x for _, x in rows(c, ":labels") if x][0]
    assert labels == ["P1", "P2 (−200 m)"]
    colors = [x for _, x in rows(c, ":colors") if x][0]
    rgba = [tuple((int(u) >> s) & 255 for s in (24, 16, 8)) for u in colors]
    assert rgba == [PANTOGRAPH_COLORS[0], PANTOGRAPH_COLORS[1]]
    wires = next(v for v in views.values() if v["origin"].endswith("/wires"))
    assert "350 m, 75 m ahead of P1 to 75 m behind the last" in wires["name"]
    scale = [x for _, x in rows(ents["/300_kmh/wires/scale/labels"], ":labels")][0]
    assert "-200 m" in scale and "0 (P1)" in scale  # the length scale reaches the last pantograph
    # the force plot: the trailing pantograph named as in the wire view
    names = [x for _, x in rows(ents["/300_kmh/force/train/pantograph_2"], ":names")]
    assert names[0] == ["P2 (−200 m) filtered 20 Hz"]
    # one statistics table, a column per pantograph, naming the design and not Validation 1
    text = rows(ents["/300_kmh/statistics"], ":text")[0][1][0]
    assert text.startswith("**line-55m-double, 300 km/h**") and "Validation 1" not in text
    assert "| quantity | P1 | P2 (−200 m) |" in text and text.count("\n| ") == 9


def test_round_ticks_limits_and_units_of_a_campaign_scatter():
    from warpcat.design.presets import preset
    from warpcat.viz.campaign import input_axis, limits, nice_ticks, pick, tick_text

    t, step = nice_ticks(29.97, 33.87)  # the data's min and max: round ticks around them, at most 5
    assert step == 2.0 and t.tolist() == [28.0, 30.0, 32.0, 34.0]
    t, step = nice_ticks(0.0021, 0.0049)
    assert [tick_text(x, step) for x in t] == ["0.002", "0.003", "0.004", "0.005"]
    d = preset("en50318-2002")
    assert input_axis("catenary.droppers.length_error (rms of the line)", d) == ("length_error rms [mm]", 1000.0)
    assert input_axis("catenary.contact_wire.tension", d) == ("tension [N]", 1.0)
    en = limits("max_N", 250, True, [("max_N", "<=", 350.0, True)])
    from warpcat.post.en50318 import RANGES_2002

    assert [v for v, _, _ in en] == [*RANGES_2002[250]["max_N"], 350.0] and en[-1][1] == "<= 350 (TSI, assumed)"
    assert limits("max_N", 250, False, []) == []  # EN ranges judge the reference model only
    # eight variants: one worst by each measure, the best, the nominal
    cols = {
        "status": np.array(["ok"] * 8),
        "variant": np.arange(8),
        "sample": np.arange(8),
        "grid_point": np.zeros(8, int),
        "std_N": np.arange(8.0),
        "min_N": np.arange(8.0)[::-1].copy(),
        "sigma_over_fm": np.arange(8.0) / 100,
    }
    assert sorted(pick(cols, nominal=True, k=3)) == [0, 7]
    # sixteen: two worst by each measure (7 and 15 both ways), the best (0)
    twice = {k: np.concatenate([v, v]) for k, v in cols.items()} | {"variant": np.arange(16)}
    assert sorted(pick(twice, nominal=False, k=3)) == [0, 7, 15]


def test_an_optimisation_compares_nominal_and_optimised_with_their_statistics(tmp_path):
    f = tmp_path / "tiny.toml"
    f.write_text(
        '[optimise]\nname = "tiny"\ndesign = "en50318-2002"\nmethod = "SLSQP"\nmax_iterations = 1\n\n'
        '[speeds]\nkmh = [250.0]\n\n[objective]\nkind = "sigma_over_fm"\n\n'
        '[variables]\ndroppers = "position"\nsymmetric = true\n\n[bounds]\ndropper_mm = 20.0\n\n'
        '[gradient]\nkind = "forward"\nstep_mm = 0.5\n\n[run]\nelements = 4\ndt = 1e-3\n'
    )
    out = tmp_path / "out"
    assert main(["optimise", str(f), "--out", str(out), "--quiet"]) == 0
    rrd = out / "comparison.rrd"
    views, panel = blueprint(rrd)
    check_time_panel(panel)
    ents = entities(rrd)
    for label in ("nominal", "optimised"):
        check_upward(ents, label)
    text = rows(ents["/compare/statistics"], ":text")[0][1][0]
    assert "| quantity | EN range | nominal | optimised |" in text and text.count("\n| ") == 9
    assert named(views, "statistics (analysis section), a column a run")["origin"] == "/compare/statistics"


def test_an_overlap_draws_both_wires_marks_the_one_in_contact_and_judges_both_sections(tmp_path):
    """13 spans of the reference line as two sections joined by a 3-span overlap (masts 5-8,
    300-480 m), the wires crossing at 390 m: each frame draws both sections' contact wires, the
    one the head touches in full colour; the force plot has the force on each wire; the
    statistics panel and the force plot have the second analysis section (the overlap)."""
    d = preset("en50318-2002")
    d.catenary.n_spans = 13
    d.catenary.sections = Sections(starts=[0, 5], ends=[8, 13], overlaps=[Overlap()])
    d.run.second_analysis = [300.0, 480.0]
    d.validate()
    design = tmp_path / "overlap.toml"
    design.write_text(design_to_toml(d))
    path = tmp_path / "overlap.rrd"
    args = ["run", "--design", str(design), "--speed", "250", "--elements", "4", "--dt", "5e-4", "--rrd", str(path)]
    assert main(args) == 0
    ents = entities(path)
    cw = ents["/250_kmh/wires/contact_wire"]
    strips = [s for x, s in rows(cw, ":strips") if x is not None]
    framed = [(x, c) for x, c in rows(cw, ":colors") if x is not None]
    colors = [[tuple((int(u) >> s) & 255 for s in (24, 16, 8)) for u in c] for _, c in framed]
    xs = [x / 1000.0 for x, _ in framed]
    assert strips and all(len(s) == 2 for s in strips)  # both sections' contact wires in every frame
    touched = {
        "leaving": [c for x, c in zip(xs, colors) if 250.0 < x < 360.0],
        "entering": [c for x, c in zip(xs, colors) if 420.0 < x < 470.0],
    }
    assert touched["leaving"] and all(c == [CW_COLOR, CW_AWAY_COLOR] for c in touched["leaving"])
    assert touched["entering"] and all(c == [CW_AWAY_COLOR, CW_COLOR] for c in touched["entering"])
    # the force on each wire, the second analysis section's bar, its statistics
    assert {"/250_kmh/force/wires/section_1", "/250_kmh/force/wires/section_2"} <= set(ents)
    bar = rows(ents["/250_kmh/force/second_analysis_section"], ":names")
    assert bar[0][1] == ["second analysis section 300–480 m"]
    text = rows(ents["/250_kmh/statistics"], ":text")[0][1][0]
    assert "**second analysis section 300–480 m**" in text and text.count("| σ") == 2
    # the bar in the whole-run plot (named in its title), not in the plot around the pantograph
    views, _ = blueprint(path)
    overview = [v for v in views.values() if v["name"].startswith("run ") and v["origin"].strip("/") == "250_kmh/force"]
    near = [v for v in views.values() if v["name"].startswith("contact force [N]")]
    assert overview and near and "yellow: second 300–480 m" in overview[0]["name"]
    assert shown(overview[0], "/250_kmh/force/second_analysis_section")
    assert not shown(near[0], "/250_kmh/force/second_analysis_section")
    assert named(views, "statistics (analysis sections)")
