"""rerun recordings read back with rerun's own reader: entities, timelines, blueprint, sample
counts, the logged force against the result, and the wire geometry of a frame against the
kernel's state at that step."""

import collections

import numpy as np
import pyarrow as pa
import pytest

from warpcat.cli.main import main
from warpcat.design.presets import preset
from warpcat.dynamics.batch import run_batch

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

FAST = ["--elements", "4", "--dt", "1e-3"]


def read(path):
    """entity path -> list of record batches (time-ordered chunks), and the reader."""
    reader = RrdReader(path)
    out = collections.defaultdict(list)
    for c in reader.stream().to_chunks():
        out[c.entity_path].append(c)
    return out, reader


def blueprint_views(reader) -> set[tuple[str, str]]:
    """(view class, space origin) of every view in the recording's blueprint."""
    out = set()
    for c in reader.stream(store=reader.blueprints()[0]).to_chunks():
        rb = c.to_record_batch()
        if "ViewBlueprint:space_origin" in rb.schema.names:
            out.add(
                (
                    rb.column("ViewBlueprint:class_identifier").to_pylist()[0][0],
                    rb.column("ViewBlueprint:space_origin").to_pylist()[0][0],
                )
            )
    return out


def column(chunks, suffix):
    """(time [s], position [mm], value) of the component column ending in `suffix`, sorted by
    time (static rows first)."""
    rows = []
    for c in chunks:
        rb = c.to_record_batch()
        name = next((n for n in rb.schema.names if n.endswith(suffix)), None)
        if name is None:
            continue
        t = (
            (np.array(rb.column("time").cast(pa.int64()).to_pylist()) / 1e9).tolist()
            if "time" in rb.schema.names
            else [None] * rb.num_rows
        )
        x = rb.column("position_mm").to_pylist() if "position_mm" in rb.schema.names else [None] * rb.num_rows
        rows += list(zip(t, x, rb.column(name).to_pylist()))
    rows.sort(key=lambda r: (r[0] is not None, r[0]))
    return rows


def test_run_recording_reads_back(tmp_path):
    from warpcat.viz.geometry import GeometrySettings
    from warpcat.viz.recording import Recording

    design = preset("en50318-2002")
    x0, _ = design.run.span_range(design.catenary)
    dt = 1.25e-4
    fps = 100.0  # a frame every 80 steps, every 10th record sample (record_dt 1 ms)
    steps = 3000  # to x = 55.6 m, where the dropper ahead of the pantograph is slack
    path = tmp_path / "r.rrd"
    # the run-in on the position timeline too: these 3000 steps end long before the analysis section
    settings = GeometrySettings(fps=fps, window_m=0.0, run_in=True)
    rec = Recording({0: "250_kmh"}, path=path, settings=settings, design=design)
    res = run_batch(design, {"speed_kmh": [250.0]}, dt=dt, max_steps=steps, snapshots=rec.snapshots(x0))
    rec.log_result(res)
    rec.close()

    ents, reader = read(path)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    assert {
        ("2D", "250_kmh/wires"),
        ("TimeSeries", "250_kmh/force"),
        ("TimeSeries", "250_kmh/pantograph"),
        ("TimeSeries", "250_kmh/uplift_mm"),
        ("TimeSeries", "250_kmh/droppers"),
        ("TextDocument", "250_kmh/statistics"),
    } <= blueprint_views(reader)
    for e in [
        "force/raw",
        "force/filtered",
        "force/en50318/actual_max",
        "force/en50318/actual_min",
        "force/analysis_section",
        "pantograph/head",
        "pantograph/frame",
        "uplift_mm/mast_05",
        "statistics",
        "view",
        "wires/contact_wire",
        "wires/messenger_wire",
        "wires/droppers",
        "wires/pantograph",
        "wires/contact_point",
        "wires/masts",
        "wires/scale/lines",
        "wires/scale/labels",
        "droppers/span_01/dropper_5",
    ]:
        assert f"/250_kmh/{e}" in ents, e
    for c in ents["/250_kmh/force/raw"] + ents["/250_kmh/wires/contact_wire"]:
        assert c.is_static or set(c.timeline_names) == {"time", "position_mm"}

    n = res.nrec(0)
    raw = column(ents["/250_kmh/force/raw"], ":scalars")
    assert len(raw) == n == steps * dt / 1e-3
    np.testing.assert_array_equal(np.array([r[2][0] for r in raw]), res.fc[0, :n])
    # position timeline: the pantograph's position in mm at the middle of each sample
    np.testing.assert_array_equal([r[1] for r in raw], np.rint(res.sample_x(0) * 1000).astype(np.int64))

    frames = column(ents["/250_kmh/wires/contact_wire"], ":strips")
    every = round(1 / (fps * dt))
    assert len(frames) == steps // every + 1  # the static state at time 0, then a frame every `every` steps
    assert frames[0][0] == 0.0 and frames[0][1] == round(1000 * x0)
    # frame k is the state after step k every - 1: rerun the same variant that far and
    # compare with the kernel's final displacement (positions are float32 in rerun)
    k = len(frames) - 1
    end = run_batch(design, {"speed_kmh": [250.0]}, dt=dt, max_steps=k * every, keep_state=True)
    from warpcat.design.variants import make_variants
    from warpcat.dynamics import prepare as mdl

    nd = design.catenary.n_spans * len(design.catenary.droppers.positions)
    prep = mdl.prepare(design, make_variants(design, nd, {"speed_kmh": [250.0]}), "newmark", 30)
    y1 = prep.y1[prep.step1[0]]
    scale = rec.frame.vscale  # heights are logged as -vscale * h (rerun's 2D y points down)
    strip = np.array(frames[k][2][0])
    assert frames[k][0] == pytest.approx(k * every * dt, abs=1e-6)
    np.testing.assert_allclose(strip[:, 0], res.mesh.x, rtol=1e-6)
    np.testing.assert_allclose(strip[:, 1], (-scale * (y1[0::4] + end.u_end[0, 0::4])).astype(np.float32), rtol=1e-6)
    mw = np.array(column(ents["/250_kmh/wires/messenger_wire"], ":strips")[k][2][0])
    np.testing.assert_allclose(mw[:, 1], (-scale * (y1[2::4] + end.u_end[0, 2::4])).astype(np.float32), rtol=1e-6)
    # the frame at time 0 is the static state of step 2
    state = prep.states[0]
    first = np.array(frames[0][2][0])
    np.testing.assert_allclose(first[:, 1], (-scale * (y1[0::4] + state.u2[0::4])).astype(np.float32), rtol=1e-6)
    # droppers: one segment each, red exactly where the kernel state has the dropper slack
    drops = column(ents["/250_kmh/wires/droppers"], ":colors")[k][2]
    s = end.u_end[0, 2::4][res.mesh.dropper_nodes] - end.u_end[0, 0::4][res.mesh.dropper_nodes]
    slack = prep.e0[prep.step1[0]] + s <= 0
    assert slack.any() and not slack.all()
    from warpcat.viz.geometry import SLACK

    red = (SLACK[0] << 24) | (SLACK[1] << 16) | (SLACK[2] << 8) | 0xFF
    np.testing.assert_array_equal(np.array(drops) == red, slack)
    # the dropper forces at the same instant, from the same state
    k_d = design.catenary.droppers.stiffness
    t_frame = k * every * dt
    x_frame = x0 + 250 / 3.6 * t_frame
    near = np.flatnonzero(np.abs(res.mesh.x[res.mesh.dropper_nodes] - x_frame) < rec.settings.dropper_reach_m)
    assert slack[near].any() and not slack[near].all()
    from warpcat.viz.geometry import dropper_names, dropper_path

    names = dropper_names(res.mesh)
    for j in near:
        series = column(ents[f"/250_kmh/droppers/{dropper_path(names[j])}"], ":scalars")
        value = next(r[2][0] for r in series if abs(r[0] - t_frame) < 1e-9)
        assert value == pytest.approx(k_d * max(prep.e0[prep.step1[0]][j] + s[j], 0.0), rel=1e-12, abs=1e-9)


def test_cli_run_and_validate_write_recordings_with_blueprint(tmp_path):
    rrd = tmp_path / "v.rrd"
    assert main(["validate", "--rrd", str(rrd), "--rrd-fps", "10"] + FAST) == 0
    ents, reader = read(rrd)
    assert len(reader.blueprints()) == 1
    for label in ("250_kmh", "300_kmh"):
        assert f"/{label}/wires/contact_wire" in ents and f"/{label}/statistics" in ents
    text = column(ents["/250_kmh/statistics"], ":text")[0][2][0]
    assert "Validation 1, 250 km/h" in text and "| pass |" in text
    rrd = tmp_path / "r.rrd"
    assert main(["run", "--speed", "260", "--rrd", str(rrd)] + FAST) == 0
    ents, _ = read(rrd)
    assert "/260_kmh/force/raw" in ents and "/260_kmh/force/en50318/actual_max" not in ents  # no range at 260
    rrd = tmp_path / "rep.rrd"
    assert main(["run", "--speed", "250", "--repeats", "2", "--rrd", str(rrd)] + FAST) == 0
    ents, _ = read(rrd)
    text = column(ents["/250_kmh/statistics"], ":text")[0][2][0]  # the panel says what one run decides
    assert "Validation 1, 250 km/h" in text and "2 runs, the speed off by k × 1e-09" in text
    assert "decided by one run" in text


@pytest.mark.parametrize("option,value", [("--rrd-fps", "0"), ("--rrd-vscale", "-1"), ("--rrd-window", "nan")])
def test_bad_recording_options_name_the_option(tmp_path, capsys, option, value):
    assert main(["run", "--rrd", str(tmp_path / "x.rrd"), option, value] + FAST) == 2
    err = capsys.readouterr().err
    assert option in err and value in err


def test_campaign_recording_has_scatters_and_the_picked_traces(tmp_path):
    from test_sweep import write

    path = write(tmp_path, chunk=5, extra="nominal = true")
    out = tmp_path / "c"
    assert main(["sweep", str(path), "--out", str(out), "--quiet", "--rrd", "--rrd-worst", "2"]) == 0
    ents, reader = read(out / "campaign.rrd")
    assert ("2D", "campaign/scatter/std_N/run.speed_kmh") in blueprint_views(reader)
    import pyarrow.parquet as pq

    t = pq.read_table(out / "table.parquet").to_pydict()
    n = len(t["variant"])  # 4 grid points x (3 samples + the nominal)
    assert n == 16
    pts = column(ents["/campaign/scatter/std_N/run.speed_kmh/points"], ":positions")[0][2]
    assert len(pts) == n
    assert "/campaign/scatter/sigma_over_fm/catenary.droppers.length_error__rms_of_the_line_/points" in ents
    traced = sorted({p.strip("/").split("/")[0] for p in ents if p.endswith("/force/raw")})
    roles = {r: x for x in traced for r in x.rsplit("_v", 1)[0].split("+")}
    std = np.array(t["std_N"])
    worst = [t["variant"][i] for i in np.argsort(-std)[:2]]
    assert roles["worst_sigma_1"].endswith(f"_v{worst[0]}") and roles["worst_sigma_2"].endswith(f"_v{worst[1]}")
    assert roles["nominal"].endswith("_v0") and "best_sigma_over_fm" in roles
    assert {"worst_min_force_1", "worst_min_force_2"} <= set(roles) and len(traced) <= 2 * 2 + 2
    # a traced variant's recorded force gives the campaign table's statistics
    from warpcat.post import en50318 as en

    name = roles["worst_sigma_1"]
    raw = np.array([r[2][0] for r in column(ents[f"/{name}/force/raw"], ":scalars")])
    filt = en.lowpass(raw, 1000.0, 20.0)
    assert np.std(filt[len(filt) // 4 : 3 * len(filt) // 4]) > 0  # a real trace
    text = column(ents[f"/{name}/statistics"], ":text")[0][2][0]
    assert f"{t['std_N'][t['variant'].index(worst[0])]:.2f}" in text


def test_view_merges_recordings_aligned_on_position(tmp_path):
    a, b = tmp_path / "a.rrd", tmp_path / "b.rrd"
    assert main(["run", "--speed", "250", "--rrd", str(a)] + FAST) == 0
    assert main(["run", "--speed", "300", "--rrd", str(b)] + FAST) == 0
    m = tmp_path / "m.rrd"
    assert main(["view", str(a), str(b), "--out", str(m), "--no-viewer"]) == 0
    ents, reader = read(m)
    assert {("2D", "a_250_kmh/wires"), ("2D", "b_300_kmh/wires"), ("TimeSeries", "/")} <= blueprint_views(reader)
    assert "/a_250_kmh/force/filtered" in ents and "/b_300_kmh/wires/contact_wire" in ents
    fa = column(ents["/a_250_kmh/force/raw"], ":scalars")
    fo = column(read(a)[0]["/250_kmh/force/raw"], ":scalars")
    assert fa == fo
    assert main(["view", str(a), str(b), "--variants", "nope", "--out", str(m), "--no-viewer"]) == 2
