"""`warpcat bench`: the figures of a tiny run, and its options refused by name."""

import contextlib
import io
import json
import math

import pytest

from warpcat.cli.main import main
from warpcat.design.presets import preset
from warpcat.post.window import margin
from warpcat.studies.bench import MONTE_CARLO_BATCH, render

TINY = [
    "bench",
    "--batches",
    "1",
    "2",
    "--steps",
    "3",
    "--integrators",
    "newmark",
    "--cases",
    "monte-carlo",
    "speed-spread",
]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """One tiny benchmark (both cases, Newmark, batches 1 and 2, 3 steps), printed as JSON and
    saved with --results."""
    out = tmp_path_factory.mktemp("bench")
    buf, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        rc = main(TINY + ["--json", "--threads", "2", "--results", str(out)])
    return rc, buf.getvalue(), err.getvalue(), out


def _positive(x):
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


def test_json_has_a_row_per_case_and_batch_with_positive_figures(tiny):
    rc, out, err, _ = tiny
    assert rc == 0, err
    data = json.loads(out)  # stdout is only the JSON (progress goes to stderr)
    assert data["provenance"]["command"]
    assert data["steps"] == 3 and data["threads"] == 2
    rows = data["rows"]
    assert [(r["integrator"], r["case"], r["batch"]) for r in rows] == [
        ("newmark", "speed-spread", 1),
        ("newmark", "speed-spread", 2),
        ("newmark", "monte-carlo", 1),
        ("newmark", "monte-carlo", 2),
    ]
    for r in rows:
        for key in [
            "wall_s",
            "variant_steps_per_s",
            "sim_s_per_wall_s",
            "setup_s",
            "setup_per_variant_ms",
            "memory_per_variant_KiB",
            "vs_scipy",
            "dt_s",
        ]:
            assert _positive(r[key]), (key, r)
        assert r["steps"] == 3 and r["variants_run"] == r["batch"] and r["elements"] >= 1
        assert r["threads"] == min(2, r["batch"])
        assert r["host_peak_GiB"] is None or _positive(r["host_peak_GiB"])
        assert math.isclose(r["sim_s_per_wall_s"], r["variant_steps_per_s"] * r["dt_s"])
        assert math.isclose(r["variant_steps_per_s"], r["batch"] * 3 / r["wall_s"])
        assert math.isclose(r["setup_per_variant_ms"], 1e3 * r["setup_s"] / r["batch"])
    ref = data["reference"]
    assert _positive(ref["sim_s_per_wall_s"]) and ref["steps"] == 3
    r = rows[0]
    assert math.isclose(r["vs_scipy"], r["sim_s_per_wall_s"] / ref["sim_s_per_wall_s"])


def test_monte_carlo_run_is_projected_from_the_largest_batch(tiny):
    _, out, _, _ = tiny
    data = json.loads(out)
    (p,) = data["projection"]
    src = next(r for r in data["rows"] if r["case"] == "monte-carlo" and r["batch"] == 2)
    assert p["projected"] is True and p["batch"] == MONTE_CARLO_BATCH and p["from_batch"] == 2
    design = preset("en50318-2002")  # at 250 km/h in steps of dt: the whole line, and where the answer is complete
    x0, x1 = design.run.span_range(design.catenary)
    assert p["line_steps"] == math.ceil((x1 - x0) / (250 / 3.6 * src["dt_s"])) > 10_000
    a1 = design.run.analysis_range(design.catenary)[1]
    end = a1 + margin(design.run, design.catenary, 250.0)
    assert p["full_run_steps"] == math.ceil((end - x0) / (250 / 3.6 * src["dt_s"])) < p["line_steps"]
    assert math.isclose(p["setup_s"], src["setup_per_variant_ms"] * 1e-3 * MONTE_CARLO_BATCH)
    assert math.isclose(
        p["total_s"], p["setup_s"] + p["full_run_steps"] / src["variant_steps_per_s"] * MONTE_CARLO_BATCH
    )


def test_results_file_renders_both_tables(tiny):
    _, out, _, d = tiny
    saved = json.loads((d / "bench.json").read_text())
    assert saved["rows"] == json.loads(out)["rows"]
    md = (d / "bench.md").read_text()
    assert md == render(saved).rstrip() + "\n"
    assert "| newmark | monte-carlo | scalar | 2 | 2 |" in md and "| newmark | speed-spread | scalar | 1 | 1 |" in md
    assert "scipy-reference" in md and "total (projected)" in md


@pytest.mark.parametrize(
    "argv, words",
    [
        (
            ["bench", "--cases", "speed-spread", "sweep"],
            "--cases = 'sweep': each must be one of speed-spread, monte-carlo",
        ),
        (["bench", "--integrators", "rk4"], "--integrators = 'rk4': each must be one of newmark, explicit"),
        (["bench", "--threads", "0"], "--threads = 0: must be an integer >= 1"),
        (["bench", "--threads", "-3"], "--threads = -3: must be an integer >= 1"),
        (["bench", "--steps", "0"], "--steps = 0: must be an integer >= 1"),
        (["bench", "--batches", "4", "0"], "--batches = 0: each must be an integer >= 1"),
        (["bench", "--name", "../bench"], "--name = '../bench': must be a file name"),
    ],
)
def test_bad_options_are_refused_by_name(argv, words, capsys):
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_tolerance_case_runs_mixed_packs_and_the_scalar_comparison():
    """Every variant its own tensions: packs of one group would be padding, so Newmark runs
    mixed packs, and the same batch a variant a thread for comparison."""
    from warpcat.studies.bench import bench

    data = bench(batches=[16], steps=2, reference=False, cases=["tolerance"], integrators=["newmark"], threads=2)
    assert [(r["case"], r["packing"], r["batch"]) for r in data["rows"]] == [
        ("tolerance", "mixed", 16),
        ("tolerance", "scalar", 16),
    ]
    assert {(p["case"], p["packing"]) for p in data["projection"]} == {("tolerance", "mixed"), ("tolerance", "scalar")}


def test_host_peak_memory_is_the_high_water_mark_since_the_reset():
    import numpy as np

    from warpcat.studies import bench as b

    b._reset_peak_memory()
    before = b._peak_memory_GiB()
    if before is None:
        pytest.skip("no /proc/self/status VmHWM on this system")
    # 256 MiB of fresh pages, touched, then unmapped (a heap allocation could reuse resident memory)
    import mmap

    big = mmap.mmap(-1, 2**28)
    np.frombuffer(big, dtype=np.uint8)[:] = 1
    big.close()
    after = b._peak_memory_GiB()
    assert after - before > 0.24  # the freed array still counts: a high-water mark
    b._reset_peak_memory()
    assert b._peak_memory_GiB() < after - 0.2  # a new mark from the current size
