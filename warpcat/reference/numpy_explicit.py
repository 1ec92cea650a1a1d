"""Float64 NumPy/SciPy reference of the explicit driver: central differences in leapfrog form
with the HRZ-lumped diagonal mass, the assembled sparse stiffness and a dense pantograph chain,
one variant at a time.

Plain on purpose: it shares with the Warp explicit driver only the model (the matrices of
``warpcat.fem.assembly``, the statics and the host-side choice of dt), not the kernels or their
element-by-element loops, so tests can compare the two. Step n, at t_n = n dt with the
pantograph at x_n = x0 + v t_n:

    F_c   = k_c max(0, y_head,n - y_cw(x_n; u_n))
    a_n   = M^-1 (-K (u_n + beta v_{n-1/2}) + f_d(u_n) + F_c N(x_n)) - alpha v_{n-1/2}
    v_{n+1/2} = v_{n-1/2} + dt a_n,   u_{n+1} = u_n + dt v_{n+1/2}

on the free dofs (the held ones keep their step-2 value), and the same for the pantograph
chain (no Rayleigh damping there). F_c of step n is the one recorded and counted.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from warpcat.design.irregularity import profile
from warpcat.design.spec import Design
from warpcat.design.variants import VariantData
from warpcat.dynamics.result import BatchResult
from warpcat.fem import assembly as asm
from warpcat.fem import laws
from warpcat.fem.mesh import CW, Mesh, dof
from warpcat.kernels.common import structs as ks
from warpcat.reference.case import Case, reference_case
from warpcat.statics.linear import StaticState


@dataclass
class _System:
    """The linearised model of one variant as the explicit loop uses it."""

    mesh: Mesh
    vd: VariantData
    st: StaticState
    K: sp.csr_matrix
    """Beam and steady-arm stiffness, no droppers, (ndof, ndof)."""
    B: sp.csr_matrix
    """Dropper incidence: B u = MW minus CW displacement, (ndropper, ndof)."""
    m: np.ndarray
    """HRZ-lumped diagonal mass incl. point masses [kg, kg m^2], (ndof,)."""
    free: np.ndarray
    """Dofs that move (all but mesh.fixed_dofs)."""
    Kp: np.ndarray
    """Pantograph chain stiffness [N/m], (nstage, nstage)."""
    Cp: np.ndarray
    """Pantograph chain damping [N s/m], (nstage, nstage)."""


def _system(case: Case) -> _System:
    """Assemble the matrices of the case's variant beside its static state (steps 1 and 2)."""
    mesh, vd = case.mesh, case.vd
    return _System(
        mesh=mesh,
        vd=vd,
        st=case.st,
        K=asm.stiffness(mesh, vd),
        B=asm.dropper_incidence(mesh),
        m=asm.mass(mesh, case.prep.design.catenary, vd, lumped=True).diagonal(),
        free=np.setdiff1d(np.arange(mesh.ndof), mesh.fixed_dofs),
        Kp=laws.train_chain(vd.stage_k, vd.first),
        Cp=laws.train_chain(vd.stage_r, vd.first),
    )


def _dropper_force(s: _System, u: np.ndarray) -> np.ndarray:
    """Nodal forces [N] of the dropper tension change for displacement u (tension-only:
    k_d max(e0 + B u, 0) - k_d max(e0, 0)); it pulls the CW up and the MW down."""
    e0, kd = s.st.e0, s.vd.k_d
    dT = kd * np.maximum(e0 + s.B @ u, 0.0) - kd * np.maximum(e0, 0.0)
    return -(s.B.T @ dT)


def _catenary_acceleration(s: _System, u: np.ndarray, v: np.ndarray, fc: np.ndarray, n: np.ndarray) -> np.ndarray:
    """a = M^-1 (-K (u + beta v) + dropper forces + sum_q fc_q n_q) - alpha v [m/s^2, rad/s^2], (ndof,)."""
    f = -(s.K @ (u + s.vd.beta * v)) + _dropper_force(s, u) + fc @ n
    return f / s.m - s.vd.alpha * v


def _pantograph_acceleration(s: _System, y: np.ndarray, yv: np.ndarray, fc: np.ndarray) -> np.ndarray:
    """Stage accelerations [m/s^2]: each pantograph's uplift on its last stage, its -fc on its
    head, the chain forces."""
    f = -(s.Kp @ y) - s.Cp @ yv
    f[s.vd.first[1:] - 1] += s.vd.uplift
    f[s.vd.first[:-1]] -= fc
    return f / s.vd.stage_m


def reference_explicit_run(
    design: Design,
    *,
    speed_kmh: float | None = None,
    elements: int | None = None,
    dt: float | None = None,
    max_steps: int | None = None,
    overrides: dict | None = None,
    variant: int = 0,
    whole: bool = False,
) -> BatchResult:
    """One explicit run of variant `variant` of the batch described by `overrides` (default:
    the design). Mesh: `elements` between droppers (default ExplicitIntegrator.default_elements);
    dt [s]: as warpcat.dynamics.batch.run_batch chooses it for that batch (requested steps above the
    stability limit are refused); `max_steps` caps the steps."""
    case = reference_case(
        design,
        "explicit",
        speed_kmh=speed_kmh,
        elements=elements,
        dt=dt,
        max_steps=max_steps,
        overrides=overrides,
        variant=variant,
        whole=whole,
    )
    s = _system(case)
    mesh, vd, st, dt = s.mesh, s.vd, s.st, case.dt
    x0, (a_start, a_end) = case.prep.x0, case.prep.analysis
    heads, offsets, npanto = vd.first[:-1], vd.offsets, vd.npanto
    every, nsteps = case.every, case.nsteps
    ns = len(vd.stage_m)
    mast_cw = dof(mesh.mast_nodes, CW)
    fc_rec, pan_rec, mast_rec = case.records(len(mast_cw))
    free = s.free
    u, v = st.u2.copy(), np.zeros(mesh.ndof)
    y, yv = st.y_panto.copy(), np.zeros(ns)
    fsum, n_an, n_loss, status = np.zeros(npanto), np.zeros(npanto, int), np.zeros(npanto, int), 0
    reach = np.array([mesh.chain_reach(c) for c in range(mesh.nchain)])
    wire_sum, wire_rec = np.zeros((npanto, mesh.nchain)), np.zeros((1, npanto, mesh.nchain, case.nrec))
    prepare_s = time.perf_counter() - case.t_start
    t0 = time.perf_counter()
    for step in range(nsteps):
        xp = x0 + vd.speed * step * dt
        # a contact for each pantograph and each section's CW over it (one section: each pantograph)
        at = xp - offsets
        who, sec = np.nonzero((reach[None, :, 0] <= at[:, None]) & (at[:, None] <= reach[None, :, 1]))
        n = np.array([asm.contact_vector(mesh, at[q], c) for q, c in zip(who, sec)])
        fk = vd.k_c[who] * np.maximum(0.0, y[heads[who]] - (n @ (st.y1 + u) + profile(vd.irregularity, at[who])))
        fc = np.zeros(npanto)
        np.add.at(fc, who, fk)
        np.add.at(wire_sum, (who, sec), fk)
        a = _catenary_acceleration(s, u, v, fk, n)
        yv = yv + dt * _pantograph_acceleration(s, y, yv, fc)
        y = y + dt * yv
        v[free] += dt * a[free]
        u[free] += dt * v[free]
        fsum += fc
        inside = (a_start <= xp - offsets) & (xp - offsets <= a_end)
        n_an += inside
        n_loss += inside & (fc <= 0.0)
        if (step + 1) % every == 0:
            j = (step + 1) // every - 1  # < nrec: the record is sized for the capped run
            fc_rec[0, :, j] = fsum / every
            pan_rec[0, j] = y
            mast_rec[0, j] = u[mast_cw]
            wire_rec[0, :, :, j] = wire_sum / every
            fsum[:] = 0.0
            wire_sum[:] = 0.0
            # as the kernel: each head and the CW at the left node of the element under it
            size = np.abs(y[heads]) + np.abs(u[[dof(mesh.element_at(xp - o, 0), CW) for o in offsets]])
            if not np.all(np.isfinite(size)) or np.max(size) > ks.DIVERGENCE_LIMIT:
                status |= ks.STATUS_DIVERGED
                break
    wall = time.perf_counter() - t0
    out = case.result(
        "reference-explicit",
        (fc_rec, pan_rec, mast_rec),
        n_an,
        n_loss,
        max_iterations=0,
        status=status,
        wall_s=wall,
        prepare_s=prepare_s,
    )
    if mesh.nchain > 1:
        out.wires = wire_rec
    return out
