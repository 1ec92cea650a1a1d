"""What both float64 references set up before their time loop, the same way the batch run does:
the variants of the batch, its Prepared tables (mesh, matrix groups, statics), the step the
integrator chooses, and the steps and record samples of the one variant they follow."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from warpcat.design.spec import Design
from warpcat.design.variants import VariantData, make_variants, variant_data
from warpcat.dynamics.integrators import scheme
from warpcat.dynamics.prepare import Prepared, prepare
from warpcat.dynamics.result import BatchResult, train_result
from warpcat.errors import DesignError
from warpcat.post.window import answer_steps
from warpcat.statics.linear import StaticState
from warpcat.statics.own_droppers import with_own_droppers


@dataclass
class Case:
    """One variant of a batch, prepared for a reference run."""

    prep: Prepared
    variant: int
    vd: VariantData
    """The variant's data."""
    st: StaticState
    """Its statics (steps 1 and 2)."""
    dt: float
    """Time step [s]."""
    every: int
    """Steps per record sample."""
    nsteps: int
    """Steps to run (max_steps applied)."""
    nrec: int
    """Record samples."""
    t_start: float
    """perf_counter() when the set-up began [s]."""

    @property
    def mesh(self):
        return self.prep.mesh

    def records(self, nmast: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Empty contact-force, stage and mast records of the variant: shapes (1, npanto, nrec),
        (1, nrec, nstage) and (1, nrec, nmast)."""
        return (
            np.zeros((1, self.vd.npanto, self.nrec)),
            np.zeros((1, self.nrec, len(self.vd.stage_m)), dtype=np.float32),
            np.zeros((1, self.nrec, nmast), dtype=np.float32),
        )

    def result(
        self,
        integrator: str,
        records,
        n_analysis,
        n_loss,
        *,
        status: int,
        max_iterations: int,
        wall_s: float,
        prepare_s: float,
        bad_step: int = -1,
    ) -> BatchResult:
        """The reference run's BatchResult, assembled as the batch's (dynamics.result.train_result):
        `records` the (fc, stage, mast) records of Case.records, filled; `n_analysis`, `n_loss`
        each pantograph's step counts, shape (npanto,)."""
        fc, panto, mast = records
        return train_result(
            fc=fc,
            n_analysis=np.asarray(n_analysis)[None],
            n_loss=np.asarray(n_loss)[None],
            static_contact_force=np.atleast_1d(self.st.contact_force)[None],
            design=self.prep.design,
            mesh=self.mesh,
            integrator=integrator,
            dt=self.dt,
            record_dt=self.every * self.dt,
            speed_kmh=np.array([self.prep.variants.get("speed_kmh", self.variant)]),
            nsteps=np.array([self.nsteps]),
            panto=panto,
            mast=mast,
            max_iterations=np.array([max_iterations]),
            status=np.array([status]),
            wall_s=wall_s,
            prepare_s=prepare_s,
            bad_step=np.array([bad_step]),
        )


def reference_case(
    design: Design,
    integrator: str,
    *,
    speed_kmh: float | None = None,
    elements: int | None = None,
    dt: float | None = None,
    max_steps: int | None = None,
    overrides: dict | None = None,
    variant: int = 0,
    whole: bool = False,
) -> Case:
    """Variant `variant` of the batch `overrides` (default: the design; `speed_kmh` sets its
    speed) prepared as run_batch prepares it for `integrator`: mesh `elements` between droppers
    (the run's, the design's, else the integrator's default), the step the integrator chooses
    from `dt` (refused or flagged as in a batch), the steps capped at `max_steps`; as a batch,
    it stops where its answer is complete (warpcat.post.window) unless `whole`."""
    t_start = time.perf_counter()
    design.validate()
    design = with_own_droppers(design)
    run, cls = design.run, scheme(integrator)
    ov = dict(overrides or {})
    if speed_kmh is not None:
        ov["speed_kmh"] = [speed_kmh]
    var = make_variants(design, design.catenary.line().n_droppers, ov)
    n = next(x for x in (elements, run.elements_between_droppers, cls.default_elements) if x is not None)
    prep = prepare(design, var, integrator, n)
    why = prep.errors[variant]
    if why:
        raise DesignError(f"variants[{variant}]", "<variant>", why)
    dt, too_fast = cls(design).choose_dt(prep, dt if dt is not None else run.dt)
    if variant in too_fast:
        raise DesignError(f"variants[{variant}]", "<variant>", too_fast[variant])
    vd = variant_data(design, var, variant, prep.first, prep.offsets)
    x0, x1 = design.span_range()
    nsteps = int(math.ceil((x1 - x0) / (vd.speed * dt)))
    if not whole:
        nsteps = min(
            nsteps, int(answer_steps(run, design.catenary, design.behind, float(var.get("speed_kmh", variant)), dt))
        )
    if max_steps is not None:
        nsteps = min(nsteps, max_steps)
    every = max(1, int(round(run.record_dt / dt)))
    return Case(
        prep=prep,
        variant=variant,
        vd=vd,
        st=prep.states[variant],
        dt=dt,
        every=every,
        nsteps=nsteps,
        nrec=max(1, nsteps // every),
        t_start=t_start,
    )
