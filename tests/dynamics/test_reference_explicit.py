"""The Warp explicit driver against its float64 SciPy transcription (warpcat.reference.numpy_explicit)."""

import copy

import numpy as np
import pytest

from warpcat.design.presets import preset
from warpcat.dynamics.batch import run_batch
from warpcat.reference import numpy_explicit as rex

ELEMENTS = 15
"""Elements between droppers: dt = 5e-4 s on this mesh."""
STEPS = 2000
"""1 s of travel: past the mast at 60 m and about ten droppers at either speed."""


@pytest.fixture(scope="module")
def design():
    """The reference case with the analysis section moved onto the short run (x in [40, 120] m),
    so that the analysis-step and contact-loss counters are exercised."""
    d = copy.deepcopy(preset("en50318-2002"))
    d.run.analysis_start, d.run.analysis_end = 40.0, 120.0
    return d


def _both(design, overrides, monkeypatch):
    """(Warp result, reference result, droppers that went slack in the reference run)."""
    slack = set()
    force = rex._dropper_force

    def spy(s, u):
        slack.update(np.flatnonzero((s.st.e0 > 0) & (s.st.e0 + s.B @ u <= 0)).tolist())
        return force(s, u)

    monkeypatch.setattr(rex, "_dropper_force", spy)
    w = run_batch(design, overrides, integrator="explicit", elements=ELEMENTS, max_steps=STEPS)
    r = rex.reference_explicit_run(design, overrides=overrides, elements=ELEMENTS, max_steps=STEPS)
    return w, r, slack


def _assert_same_run(w, r):
    """Same dt, steps, flags and counters; the float32 traces within one float32 ulp (both
    measured identical: the records are rounded to float32 from values equal to round-off)."""
    assert r.integrator == "reference-explicit"
    assert (w.dt, w.record_dt, w.nsteps[0]) == (r.dt, r.record_dt, r.nsteps[0])
    assert w.status[0] == r.status[0] == 0
    assert (w.n_analysis[0], w.n_loss[0]) == (r.n_analysis[0], r.n_loss[0])
    assert r.n_analysis[0] > 0
    n = r.nrec(0)
    assert np.max(np.abs(w.panto[0, :n] - r.panto[0, :n])) <= np.spacing(np.abs(r.panto).max())
    assert np.max(np.abs(w.mast[0, :n] - r.mast[0, :n])) <= np.spacing(np.abs(r.mast).max())


def _fc_error(w, r) -> float:
    """Largest |difference| of the contact-force records relative to the largest force [-]."""
    n = r.nrec(0)
    return float(np.max(np.abs(w.fc[0, :n] - r.fc[0, :n])) / np.max(np.abs(r.fc[0, :n])))


@pytest.mark.parametrize(
    "speed_kmh, fc_tol",
    [
        (250.0, 1e-12),  # measured: 1.7e-13 relative; droppers 5-14 went slack
        (300.0, 5e-13),  # measured: 8.0e-14 relative; droppers 5-17 went slack
    ],
)
def test_explicit_kernel_matches_reference(design, monkeypatch, speed_kmh, fc_tol):
    """Same mesh, dt and start state: the traces agree to round-off through dropper slackening."""
    w, r, slack = _both(design, {"speed_kmh": [speed_kmh]}, monkeypatch)
    assert len(slack) >= 5
    _assert_same_run(w, r)
    assert _fc_error(w, r) < fc_tol


def test_contact_loss_counted_alike(design, monkeypatch):
    """A weak uplift (40 N) at 300 km/h loses contact: both count the same steps."""
    w, r, _ = _both(design, {"speed_kmh": [300.0], "uplift_force": [40.0]}, monkeypatch)
    assert r.n_loss[0] > 0  # measured: 81 steps of 1760 in the analysis section
    _assert_same_run(w, r)
    assert _fc_error(w, r) < 2e-13  # measured: 3.6e-14 relative
