"""Steps 1 and 2 of the three-step procedure in the linearised vertical model (float64).

Step 1: static equilibrium under gravity and tension. Unless the design carries
form-found unstressed lengths, the dropper lengths are chosen so that the contact wire
meets the pre-sag targets at the dropper points: the dropper forces F that put the
contact-wire dropper nodes on the targets solve a small dense system, the messenger
wire then hangs under its weight and -F, and l0 = (y_mw - y_cw) - F/k_d. Tolerance
offsets are added to l0 and the tension-only problem is solved again (droppers may go
slack), so every variant starts from its own equilibrium.

Step 2: the pantograph is pressed on at its start position; contact and dropper
slackening are resolved by an active-set Newton iteration.

Displacements ``u`` are measured from the step-1 state; the pantograph positions are
absolute (its springs are unstretched at y = 0, docs/model.md §2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from warpcat.design.irregularity import profile
from warpcat.design.spec import Catenary
from warpcat.design.variants import VariantData
from warpcat.errors import DesignError, SolveError
from warpcat.fem import assembly as asm
from warpcat.fem import laws
from warpcat.fem.band_lu import BandLU
from warpcat.fem.mesh import CW, MW, Mesh, dof

MAX_ACTIVE_SET_ITERATIONS = 50
FACTORS_KEPT = 16
"""Step-2 factors kept for reuse (Factors)."""


@dataclass
class StaticState:
    """Static solution of one variant."""

    y1: np.ndarray
    """Step-1 geometry: absolute y [m] and slope [rad] at every dof, shape (ndof,)."""
    lengths: np.ndarray
    """Unstressed dropper lengths used (design + offset) [m], shape (ndropper,)."""
    e0: np.ndarray
    """Step-1 dropper elongation y_mw - y_cw - l0 [m] (< 0: slack), shape (ndropper,)."""
    u2: np.ndarray | None
    """Step-2 displacement from step 1 [m, rad], shape (ndof,); None once run_batch has put it
    on the device (Prepared.release_displacements)."""
    y_panto: np.ndarray
    """Step-2 pantograph stage positions, head first, pantograph by pantograph [m], shape (nstage,)."""
    contact_force: np.ndarray
    """Step-2 contact force of each pantograph [N], shape (npanto,)."""

    def dropper_forces(self, k_d) -> np.ndarray:
        """Step-1 dropper tensions [N]."""
        return laws.dropper_tension(k_d, self.e0)


def presag_targets(mesh: Mesh, catenary: Catenary) -> np.ndarray:
    """Target CW height at each dropper node [m]: -presag on a parabola through zero at
    the first and last dropper of every span (docs/model.md §5), plus the lift of an overlap
    (warpcat.design.sections), section by section."""
    if catenary.sections is None:
        return catenary.layout().presag_targets()
    return catenary.line().cw_targets()


def _solve_fixed(K: sp.csr_matrix, b: np.ndarray, fixed: np.ndarray, values: np.ndarray) -> np.ndarray:
    """K x = b with the dofs `fixed` held at `values`."""
    x = _fixed_factor(K, fixed)(b - K[:, fixed] @ values)
    x[fixed] = values
    return x


def _free(n: int, fixed: np.ndarray) -> np.ndarray:
    """The dofs 0..n-1 not in `fixed`, in order."""
    keep = np.ones(n, bool)
    keep[fixed] = False
    return np.flatnonzero(keep)


def _kept(A: sp.spmatrix, keep: np.ndarray) -> sp.coo_matrix:
    """A[keep][:, keep] for sorted dofs `keep`, as COO: its entries kept by a mask, not sliced."""
    C = A.tocoo()
    loc = np.full(A.shape[0], -1)
    loc[keep] = np.arange(len(keep))
    m = (loc[C.row] >= 0) & (loc[C.col] >= 0)
    return sp.coo_matrix((C.data[m], (loc[C.row[m]], loc[C.col[m]])), shape=(len(keep), len(keep)))


def _fixed_factor(A: sp.csr_matrix, fixed: np.ndarray):
    """Factor A with the dofs `fixed` held at zero; returns solve(b) -> x (x[fixed] = 0)."""
    n = A.shape[0]
    free = _free(n, fixed)
    try:
        lu = spla.splu(A[free][:, free].tocsc())
    except RuntimeError:  # SciPy: "Factor is exactly singular"
        raise SolveError("static solve: the stiffness matrix is singular") from None

    def solve(b: np.ndarray) -> np.ndarray:
        x = np.zeros(n)
        x[free] = lu.solve(b[free])
        if not np.all(np.isfinite(x)):
            raise SolveError("static solve: the solution is not finite")
        return x

    return solve


def _ordered_factor(A: sp.csr_matrix, order: np.ndarray):
    """Factor A taken in the dof order `order` (one that makes it banded), the dofs left out
    held at zero; returns solve(b) -> x."""
    Ao = A[order][:, order].tocoo()
    lu = BandLU(Ao, p=None)

    Ar = Ao.tocsr()

    def solve(b: np.ndarray) -> np.ndarray:
        bo = b[order]
        y = lu.solve(bo)
        for _ in range(2):  # refined twice by the residual: once left step 2's positions 2.2e-15 m off
            y += lu.solve(bo - Ar @ y)
        x = np.zeros(A.shape[0])
        x[order] = y
        return x

    return solve


class Factors:
    """The step-2 factors made last, by key (matrices and active set): the variants of a
    dropper Monte Carlo study share their matrices and mostly their active set, so one factor
    serves them all. Holds at most `kept` (each a few MB), dropping the least recently used."""

    def __init__(self, kept: int = FACTORS_KEPT):
        self.kept = kept
        self.made: dict = {}
        self.built = 0
        """Factors built (misses)."""

    def get(self, key, build):
        f = self.made.pop(key, None)
        if f is None:
            f = build()
            self.built += 1
        self.made[key] = f  # most recently used last
        while len(self.made) > self.kept:
            self.made.pop(next(iter(self.made)))
        return f


def _fixed_values(mesh: Mesh, catenary: Catenary) -> np.ndarray:
    """Step-1 heights of the fixed dofs: CW ends at 0, MW masts at the encumbrance; each raised
    by its mast's lift where the mesh has lifts (a line of several sections, or one of them)."""
    fixed = mesh.fixed_dofs
    mw = np.isin(fixed, dof(mesh.mast_nodes, MW))
    values = np.where(mw, catenary.encumbrance, 0.0)
    if mesh.mast_lift is not None:
        values = values + asm.mast_heights(mesh, fixed // 4)
    return values


def design_lengths(
    mesh: Mesh, catenary: Catenary, vd: VariantData, K: sp.csr_matrix | None = None, f: np.ndarray | None = None
) -> np.ndarray:
    """Unstressed dropper lengths [m] that put the CW on the pre-sag targets at step 1 (K and
    f: the variant's asm.stiffness and asm.gravity, when already assembled)."""
    K = asm.stiffness(mesh, vd) if K is None else K
    f = asm.gravity(mesh, catenary, vd) if f is None else f
    fixed, fvals = mesh.fixed_dofs, _fixed_values(mesh, catenary)
    cw_drop = dof(mesh.dropper_nodes, CW)
    # the dropper forces F from the CW's own system with its dropper nodes on their targets,
    # then the whole line under its weight and F, the fixed dofs held
    free = _free(mesh.ndof, fixed)
    lu = BandLU(_kept(K, free), what="dropper-length statics")
    held = K[:, fixed] @ fvals

    def solve_held(b: np.ndarray) -> np.ndarray:
        """K y = b with the fixed dofs at their step-1 heights (as _solve_fixed)."""
        y = np.zeros(mesh.ndof)
        y[free] = lu.solve((b - held)[free])
        y[fixed] = fvals
        return y

    target = presag_targets(mesh, catenary)
    F = _cw_forces(K, free, cw_drop, f - held, target)
    if np.any(F <= 0):
        i = int(np.argmin(F))
        raise DesignError(
            "catenary.droppers",
            f"dropper {i} force {F[i]:.1f} N",
            "pre-sag targets need a dropper in compression; reduce the pre-sag"
            + (
                ""
                if catenary.sections is None
                else " or change the overlap's lifts (catenary.sections: over a mast the lift's slope may grow, "
                "not fall, or the wire bends down on its droppers)"
            ),
        )
    loads = np.zeros(mesh.ndof)
    loads[cw_drop] += F
    loads[dof(mesh.dropper_nodes, MW)] -= F
    y = solve_held(f + loads)
    return y[dof(mesh.dropper_nodes, MW)] - y[cw_drop] - F / vd.k_d


def _cw_forces(
    K: sp.csr_matrix, free: np.ndarray, cw_drop: np.ndarray, b: np.ndarray, target: np.ndarray
) -> np.ndarray:
    """The upward dropper forces F [N] that hold the CW's dropper nodes at `target` [m] under
    the loads b (the fixed dofs' share taken out). K holds no droppers, so the CW's free dofs
    form a system of their own; solved with the dropper nodes' deflections prescribed, the
    other CW dofs r follow from K_rr y_r = b_r - K_rp target, and F is what the prescribed
    dofs' rows leave, K_pr y_r + K_pp target - b_p. One band solve of half-bandwidth 3 (a
    node's deflection and rotation). (Before, the CW's deflection at the droppers under a unit
    load at each, one solve a dropper, and F from that matrix and the lift from the CW's sag
    without droppers, some 20 m: the forces then cancelled that lift to five digits.)"""
    n = K.shape[0]
    cw = free[(free % 4) < 2]  # a node's CW deflection and rotation (dof order)
    part = np.full(n, -1)  # 0: the CW's other free dofs r, 1: its dropper nodes p
    part[cw] = 0
    part[cw_drop] = 1
    rest = cw[part[cw] == 0]
    loc = np.zeros(n, dtype=np.int64)  # each dof's place in its part
    loc[rest], loc[cw_drop] = np.arange(len(rest)), np.arange(len(cw_drop))
    mw = np.zeros(n, dtype=bool)
    mw[free[(free % 4) >= 2]] = True
    C = K.tocoo()  # K's entries row by row: the products below sum them in a CSR product's order
    if np.any((part[C.row] >= 0) & mw[C.col] & (C.data != 0)):
        raise SolveError("dropper-length statics: the CW is coupled to the MW without droppers")
    pr, pc = part[C.row], part[C.col]

    def times(a: int, b: int, x: np.ndarray) -> np.ndarray:
        """K_ab x for parts a, b."""
        m = (pr == a) & (pc == b)
        return np.bincount(loc[C.row[m]], weights=C.data[m] * x[loc[C.col[m]]], minlength=int(np.sum(part == a)))

    y_r = BandLU(_kept(K, rest), p=None, what="dropper-length statics").solve(b[rest] - times(0, 1, target))
    return times(1, 0, y_r) + times(1, 1, target) - b[cw_drop]


def _active_set(solve, active0: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Iterate x = solve(active) until the active set it implies stops changing."""
    active = active0.copy()
    for _ in range(MAX_ACTIVE_SET_ITERATIONS):
        x, new = solve(active)
        if np.array_equal(new, active):
            return x, active
        active = new
    raise SolveError(
        f"{what}: active set did not settle after {MAX_ACTIVE_SET_ITERATIONS} "
        f"iterations ({int(np.sum(active != new))} elements still switching)"
    )


def step1(
    mesh: Mesh, catenary: Catenary, vd: VariantData, lengths: np.ndarray, gravity_scale: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Step-1 equilibrium with given unstressed lengths: returns (y1, e0). `gravity_scale`
    scales the self-weight (load steps of the nonlinear statics)."""
    K = asm.stiffness(mesh, vd)
    f = gravity_scale * asm.gravity(mesh, catenary, vd)
    B = asm.dropper_incidence(mesh)
    fixed, fvals = mesh.fixed_dofs, _fixed_values(mesh, catenary)

    def solve(active):
        Ka = K + B.T @ sp.diags(vd.k_d * active) @ B
        # taut dropper force k_d (B y - l0) on the nodes is -B^T F: moves B^T k_d l0 to the load
        y = _solve_fixed(Ka.tocsr(), f + B.T @ (vd.k_d * active * lengths), fixed, fvals)
        return y, laws.dropper_is_taut(B @ y - lengths)

    y1, _ = _active_set(solve, np.ones(len(lengths), bool), "step 1 (gravity and tension)")
    return y1, B @ y1 - lengths


def step2(
    mesh: Mesh,
    vd: VariantData,
    y1: np.ndarray,
    e0: np.ndarray,
    x0: float,
    K: sp.csr_matrix | None = None,
    factors: Factors | None = None,
    matrices: tuple = (),
    B: sp.csr_matrix | None = None,
    n: list[np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The train pressed on, its first pantograph at x0 and pantograph q offset_q behind:
    returns (u2, stage positions of every pantograph, contact force of each [N]). K, B, n: the
    variant's asm.stiffness, asm.dropper_incidence and asm.contact_vector at each pantograph's
    start, when already assembled (a matrix group's). `factors`: factors made for earlier
    variants, reused where `matrices` (a key naming K, k_d, the pantograph springs and k_c)
    and the active set agree."""
    K = asm.stiffness(mesh, vd) if K is None else K
    B = asm.dropper_incidence(mesh) if B is None else B
    n = contact_vectors(mesh, vd, x0) if n is None else n
    npanto = vd.npanto
    # the installed wire's irregularity at each contact point moves where the head meets it
    x_start = x0 - vd.offsets
    y_cw0 = np.array([float(nq @ y1) for nq in n]) + profile(vd.irregularity, x_start)
    ns = len(vd.stage_m)
    Kp = laws.train_chain(vd.stage_k, vd.first)
    fp = np.zeros(ns)
    fp[vd.first[1:] - 1] = vd.uplift
    nd = len(e0)
    fixed = mesh.fixed_dofs
    ndof = mesh.ndof
    heads = vd.first[:-1]

    factors = Factors() if factors is None else factors
    # penetration of pantograph q = y_head - (y_cw0 + n_q u) = c_q x - y_cw0_q
    c = np.zeros((npanto, ndof + ns))
    for q in range(npanto):
        c[q, :ndof], c[q, ndof + heads[q]] = -n[q], 1.0

    # the stages of each pantograph numbered right after the last catenary dof its contact
    # vector touches: the whole system is then banded, and factored as one
    free = _free(ndof, fixed)
    last = [int(np.flatnonzero(nq).max()) for nq in n]
    at = np.repeat(np.searchsorted(free, last, side="right"), np.diff(vd.first))
    order = np.insert(free, at, ndof + np.arange(ns))

    def factor(drop, contact):
        Ka = K + B.T @ sp.diags(vd.k_d * drop) @ B
        Kfull = sp.bmat([[Ka, None], [None, sp.csr_matrix(Kp)]]).tocsr()
        for q in np.flatnonzero(contact):
            cs = sp.csr_matrix(c[q])
            Kfull = Kfull + vd.k_c[q] * (cs.T @ cs)
        return _ordered_factor(Kfull.tocsr(), order)

    def solve(active):
        drop, contact = active[:nd], active[nd:]
        b = np.zeros(ndof + ns)
        # dropper force change: k_d (e0 + B u) on active, 0 on slack, minus the step-1 force
        b[:ndof] = -B.T @ (vd.k_d * drop * e0 - laws.dropper_tension(vd.k_d, e0))
        b[ndof:] = fp
        for q in np.flatnonzero(contact):
            b += vd.k_c[q] * y_cw0[q] * c[q]
        x = factors.get(matrices + (active.tobytes(),), lambda: factor(drop, contact))(b)
        u, yp = x[:ndof], x[ndof:]
        pen = yp[heads] - (y_cw0 + np.array([nq @ u for nq in n]))
        return x, np.concatenate([laws.dropper_is_taut(e0 + B @ u), pen > 0])

    start = np.concatenate([laws.dropper_is_taut(e0), np.ones(npanto, bool)])
    x, _ = _active_set(solve, start, "step 2 (pantograph pressed on)")
    u, yp = x[:ndof], x[ndof:].copy()  # a view would keep all of x alive with the few stage heights
    fc = np.array([laws.contact_force(vd.k_c[q], yp[heads[q]] - (y_cw0[q] + n[q] @ u)) for q in range(npanto)])
    return u, yp, fc


def contact_vectors(mesh: Mesh, vd: VariantData, x0: float) -> list[np.ndarray]:
    """asm.contact_vector of each pantograph at the start, the first at x0."""
    return [asm.contact_vector(mesh, x0 - o) for o in vd.offsets]


def static_state(mesh: Mesh, catenary: Catenary, vd: VariantData, x0: float) -> StaticState:
    """Steps 1 and 2 for one variant."""
    given = catenary.droppers.unstressed_lengths
    base = np.asarray(given, float) if given is not None else design_lengths(mesh, catenary, vd)
    lengths = base + vd.offset
    y1, e0 = step1(mesh, catenary, vd, lengths)
    u2, yp, fc = step2(mesh, vd, y1, e0, x0)
    return StaticState(y1=y1, lengths=lengths, e0=e0, u2=u2, y_panto=yp, contact_force=fc)
