"""Host-side preparation of a batch: static states, mass and Newmark matrices per variant,
and their upload into the Warp structs of ``warpcat.kernels.structs``.

Variants that share a static problem (same tensions, densities, droppers, offsets,
pantograph springs and uplift) share one static solve; when all variants share it, the
per-variant arrays keep a leading dimension of 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import warp as wp

from . import assembly as asm
from . import laws
from .kernels import structs as ks
from .errors import DesignError, SolveError
from .mesh import CW, HALF_BANDWIDTH, Mesh, build_mesh, dof
from .params import Variants
from .spec import Design
from .statics import StaticState, static_state

DEFAULT_ELEMENTS = {"newmark": 30, "explicit": 60}
"""Default elements between droppers per integrator, from the mesh-convergence study (README)."""
DEFAULT_NEWMARK_DT = 1.25e-4
"""Default Newmark time step [s], from the dt-convergence study (README)."""


@dataclass
class Prepared:
    """Everything the host knows about a batch before the time loop."""

    design: Design
    mesh: Mesh
    variants: Variants
    integrator: str
    groups: np.ndarray
    """Static-problem group of each variant, shape (nv,)."""
    statics: list[StaticState | None]
    """Static state of each group (None: its solve failed)."""
    group_error: list[str | None]
    """Why a group's static solve failed."""
    data: list[asm.VariantData]
    """Scalars of one representative variant per group."""

    @property
    def shared(self) -> bool:
        return len(self.statics) == 1


def prepare(design: Design, variants: Variants, integrator: str, elements: int | None) -> Prepared:
    """Mesh and static states (steps 1 and 2) for every static group of the batch."""
    n = next(x for x in (elements, design.run.elements_between_droppers, DEFAULT_ELEMENTS[integrator])
             if x is not None)
    mesh = build_mesh(design.catenary, n)
    x0, _ = design.run.span_range(design.catenary)
    keys: dict[bytes, int] = {}
    groups = np.zeros(variants.nvariant, dtype=int)
    reps = []
    for v in range(variants.nvariant):
        if v in variants.invalid:
            groups[v] = -1
            continue
        k = variants.static_key(v)
        if k not in keys:
            keys[k] = len(reps)
            reps.append(v)
        groups[v] = keys[k]
    statics, errors, data = [], [], []
    for v in reps:
        vd = asm.variant_data(design, variants, v)
        data.append(vd)
        try:
            statics.append(static_state(mesh, design, vd, x0))
            errors.append(None)
        except (SolveError, DesignError, np.linalg.LinAlgError) as e:  # flagged; the batch goes on
            statics.append(None)
            errors.append(f"static solve failed: {e}")
    return Prepared(design=design, mesh=mesh, variants=variants, integrator=integrator,
                    groups=groups, statics=statics, group_error=errors, data=data)


def hold_fixed(mesh: Mesh, A: sp.spmatrix) -> sp.csr_matrix:
    """A with the fixed dofs' rows and columns replaced by the identity."""
    keep = np.ones(mesh.ndof)
    keep[mesh.fixed_dofs] = 0.0
    D = sp.diags(keep)
    return (D @ A @ D + sp.diags(1.0 - keep)).tocsr()


def newmark_matrix(prep: Prepared, g: int, dt: float) -> sp.csr_matrix:
    """K + K_d (all droppers taut) + a0 M + a1 C of group g, fixed dofs as identity."""
    vd, mesh = prep.data[g], prep.mesh
    K = asm.stiffness(mesh, vd)
    B = asm.dropper_incidence(mesh)
    M = asm.mass(mesh, prep.design, vd, lumped=False)
    a0, a1 = 4.0 / dt**2, 2.0 / dt
    A = K * (1.0 + a1 * vd.beta) + vd.k_d * (B.T @ B) + M * (a0 + a1 * vd.alpha)
    return hold_fixed(mesh, A)


def to_band(A: sp.csr_matrix, p: int = HALF_BANDWIDTH) -> np.ndarray:
    """Lower band of a symmetric matrix: band[i, j] = A[i, i - j], shape (n, p + 1)."""
    n = A.shape[0]
    band = np.zeros((n, p + 1))
    C = A.tocoo()
    low = (C.row >= C.col)
    off = C.row[low] - C.col[low]
    if off.size and off.max() > p:
        raise ValueError(f"matrix bandwidth {off.max()} exceeds {p}")
    np.add.at(band, (C.row[low], off), C.data[low])
    return band


def stable_dt(prep: Prepared, g: int) -> float:
    """Central-difference stable step [s] of group g: 2/omega_max of the lumped system
    (catenary with taut droppers; contact and pantograph added by Weyl's bound), reduced for
    Rayleigh damping."""
    vd, mesh = prep.data[g], prep.mesh
    K = asm.stiffness(mesh, vd) + vd.k_d * (asm.dropper_incidence(mesh).T @ asm.dropper_incidence(mesh))
    m = asm.mass(mesh, prep.design, vd, lumped=True).diagonal()
    free = np.setdiff1d(np.arange(mesh.ndof), mesh.fixed_dofs)
    s = 1.0 / np.sqrt(m[free])
    S = sp.diags(s) @ K.tocsr()[free][:, free] @ sp.diags(s)
    lam_cat = float(spla.eigsh(S.tocsc(), k=1, which="LA", return_eigenvectors=False, tol=1e-6)[0])
    # pantograph chain: Gershgorin bound of its M^-1 K
    ms = vd.stage_m
    lam_pan = float(np.max(np.sum(np.abs(laws.chain_matrix(vd.stage_k)), axis=1) / ms))
    # contact spring between head and CW: k_c (1/m_head + max over x of sum N_i^2 / m_i)
    e = np.arange(mesh.nelem)
    idx = np.stack([dof(e, CW), dof(e, CW, True), dof(e + 1, CW), dof(e + 1, CW, True)], axis=1)
    worst = 0.0
    for xi in np.linspace(0.0, 1.0, 11):
        n = asm.hermite(xi, 1.0)  # the rotation shapes scale with h
        n_all = np.stack([np.full(mesh.nelem, n[0]), mesh.h * n[1], np.full(mesh.nelem, n[2]), mesh.h * n[3]], 1)
        worst = max(worst, float(np.max(np.sum(n_all**2 / m[idx], axis=1))))
    # catenary and pantograph are separate blocks joined by the contact: Weyl's inequality
    lam = max(lam_cat, lam_pan) + vd.k_c * (1.0 / ms[0] + worst)
    w = np.sqrt(lam)
    xi_d = 0.5 * (vd.beta * w + vd.alpha / w)
    return 2.0 / w * (np.sqrt(1.0 + xi_d**2) - xi_d)


def per_variant_rows(prep: Prepared, per_group, dtype=np.float64) -> np.ndarray:
    """Stack a per-group quantity into (1, ...) when shared, else (nv, ...) by variant."""
    arrs = [np.asarray(a, dtype=dtype) for a in per_group]
    if prep.shared:
        return arrs[0][None, ...]
    g = np.maximum(prep.groups, 0)
    return np.stack(arrs)[g]


def device_model(mesh: Mesh, device) -> ks.Model:
    """The shared Model struct of a batch on `device`."""
    dm = ks.Model()
    fixed = np.zeros(mesh.ndof, dtype=np.int32)
    fixed[mesh.fixed_dofs] = 1
    dm.x = wp.array(mesh.x, dtype=wp.float64, device=device)
    dm.dropper_node = wp.array(mesh.dropper_nodes.astype(np.int32), dtype=int, device=device)
    dm.mast_node = wp.array(mesh.mast_nodes.astype(np.int32), dtype=int, device=device)
    dm.fixed = wp.array(fixed, dtype=int, device=device)
    dm.fixed_dof = wp.array(mesh.fixed_dofs.astype(np.int32), dtype=int, device=device)
    return dm


def device_params(prep: Prepared, device) -> ks.Params:
    """Per-variant parameters with a leading dimension of 1 (shared) or nvariant."""
    var, design, mesh = prep.variants, prep.design, prep.mesh
    ok = [s if s is not None else _placeholder(prep) for s in prep.statics]

    def arr(a, shape_dtype=wp.float64):
        return wp.array(np.ascontiguousarray(a), dtype=shape_dtype, device=device)

    p = ks.Params()
    p.speed = arr(var.values["speed_kmh"] / 3.6)
    p.tension = arr(_pair(var, "cw_tension", "mw_tension"))
    p.density = arr(_pair(var, "cw_density", "mw_density"))
    p.bending = arr(np.array([[design.catenary.contact_wire.bending_stiffness,
                               design.catenary.messenger_wire.bending_stiffness]]))
    p.k_d = arr(var.values["dropper_stiffness"])
    p.k_sa = wp.float64(design.catenary.steady_arm.stiffness)
    p.e0 = arr(per_variant_rows(prep, [s.e0 for s in ok]))
    p.y1 = arr(per_variant_rows(prep, [s.y1 for s in ok]))
    p.point_mass = arr(per_variant_rows(prep, [asm.point_masses(mesh, design, vd) for vd in prep.data]))
    if prep.integrator == "explicit":
        p.lumped_mass = arr(per_variant_rows(prep, [asm.mass(mesh, design, vd, lumped=True).diagonal() for vd in prep.data]))
    else:
        p.lumped_mass = arr(np.ones((1, 1)))
    p.stage_m = arr(var.values["stage_mass"])
    p.stage_k = arr(var.values["stage_stiffness"])
    p.stage_r = arr(var.values["stage_damping"])
    p.uplift = arr(var.values["uplift_force"])
    p.k_c = arr(var.values["contact_stiffness"])
    p.alpha = wp.float64(design.catenary.damping.alpha)
    p.beta = wp.float64(design.catenary.damping.beta)
    x0, _ = design.run.span_range(design.catenary)
    a0, a1 = design.run.analysis_range(design.catenary)
    p.x0, p.a_start, p.a_end = wp.float64(x0), wp.float64(a0), wp.float64(a1)
    return p


def _pair(var: Variants, a: str, b: str) -> np.ndarray:
    va, vb = var.values[a], var.values[b]
    n = max(va.shape[0], vb.shape[0])
    return np.stack([np.broadcast_to(va, (n,)), np.broadcast_to(vb, (n,))], axis=1)


def _placeholder(prep: Prepared) -> StaticState:
    """Stand-in for a group whose static solve failed (its variants are flagged and not run):
    any solved group's state (run_batch refuses a batch without one)."""
    return next(s for s in prep.statics if s is not None)
