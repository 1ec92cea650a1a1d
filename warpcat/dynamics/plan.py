"""What the host decides about a batch before the device sees it (docs/model.md §5.4): the time
step, the variants that cannot run (flagged, the batch goes on), the steps and record samples
of each, the recorded masts and the device slots."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from warpcat.dynamics.prepare import Prepared
from warpcat.dynamics.slots import Slots, make_slots
from warpcat.kernels.common import structs as ks
from warpcat.post.en50318 import analysis_masts
from warpcat.post.window import answer_steps


@dataclass
class StepPlan:
    """The step-3 plan of a batch."""

    dt: float
    """Time step [s]."""
    every: int
    """Steps per record sample."""
    speeds: np.ndarray
    """Speed of each variant [km/h], shape (nv,)."""
    status: np.ndarray
    """STATUS_INVALID for the variants that cannot run, shape (nv,)."""
    messages: dict[int, str]
    """Why each of those cannot."""
    nsteps: np.ndarray
    """Steps of each variant (0: not run), shape (nv,): to where its answer is complete
    (warpcat.post.window), or to the line's end for a whole run."""
    line_steps: np.ndarray
    """Steps of each variant to the line's end (0: not run), shape (nv,)."""
    nrec: int
    """Record samples per slot (for the whole run, even when max_steps cuts it short)."""
    fc_static: np.ndarray
    """Step-2 contact force of each variant [N], shape (nv, npanto)."""
    mast_ids: np.ndarray
    """Masts recorded (index into mesh.mast_nodes)."""
    slots: Slots
    """The device slots of the variants."""

    @property
    def run_ok(self) -> np.ndarray:
        return self.status == 0


def make_plan(
    prep: Prepared, scheme, dt: float | None, masts: str, max_steps: int | None, lanes, mixed, whole: bool = False
) -> StepPlan:
    """The plan of a prepared batch for integrator `scheme` (an Integrator): `dt` the requested
    step (None: the scheme's), `masts` 'all' or 'analysis', `max_steps` a cap on every variant's
    steps, `lanes` and `mixed` the packing options (None: the scheme chooses); `whole`: every
    variant to the line's end, not only until its answer is complete."""
    run, variants = prep.design.run, prep.variants
    dt, too_fast = scheme.choose_dt(prep, dt)
    every = max(1, int(round(run.record_dt / dt)))
    nv = variants.nvariant
    mast_ids = np.arange(len(prep.mesh.mast_nodes)) if masts == "all" else analysis_masts(prep.mesh, prep.design)
    status = np.zeros(nv, dtype=np.int32)
    messages: dict[int, str] = {}
    for v in range(nv):
        why = prep.errors[v] or too_fast.get(v)
        if why:
            status[v] |= ks.STATUS_INVALID
            messages[v] = why
    speeds = np.array([variants.get("speed_kmh", v) for v in range(nv)])
    run_ok = status == 0
    line_steps = np.where(run_ok, run.steps(prep.design.catenary, speeds, dt, prep.behind), 0).astype(np.int32)
    nsteps = (
        line_steps
        if whole
        else np.where(run_ok, answer_steps(run, prep.design.catenary, prep.behind, speeds, dt), 0).astype(np.int32)
    )
    npanto = len(prep.offsets)
    fc_static = np.array(
        [prep.states[v].contact_force if run_ok[v] else np.full(npanto, np.nan) for v in range(nv)]
    ).reshape(nv, npanto)
    nrec = max(1, int(nsteps.max()) // every)
    if max_steps is not None:
        nsteps = np.minimum(nsteps, max_steps).astype(np.int32)
    lanes, mixed = scheme.packing(prep, run_ok, lanes, mixed)
    return StepPlan(
        dt=dt,
        every=every,
        speeds=speeds,
        status=status,
        messages=messages,
        nsteps=nsteps,
        line_steps=line_steps,
        nrec=nrec,
        fc_static=fc_static,
        mast_ids=mast_ids,
        slots=make_slots(prep.groups, run_ok, lanes, mixed),
    )
