"""Newmark average acceleration with consistent mass (docs/model.md §5.4): the host side of
``kernels/newmark/kernel.py``. The step matrix (every dropper taut) is factored once per matrix group;
slack droppers and the contact are resolved on a few local unknowns each step."""

from __future__ import annotations

import numpy as np
import warp as wp

from warpcat.dynamics.device_io import DeviceBatch, put_displacements
from warpcat.dynamics.integrators.base import Integrator
from warpcat.dynamics.integrators.newmark_influence import device_influence
from warpcat.dynamics.plan import StepPlan
from warpcat.dynamics.prepare import Prepared
from warpcat.dynamics.slots import LANES, PAD, interleave
from warpcat.errors import DesignError
from warpcat.kernels.newmark.kernel import MIXED_ALL, MIXED_FACTOR, newmark_kernel


class NewmarkIntegrator(Integrator):
    name = "newmark"
    kernel_factory = staticmethod(newmark_kernel)
    """kernels/newmark/kernel.py: the kernel and its pack struct for a batch's packing."""
    default_elements = 30
    """From the mesh-convergence study (docs/convergence.md)."""
    default_dt = 1.25e-4
    """From the time-step convergence study (docs/convergence.md) [s]."""

    @staticmethod
    def mixes(design) -> bool:
        """Mixed packs need no stiffness-proportional damping (damping.beta = 0)."""
        return design.catenary.damping.beta == 0

    def choose_dt(self, prep: Prepared, requested: float | None) -> tuple[float, dict[int, str]]:
        """The requested step, or default_dt; the scheme is unconditionally stable."""
        return requested or self.default_dt, {}

    def packing(self, prep: Prepared, run_ok: np.ndarray, lanes: int | None, mixed: bool | None) -> tuple[int, bool]:
        """A batch under 2 LANES variants runs scalar, a variant a thread. Otherwise packs of
        LANES of one matrix group, unless they would be mostly padding (small groups, e.g.
        every variant with its own tensions): then mixed packs, whose lanes read their own
        factor, or scalar when the design is stiffness-damped. All do the same arithmetic per
        variant, so a variant's result does not depend on the choice. A pack step costs about
        4.5 scalar steps (warpcat bench, one thread), so packs of one group pay while they carry
        at least 3 variants in 8."""
        if mixed is None:
            if lanes is not None:
                return lanes, False
            ok = np.flatnonzero(run_ok)
            if len(ok) < 2 * LANES:
                return 1, False
            sizes = np.unique(prep.groups[ok], return_counts=True)[1]
            slots = int(np.sum(-(-sizes // LANES) * LANES))
            if slots * 3 <= len(ok) * LANES:
                return LANES, False
            return (1, False) if self.stiffness_damped else (LANES, True)
        if mixed and self.stiffness_damped:
            raise DesignError("mixed", mixed, "mixed packs are for the Newmark integrator with damping.beta = 0")
        return (LANES if lanes is None else lanes), mixed

    def allocate(self, prep: Prepared, plan: StepPlan, batch: DeviceBatch) -> None:
        """The factors and dropper responses of every matrix group, and the packs' state;
        mixed packs also hold each lane's own factor (and mass rows unless all groups agree)."""
        lay, dev, mesh, run = batch.slots, batch.device, prep.mesh, prep.design.run
        run_ok, dt = plan.run_ok, plan.dt
        npack, lanes, ndof, nslot = lay.npack, lay.lanes, mesh.ndof, lay.nslot
        infl, wmax = device_influence(mesh, prep.group, dt, self.stiffness_damped, dev)
        mode = 0
        if lay.mixed:
            table, row = infl.mass.numpy(), infl.mass_row.numpy()
            # equal mass matrices have equal distinct-row tables and indices (fem.band.row_table)
            same = all(
                np.array_equal(table[0], table[g]) and np.array_equal(row[0], row[g]) for g in range(1, len(row))
            )
            mode = MIXED_FACTOR if same else MIXED_ALL
        npanto = batch.model.panto_offset.shape[0]
        nsec = mesh.nchain
        vec, Pack, self.kernel = self.kernel_factory(lanes, self.stiffness_damped, mode, npanto, nsec)
        ncon = npanto * nsec  # a contact per pantograph and section
        nd = len(mesh.dropper_nodes)
        ps = Pack()
        ps.u = put_displacements(prep, lay, run_ok, vec, dev)
        ps.d = wp.zeros((npack, ndof + PAD), dtype=vec, device=dev)  # at rest: u_(-1) = u_0
        ps.y = wp.zeros((npack, ndof + PAD), dtype=vec, device=dev)
        ps.group, ps.nsteps = batch.pack_group, batch.pack_steps
        slot_group = np.maximum(prep.groups[lay.order], 0)
        ps.lane_group = wp.array(slot_group.astype(np.int32), dtype=int, device=dev)
        ps.band = ps.mass = wp.zeros((1, 1, 1), dtype=vec, device=dev)
        if lay.mixed:
            ps.band = wp.array(interleave(infl.band.numpy(), slot_group, lanes), dtype=vec, device=dev)
        if mode == MIXED_ALL:
            masses = np.stack([table[g, row[g]] for g in range(len(row))])
            ps.mass = wp.array(interleave(masses, slot_group, lanes), dtype=vec, device=dev)
        ps.s0 = wp.zeros((nslot, nd), dtype=wp.float64, device=dev)
        ps.c = wp.zeros((nslot, 2 * nd), dtype=wp.float64, device=dev)
        ps.h = wp.zeros((nslot, ncon * nd), dtype=wp.float64, device=dev)
        ps.z = wp.zeros((nslot, ncon * 3 * (8 * wmax + 16)), dtype=wp.float64, device=dev)
        ps.hf = wp.zeros((nslot, 4 * ncon), dtype=wp.float64, device=dev)
        ps.pc = wp.zeros((nslot, 7 * ncon), dtype=wp.float64, device=dev)
        ps.gq = wp.zeros((nslot, ncon * ncon), dtype=wp.float64, device=dev)
        ps.near = wp.zeros((nslot, 2 * ncon), dtype=int, device=dev)
        ps.stale = wp.zeros((nslot, nd), dtype=int, device=dev)
        ps.max_iter = wp.zeros(nslot, dtype=int, device=dev)
        ps.bad_step = wp.array(np.full(nslot, -1, dtype=np.int32), dtype=int, device=dev)
        self.infl, self.pack, self.extra = infl, ps, [infl, ps]
        self.scalars = [
            wp.float64(dt),
            wp.float64(run.displacement_tolerance),
            wp.float64(run.force_tolerance),
            run.max_iterations,
        ]

    def launch(self, batch: DeviceBatch, pack0: int, count: int, step0: int, nsteps: int) -> None:
        wp.launch(
            self.kernel,
            dim=count,
            device=batch.device,
            inputs=[batch.model, batch.params, self.infl, batch.state, self.pack, batch.record, pack0, step0, nsteps]
            + self.scalars,
        )

    def counters(self, nslot: int) -> tuple[np.ndarray, np.ndarray]:
        """Most sweeps of any step and the first unconverged step (-1: none) of every slot."""
        return self.pack.max_iter.numpy(), self.pack.bad_step.numpy()
