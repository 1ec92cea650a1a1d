"""Explicit central differences with HRZ-lumped mass (docs/model.md §5.4): the stable step and
the host side of ``kernels/explicit/kernel.py``."""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import warp as wp

from warpcat.design.variants import variant_data
from warpcat.dynamics.device_io import DeviceBatch, put_displacements
from warpcat.dynamics.integrators.base import Integrator
from warpcat.dynamics.plan import StepPlan
from warpcat.dynamics.prepare import Prepared
from warpcat.dynamics.slots import PAD
from warpcat.errors import DesignError
from warpcat.fem import laws
from warpcat.fem.assembly import hermite
from warpcat.fem.band import wire_rows
from warpcat.fem.mesh import CW, Mesh, dof
from warpcat.kernels.explicit.kernel import explicit_kernel
from warpcat.statics.groups import MatrixGroup, make_group

OWN_LIMIT_KEYS = ("stage_mass", "stage_stiffness", "contact_stiffness")
"""What a variant's stable step depends on beside its matrix group (and the design's damping)."""


class ExplicitIntegrator(Integrator):
    name = "explicit"
    kernel_factory = staticmethod(explicit_kernel)
    """kernels/explicit/kernel.py: the kernel and its pack struct for a batch's packing."""
    default_elements = 60
    """From the mesh-convergence study (docs/convergence.md)."""
    default_dt = None
    """run.safety_factor times the stable step (choose_dt)."""

    def choose_dt(self, prep: Prepared, requested: float | None) -> tuple[float, dict[int, str]]:
        """The design's own stable step (never the batch's other members) times the safety
        factor, refused when a requested step is above it; a variant whose own limit is below
        the step is flagged."""
        return choose_dt(prep, requested)

    @staticmethod
    def tables(prep: Prepared, dt: float) -> dict[str, np.ndarray]:
        """Each group's six wire-row entries of K, its gains dt / m (0 on the held dofs) and the
        dropper slot of every node (0: none)."""
        mesh = prep.mesh
        stiffness = np.stack([wire_rows(mesh, g.K) for g in prep.group])
        moving = np.ones(mesh.ndof)
        moving[mesh.fixed_dofs] = 0.0
        gain = np.stack([moving * dt / g.lumped for g in prep.group])
        if len(np.unique(mesh.dropper_nodes)) != len(mesh.dropper_nodes):
            raise ValueError("the mesh puts two droppers on one node")  # the pass holds one per node
        drop_slot = np.zeros(len(mesh.x), dtype=np.int32)
        drop_slot[mesh.dropper_nodes] = 1 + np.arange(len(mesh.dropper_nodes))
        return {"stiffness": stiffness, "gain": gain, "drop_slot": drop_slot}

    def allocate(self, prep: Prepared, plan: StepPlan, batch: DeviceBatch) -> None:
        """The packs' state and the groups' gains, stiffness rows and dropper slots."""
        lay, dev, ndof = batch.slots, batch.device, prep.mesh.ndof
        npack, lanes, run_ok, dt = lay.npack, lay.lanes, plan.run_ok, plan.dt
        self.vec, Pack, self.kernel = self.kernel_factory(lanes, self.damped, prep.mesh.nchain)
        ps = Pack()
        ps.u = put_displacements(prep, lay, run_ok, self.vec, dev)
        ps.v = wp.zeros((npack, ndof + PAD), dtype=self.vec, device=dev)
        e0 = prep.e0[np.maximum(prep.step1[lay.order], 0)]
        ps.e0 = wp.array(
            np.ascontiguousarray(e0.reshape(npack, lanes, -1).transpose(0, 2, 1)), dtype=self.vec, device=dev
        )
        ps.group, ps.nsteps = batch.pack_group, batch.pack_steps
        ncon = batch.model.panto_offset.shape[0] * prep.mesh.nchain  # a contact per pantograph and section
        ps.fc = wp.zeros((lay.nslot, ncon), dtype=wp.float64, device=dev)
        ps.fd = wp.zeros((npack, 1 + len(prep.mesh.dropper_nodes)), dtype=self.vec, device=dev)
        tables = self.tables(prep, dt)
        ps.gain = wp.array(tables["gain"], dtype=wp.float64, device=dev)
        ps.stiffness = wp.array(tables["stiffness"], dtype=wp.float64, device=dev)
        ps.drop_slot = wp.array(tables["drop_slot"], dtype=int, device=dev)
        self.pack, self.extra, self.dt = ps, [ps], dt

    def launch(self, batch: DeviceBatch, pack0: int, count: int, step0: int, nsteps: int) -> None:
        wp.launch(
            self.kernel,
            dim=count,
            device=batch.device,
            inputs=[
                batch.model,
                batch.params,
                batch.state,
                self.pack,
                batch.record,
                pack0,
                step0,
                nsteps,
                wp.float64(self.dt),
            ],
        )


def choose_dt(prep: Prepared, requested: float | None) -> tuple[float, dict[int, str]]:
    """Explicit time step of the batch [s] and the variants it cannot run (see
    ExplicitIntegrator.choose_dt)."""
    run = prep.design.run
    limit = stable_dt(prep)
    if requested is not None:
        if requested > limit:
            raise DesignError(
                "run.dt",
                requested,
                f"above the explicit stability limit {limit:.3e} s of this mesh "
                f"(use <= {limit:.3e} s, or omit dt for {run.safety_factor} x the limit)",
            )
        dt = requested
    else:
        dt = run.safety_factor * limit
        dt = run.record_dt / math.ceil(run.record_dt / dt)
    flagged, limits = {}, {}
    for v, why in enumerate(prep.errors):
        if why is not None:  # refused or failed: not run
            continue
        # a variant's limit depends on its matrix group and its pantograph: once per pair
        key = (int(prep.groups[v]), prep.variants.key(v, OWN_LIMIT_KEYS))
        if key not in limits:
            limits[key] = stable_dt(prep, v)
        own = limits[key]
        if own < dt:
            flagged[v] = (
                f"explicit step {dt:.3e} s (set by the design) is above this variant's "
                f"stability limit {own:.3e} s; set run.dt <= {own:.3e} s"
            )
    return dt, flagged


def stable_dt(prep: Prepared, v: int | None = None) -> float:
    """Central-difference stable step [s] of variant v (None: the design's own values, which
    set the batch's step whatever else the batch holds): 2/omega_max of the lumped system
    (catenary with taut droppers; contact and pantograph added by Weyl's bound), reduced for
    Rayleigh damping."""
    mesh = prep.mesh
    if v is None:
        vd, g = prep.nominal, prep.nominal_group
        grp = prep.group[g] if g is not None else make_group(mesh, prep.design.catenary, vd, prep.x0)
    else:
        vd = variant_data(prep.design, prep.variants, v, prep.first, prep.offsets)
        grp = prep.group[prep.groups[v]]
    lam_cat, worst = _catenary_bound(mesh, grp)
    ms = vd.stage_m
    # pantograph chain: Gershgorin bound of its M^-1 K
    lam_pan = float(np.max(np.sum(np.abs(laws.train_chain(vd.stage_k, vd.first)), axis=1) / ms))
    # catenary and pantographs are separate blocks joined by the contacts: Weyl's inequality,
    # a rank-one term per contact
    heads = ms[vd.first[:-1]]
    lam = max(lam_cat, lam_pan) + float(np.sum(vd.k_c * (1.0 / heads + worst)))
    w = np.sqrt(lam)
    xi_d = 0.5 * (vd.beta * w + vd.alpha / w)
    return 2.0 / w * (np.sqrt(1.0 + xi_d**2) - xi_d)


def _catenary_bound(mesh: Mesh, grp: MatrixGroup) -> tuple[float, float]:
    """Largest eigenvalue of M^-1 K of the lumped catenary with taut droppers, and the largest
    sum over a contact point's shapes of N_i^2 / m_i [1/kg] (cached on the group)."""
    if grp.bound is not None:
        return grp.bound
    K = grp.taut_stiffness()
    m = grp.lumped
    free = np.setdiff1d(np.arange(mesh.ndof), mesh.fixed_dofs)
    s = 1.0 / np.sqrt(m[free])
    S = sp.diags(s) @ K.tocsr()[free][:, free] @ sp.diags(s)
    lam_cat = float(spla.eigsh(S.tocsc(), k=1, which="LA", return_eigenvectors=False, tol=1e-6)[0])
    # contact spring between head and CW: k_c (1/m_head + max over x of sum N_i^2 / m_i)
    e = np.arange(mesh.nelem)
    idx = np.stack([dof(e, CW), dof(e, CW, True), dof(e + 1, CW), dof(e + 1, CW, True)], axis=1)
    worst = 0.0
    for xi in np.linspace(0.0, 1.0, 11):
        n = hermite(xi, 1.0)  # the rotation shapes scale with h
        n_all = np.stack([np.full(mesh.nelem, n[0]), mesh.h * n[1], np.full(mesh.nelem, n[2]), mesh.h * n[3]], 1)
        worst = max(worst, float(np.max(np.sum(n_all**2 / m[idx], axis=1))))
    grp.bound = (lam_cat, worst)
    return grp.bound
