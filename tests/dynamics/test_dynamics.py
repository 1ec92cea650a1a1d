"""Step 3: the Warp drivers against the SciPy reference, each other, and themselves."""

import copy

import numpy as np
import pytest

from warpcat.dynamics.batch import run_batch
from warpcat.errors import DesignError, SolveError
from warpcat.kernels.common.structs import STATUS_DIVERGED, STATUS_INVALID, STATUS_NOT_CONVERGED
from warpcat.post import en50318 as en
from warpcat.reference.scipy_newmark import reference_run


@pytest.mark.parametrize("speed, measured", [(250.0, 4.5e-11), (300.0, 2.7e-11)])
def test_newmark_kernel_matches_scipy_reference_step_by_step(design, speed, measured):
    """Same model, mesh, dt and stopping rule: the kernel and the float64 reference agree to
    round-off. 4000 steps of 0.25 ms at 15 elements (1 s, past the first mast and ten droppers, which go
    slack and taut again); the contact-force record agreed to `measured` (relative to its
    largest value) when this test was written."""
    steps, dt = 4000, 2.5e-4
    w = run_batch(design, {"speed_kmh": [speed]}, integrator="newmark", elements=15, dt=dt, max_steps=steps)
    r = reference_run(design, speed_kmh=speed, elements=15, dt=dt, max_steps=steps)
    n = r.nrec(0)
    assert w.nrec(0) == n and w.ok(0) and r.ok(0)
    assert np.max(np.abs(w.fc[0, :n] - r.fc[0, :n])) < 3 * measured * np.max(np.abs(r.fc[0, :n]))
    # the traces are recorded in float32: one unit in the last place of the largest value
    for a, b in ((w.panto[0, :n], r.panto[0, :n]), (w.mast[0, :n], r.mast[0, :n])):
        assert np.max(np.abs(a - b)) <= np.spacing(np.max(np.abs(b)).astype(np.float32))
    assert 1 <= w.max_iterations[0] <= 4 and 1 <= r.max_iterations[0] <= 4  # sweeps / active-set passes


def test_non_converged_newmark_step_flags_the_variant(design):
    """One sweep per step cannot meet the tolerances (the contact force starts each step from
    zero): the variant is not ok, and the message names the first step that failed. The
    reference, allowed one active-set pass, fails at the first step whose slack droppers or
    contact differ from the last step's."""
    d = copy.deepcopy(design)
    d.run.max_iterations = 1
    w = run_batch(d, integrator="newmark", elements=4, dt=1e-3, max_steps=300)
    r = reference_run(d, elements=4, dt=1e-3, max_steps=300)
    assert w.status[0] & STATUS_NOT_CONVERGED and r.status[0] & STATUS_NOT_CONVERGED
    assert not w.ok(0) and w.ran(0)
    assert w.bad_step[0] == 0 and r.bad_step[0] > 0
    assert "not converged at step 0" in w.messages[0] and "run.max_iterations" in w.messages[0]
    with pytest.raises(SolveError, match="variant 0"):
        w.require_ok("a study")
    # with the default iteration budget the same run meets every tolerance
    ok = run_batch(design, integrator="newmark", elements=4, dt=1e-3, max_steps=300)
    assert ok.ok(0) and ok.bad_step[0] == -1


def test_force_residual_is_part_of_the_stopping_rule(design):
    """With loose displacement and rotation tolerances the force residual decides: a tighter
    force tolerance needs more iterations."""
    iters = []
    for tol_f in (1e1, 1e-2, 1e-6):
        d = copy.deepcopy(design)
        d.run.displacement_tolerance, d.run.force_tolerance = 1.0, tol_f
        r = run_batch(d, integrator="newmark", elements=4, dt=1e-3, max_steps=300)
        assert r.ok(0), r.messages
        iters.append(int(r.max_iterations[0]))
    assert iters[0] < iters[1] < iters[2], iters


def test_explicit_step_above_the_limit_is_refused(design):
    with pytest.raises(DesignError) as e:
        run_batch(design, integrator="explicit", dt=1e-2, max_steps=1)
    assert "run.dt" in str(e.value) and "stability limit" in str(e.value)


PERTURBED = {
    "speed_kmh": [250, 300, 200, 250, 280, 250, 230, 260],
    "cw_tension": [20000, 20000, 18000, 22000, 20000, 20000, 19000, 21000],
    "mw_density": [1.07, 1.07, 1.07, 1.2, 1.07, 1.0, 1.07, 1.1],
    "stage_mass": [[7.2, 15.0]] * 4 + [[6.0, 15.0], [7.2, 12.0], [8.0, 16.0], [7.2, 15.0]],
    "uplift_force": [120, 120, 120, 120, 110, 130, 120, 125],
    "stage_damping": [[10.0, 90.0]] * 5 + [[12.0, 80.0], [10.0, 90.0], [10.0, 100.0]],
    "stage_stiffness": [[4200.0, 50.0]] * 6 + [[4000.0, 60.0], [4200.0, 50.0]],
    "steady_arm_mass": [1.0, 1.0, 1.2, 1.0, 1.0, 0.8, 1.0, 1.0],
    "contact_stiffness": [5e4] * 7 + [6e4],
    "dropper_stiffness": [1e5] * 6 + [1.2e5, 1e5],
}


@pytest.mark.parametrize("integrator", ["newmark", "explicit"])
def test_variant_in_a_batch_equals_the_variant_alone(design, integrator):
    steps = 600
    rng = np.random.default_rng(3)
    over = dict(PERTURBED)
    over["dropper_offset"] = rng.uniform(-0.01, 0.01, size=(8, 90))
    batch = run_batch(design, over, integrator=integrator, max_steps=steps)
    for k in (0, 3, 6):
        alone = run_batch(
            design,
            {name: [np.asarray(v)[k]] for name, v in over.items()},
            integrator=integrator,
            dt=batch.dt,
            max_steps=steps,
        )
        n = batch.nrec(k)
        assert n > 0
        assert np.allclose(batch.fc[k, :n], alone.fc[0, :n], rtol=1e-9, atol=1e-9)
        assert np.array_equal(batch.panto[k, :n], alone.panto[0, :n])


def test_bad_variants_are_flagged_and_the_rest_finish(design):
    over = {"uplift_force": [120.0, 1.0e7, 120.0], "cw_tension": [20000.0, 20000.0, -1.0]}
    r = run_batch(design, over, integrator="newmark", max_steps=400)
    assert r.status[0] == 0
    assert r.status[1] & STATUS_DIVERGED and "diverged" in r.messages[1]
    assert r.status[2] & STATUS_INVALID and "cw_tension[2] = -1.0" in r.messages[2]
    alone = run_batch(design, integrator="newmark", max_steps=400)
    n = r.nrec(0)
    assert np.allclose(r.fc[0, :n], alone.fc[0, :n], rtol=1e-12)


def test_low_uplift_loses_contact(design):
    d = copy.deepcopy(design)
    d.pantograph.uplift_force = 40.0
    d.run.speed_kmh = 300.0
    r = run_batch(d, integrator="newmark", elements=4)
    s = en.run_statistics(r, 0)
    assert s["contact_loss_pct"] > 0.0
    assert r.n_loss[0] > 0


def test_memory_of_1024_variants_stays_below_2_gib(design):
    for integrator in ("newmark", "explicit"):
        r = run_batch(design, {"speed_kmh": [250.0] * 1024}, integrator=integrator, max_steps=1)
        assert r.device_bytes < 2 * 2**30, (integrator, r.device_bytes)


def test_newmark_is_second_order_in_dt(design):
    """Head and mast displacement at fixed sample times against a 4x finer step."""
    d = copy.deepcopy(design)
    d.run.record_dt = 2e-3
    t_end = 0.5
    traces = {}
    for dt in (5e-4, 2.5e-4, 1.25e-4, 3.125e-5):
        r = run_batch(d, integrator="newmark", elements=4, dt=dt, max_steps=int(round(t_end / dt)))
        n = int(round(t_end / d.run.record_dt))
        traces[dt] = np.concatenate([r.panto[0, :n, 0], r.mast[0, :n, 1]]).astype(np.float64)
    ref = traces.pop(3.125e-5)
    err = [np.max(np.abs(tr - ref)) for tr in traces.values()]
    order = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    assert err[-1] < 1e-5  # metres
    print("newmark dt errors", err, "orders", order)
    assert order[-1] == pytest.approx(2.0, abs=0.35), (err, order)


def test_explicit_stable_step_estimate_is_sharp(design, monkeypatch):
    """Just below the estimated limit the explicit run is stable, just above it diverges."""
    from warpcat.design.variants import make_variants
    from warpcat.dynamics.integrators import explicit
    from warpcat.dynamics.prepare import prepare

    prep = prepare(design, make_variants(design, 90), "explicit", 30)
    limit = explicit.stable_dt(prep, 0)
    estimate = explicit.stable_dt
    monkeypatch.setattr(explicit, "stable_dt", lambda p, v=None: 10 * estimate(p, v))  # let larger steps through
    below = run_batch(design, integrator="explicit", elements=30, dt=0.99 * limit, max_steps=20000)
    above = run_batch(design, integrator="explicit", elements=30, dt=1.03 * limit, max_steps=20000)
    assert below.status[0] == 0
    assert above.status[0] & STATUS_DIVERGED


def _damped(d):
    d.catenary.damping.alpha, d.catenary.damping.beta = 0.5, 1e-4


def _own_droppers(d):
    d.catenary.droppers.axial_stiffness, d.catenary.droppers.linear_density = 2.0e5, 0.117


@pytest.mark.parametrize("integrator", ["newmark", "explicit"])
@pytest.mark.parametrize(
    "change, steps", [(_damped, (1500, 3000)), (_own_droppers, (3000, 4000))], ids=["damped", "own droppers"]
)
def test_kernels_match_their_references_with_damping_and_with_each_dropper_its_own(design, integrator, change, steps):
    """Mass- and stiffness-proportional damping (the Newmark kernel compiles the stiffness term
    only when beta > 0), and each dropper its own stiffness and mass (EA / L, rho L: every dropper
    different; warpcat.statics.own_droppers): the kernels and the float64 references agree to
    round-off over (Newmark, explicit) `steps`. Measured when written: own droppers 9.9e-12 and
    2.0e-13; damped 3.9e-11 (Newmark, 1500 steps; 1.5e-10 over 3000: the difference grows with
    the run) and 2.5e-14 (explicit)."""
    from warpcat.reference.numpy_explicit import reference_explicit_run

    d = copy.deepcopy(design)
    change(d)
    if integrator == "newmark":
        w = run_batch(d, integrator="newmark", elements=15, dt=2.5e-4, max_steps=steps[0])
        r = reference_run(d, elements=15, dt=2.5e-4, max_steps=steps[0])
    else:
        w = run_batch(d, integrator="explicit", elements=15, max_steps=steps[1])
        r = reference_explicit_run(d, elements=15, max_steps=steps[1])
    n = r.nrec(0)
    assert w.ok(0) and r.ok(0) and w.nrec(0) == n
    err = np.max(np.abs(w.fc[0, :n] - r.fc[0, :n])) / np.max(np.abs(r.fc[0, :n]))
    print(integrator, change.__name__, "agreement", err)
    assert err < 1e-10
