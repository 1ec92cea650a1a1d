"""Slow tier (``uv run pytest -m slow``, about an hour on 2 cores): re-run the physics
tables of the README and fail when a figure moves beyond its stated uncertainty; full runs of
both kernels against their float64 references; the defaults against finer meshes."""

import numpy as np
import pytest

from warpcat.post import en50318 as en
from warpcat.publish import results
from warpcat.studies.convergence import KEYS, convergence_study

pytestmark = pytest.mark.slow

FLOOR = 1e-9
"""Smallest tolerance [N, mm]: a figure with zero stated uncertainty must reproduce to round-off."""


@pytest.fixture(scope="module")
def stored():
    return {
        name: results.load(name)
        for name in ("convergence", "validation-newmark", "validation-explicit", "sensitivity", "formfind")
    }


def _u(stored, integrator, k, q):
    """Stated uncertainty of statistic q of `integrator` at speed index k."""
    return stored["convergence"]["uncertainty"][integrator][k][q]["total"]


def _moved(new: dict, old: dict, tol, where: str) -> list[str]:
    """Statistics of `new` that differ from `old` by more than tol(q)."""
    out = []
    for q in KEYS:
        if abs(new[q] - old[q]) > max(tol(q), FLOOR):
            out.append(f"{where} {q}: {old[q]:.4f} -> {new[q]:.4f} (allowed {tol(q):.4f})")
    if new["contact_loss_pct"] != old["contact_loss_pct"]:
        out.append(f"{where} contact loss: {old['contact_loss_pct']} -> {new['contact_loss_pct']}")
    return out


@pytest.fixture(scope="module")
def fresh_convergence(design):
    return convergence_study(design, progress=False)


def test_convergence_tables_reproduce(stored, fresh_convergence):
    old, new = stored["convergence"], fresh_convergence
    moved = []
    for part in ("mesh", "timestep"):
        for integ, rows in old[part].items():
            assert len(rows) == len(new[part][integ])
            for a, b in zip(rows, new[part][integ]):
                assert (a["elements"], a["dt_s"]) == (b["elements"], b["dt_s"])
                for k in range(len(old["speeds"])):
                    moved += _moved(
                        b["stats"][k],
                        a["stats"][k],
                        lambda q, integ=integ, k=k: _u(stored, integ, k, q),
                        f"{part} {integ} n={a['elements']} dt={a['dt_s']:.3g} speed #{k}",
                    )
    assert not moved, "\n".join(moved)


def test_newmark_default_is_converged_against_finer_meshes_and_steps(fresh_convergence):
    """The Newmark default (the one `validate` uses) against the finest mesh of the study
    (120 elements) and against its step halved: sigma within 1 %, uplift within 1 mm, actual
    max and min within 2.5 % at both speeds. (The explicit default misses this at 300 km/h;
    the README states by how much.)"""
    from warpcat.dynamics.integrators import DEFAULT_ELEMENTS, SCHEMES

    DEFAULT_NEWMARK_DT = SCHEMES["newmark"].default_dt
    from warpcat.studies.convergence import meets_criterion

    mesh = {r["elements"]: r for r in fresh_convergence["mesh"]["newmark"]}
    steps = fresh_convergence["timestep"]["newmark"]
    i = next(i for i, r in enumerate(steps) if r["dt_s"] == DEFAULT_NEWMARK_DT)
    default = mesh[DEFAULT_ELEMENTS["newmark"]]
    assert max(mesh) >= 4 * DEFAULT_ELEMENTS["newmark"] and i + 1 < len(steps)
    assert not meets_criterion(default["stats"], mesh[max(mesh)]["stats"])
    assert not meets_criterion(default["stats"], steps[i + 1]["stats"])


def test_explicit_and_newmark_defaults_agree_within_their_uncertainty(fresh_convergence):
    gap = fresh_convergence["gap"]
    assert gap["common"] and max(g["elements"] for g in gap["common"]) >= 120
    outside = [
        f"speed #{k} {q}: gap {per[q]['gap']:.3f}, bound {per[q]['bound']:.3f}"
        for k, per in enumerate(gap["defaults"])
        for q in KEYS
        if abs(per[q]["gap"]) > per[q]["bound"]
    ]
    assert not outside, "\n".join(outside)


@pytest.mark.parametrize("integrator", ["newmark", "explicit"])
def test_validation_tables_reproduce(design, stored, integrator):
    import copy

    from warpcat.dynamics.batch import run_batch
    from warpcat.post.en50318 import SPEEDS
    from warpcat.studies.validation import statistics_of, validation_data

    d = copy.deepcopy(design)
    d.run.integrator = integrator
    new = validation_data(run_batch(d, {"speed_kmh": list(SPEEDS)}), "en50318-2002")
    old = stored[f"validation-{integrator}"]
    moved = []
    for k, (a, b) in enumerate(zip(old["rows"], new["rows"])):
        assert b["status"] == "ok", b["message"]
        moved += _moved(
            statistics_of(b), statistics_of(a), lambda q, k=k: _u(stored, integrator, k, q), f"{integrator} speed #{k}"
        )
    assert not moved, "\n".join(moved)


def test_sensitivity_table_reproduces(design, stored):
    from warpcat.studies.sensitivity import sensitivity_study

    old, new = stored["sensitivity"], sensitivity_study(design, progress=False)
    moved = []
    assert len(old["cases"]) == len(new["cases"])
    for a, b in zip(old["cases"], new["cases"]):
        assert a["name"] == b["name"]
        for k in range(len(old["speeds"])):
            moved += _moved(
                b["stats"][k], a["stats"][k], lambda q, k=k: _u(stored, "newmark", k, q), f"{a['name']} speed #{k}"
            )
    assert not moved, "\n".join(moved)


def test_formfind_figures_reproduce(design, stored):
    """Form-finding is deterministic float64: its figures reproduce to 1 % (the gaps) and the
    fitted targets stay met (largest error below 1e-3 mm)."""
    from warpcat.studies.formfind import formfind_study

    old, new = stored["formfind"], formfind_study(design, progress=False)
    for r in new["runs"]:
        if r["targets"] == "design":
            assert r["max_error_mm"] < 1e-3
    for part, keys in (("gap", ("cw_height_mm", "dropper_force_pct")), ("analytic", ("corrected_mm", "plain_mm"))):
        assert len(old[part]) == len(new[part])
        for a, b in zip(old[part], new[part]):
            for key in keys:
                assert b[key] == pytest.approx(a[key], rel=0.01), (part, a["elements"], a["presag_m"], key)
    assert new["batch_statics"]["vs_host_m"] < 1e-10


@pytest.mark.parametrize("speed", [250.0, 300.0])
def test_full_newmark_run_matches_the_scipy_reference(design, speed):
    """The whole run at the defaults, both speeds (the fast tier checks the first 4000 steps).
    Measured when written: every statistic within 5.5e-10 (250 km/h) and 1.2e-9 (300 km/h) of
    itself, so within 1.2e-9 of the largest force; the contact-force record within 9.8e-10 and
    1.2e-9 of its largest value."""
    from warpcat.dynamics.batch import run_batch
    from warpcat.reference.scipy_newmark import reference_run

    w = run_batch(design, {"speed_kmh": [speed]}, integrator="newmark")
    r = reference_run(design, speed_kmh=speed)
    assert w.ok(0) and r.ok(0)
    _agree(w, r, stats=5e-9, trace=5e-9)


@pytest.mark.parametrize("speed", [250.0, 300.0])
def test_full_explicit_run_matches_its_reference(design, speed):
    """The whole run at the defaults. Measured when written: every force statistic within
    1e-11 (250 km/h) and 2.9e-12 (300 km/h) of the largest force, the contact-force record within
    2.8e-11 and 1.8e-11 of it (the fast tier measures 1.7e-13 and 8e-14 over 2000 steps)."""
    from warpcat.dynamics.batch import run_batch
    from warpcat.reference.numpy_explicit import reference_explicit_run

    w = run_batch(design, {"speed_kmh": [speed]}, integrator="explicit")
    r = reference_explicit_run(design, speed_kmh=speed)
    assert w.dt == r.dt and w.ok(0) and r.ok(0)
    _agree(w, r, stats=3e-11, trace=1e-10)


def _agree(w, r, stats: float, trace: float) -> None:
    """Kernel run w against reference run r: every force statistic and the contact-force record
    within the given fraction of the record's largest force (a relative test of Fm - 3 sigma,
    a small difference of large numbers, would measure its cancellation), the uplift within
    `stats` of itself."""
    a, b = en.run_statistics(w, 0), en.run_statistics(r, 0)
    n = r.nrec(0)
    scale = np.max(np.abs(r.fc[0, :n]))
    for q in KEYS:
        limit = stats * (abs(b[q]) if q == "uplift_mm" else scale)
        assert abs(a[q] - b[q]) <= limit, (q, a[q], b[q])
    assert np.max(np.abs(w.fc[0, :n] - r.fc[0, :n])) <= trace * scale


def test_the_en50318_campaign_gives_the_validation_figures(design, tmp_path):
    """sweeps/en50318.toml through warpcat sweep: the same statistics as warpcat validate's batch,
    bitwise, and en50318_pass as the ranges say."""
    import pyarrow.parquet as pq

    from warpcat.campaigns import runner as sw
    from warpcat.dynamics.batch import run_batch
    from warpcat.post.en50318 import SPEEDS

    s = sw.sweep("sweeps/en50318.toml", tmp_path / "out", progress=False)
    assert s.complete and s.failed == 0
    rows = pq.read_table(tmp_path / "out" / sw.TABLE).to_pylist()
    batch = run_batch(design, {"speed_kmh": list(SPEEDS)})
    for v, row in enumerate(rows):
        assert row["run.speed_kmh"] == SPEEDS[v] and row["status"] == "ok"
        stats = en.run_statistics(batch, v)
        assert all(row[k] == stats[k] for k in stats)
        assert row["en50318_pass"] == all(c.passed for c in en.check_ranges(stats, SPEEDS[v]))
