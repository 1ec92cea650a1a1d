"""Geometrically nonlinear statics (float64, SciPy sparse) for form-finding (docs/model.md §2, §5).

Both wires are co-rotational 2D Euler-Bernoulli beams with axial stiffness (nodal x, y,
theta), stress-free straight with element lengths L0 = s_w h (h: the design spacing,
s_w: the wire's pre-shortening factor); droppers are tension-only bars with an unstressed
length joining the CW and MW nodes of the same index. Supports follow docs/model.md §2: CW and MW
held vertically at both line ends, MW held vertically at every mast (each at its mast's lift on a
section of a line of several), x held at x = 0,
the tensions applied as horizontal forces at the far end. Interior CW mast nodes carry
half the steady-arm weight and no vertical restraint.

Gravity is applied in load steps, each solved by Newton-Raphson with a backtracking line
search, starting from the linearised vertical model's equilibrium for that load level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from warpcat.design.sections import one_section_only
from warpcat.design.spec import GRAVITY, Design
from warpcat.design.variants import VariantData
from warpcat.errors import SolveError
from warpcat.fem import assembly as asm
from warpcat.fem import laws
from warpcat.fem.mesh import CW, MW, Mesh, dof
from warpcat.statics import linear as lin

NDOF_NODE = 6
RESIDUAL_TOL = 1e-7
"""Newton converges when the largest free residual is below this [N or N m]."""
MAX_NEWTON = 30


def ndof(node, wire: int, comp: int):
    """Nonlinear dof index: comp 0 = x-displacement from the design position (x itself would
    lose the residual's last digits to the 600 m coordinates), 1 = y, 2 = theta."""
    return NDOF_NODE * np.asarray(node) + 3 * wire + comp


@dataclass
class NonlinearModel:
    """One catenary variant for the nonlinear statics."""

    mesh: Mesh
    design: Design
    vd: VariantData
    EA: tuple[float, float]
    """Axial stiffness of (CW, MW) [N]."""
    bilateral: bool = False
    """Droppers resist compression too. Form-finding uses this: a dropper that went slack
    during a line search would have no gradient and BFGS could not pull it back; at a
    valid solution every dropper is in tension and both laws give the same state."""

    @property
    def n(self) -> int:
        return NDOF_NODE * self.mesh.nnode

    def fixed(self) -> tuple[np.ndarray, np.ndarray]:
        """Held dofs and their values (x at the design position at x = 0); the CW's ends and
        the MW's supports raised by their masts' lift where the mesh has lifts (a section of a
        line, warpcat.statics.section_parts)."""
        m, enc = self.mesh, self.design.catenary.encumbrance
        lift = m.lift
        idx = [ndof(0, CW, 0), ndof(0, MW, 0)]
        val = [0.0, 0.0]
        for k in (0, -1):
            idx.append(ndof(m.mast_nodes[k], CW, 1))
            val.append(0.0 + lift[k])
        for k, node in enumerate(m.mast_nodes):
            idx.append(ndof(node, MW, 1))
            val.append(enc + lift[k])
        return np.array(idx), np.array(val)

    def external(self, L0) -> tuple[np.ndarray, np.ndarray]:
        """Loads at full gravity and the end tensions. Self-weight per unstressed length,
        rho g L0 (1 + T/EA) per element (the mass of the element at its design stretch: a
        sagging wire weighs its arc, not its span), half to each node, with the consistent
        end moments; half the steady-arm weight at interior CW masts; point masses."""
        m, vd = self.mesh, self.vd
        f = np.zeros(self.n)
        lin_g = asm.gravity(m, self.design.catenary, vd)  # moments and point masses of the linear model
        nodes = np.arange(m.nnode)
        for w in (CW, MW):
            f[ndof(nodes, w, 2)] = lin_g[dof(nodes, w, True)]
            wire_only = asm.beam_gravity(m.h, vd.rho[w])[:, [0, 2]]
            point = lin_g[dof(nodes, w)].copy()
            np.subtract.at(point, np.stack([np.arange(m.nelem), np.arange(1, m.nnode)], 1), wire_only)
            half = -0.5 * GRAVITY * vd.rho[w] * L0[w] * (1.0 + vd.T[w] / self.EA[w])
            fy = point
            np.add.at(fy, np.arange(m.nelem), half)
            np.add.at(fy, np.arange(1, m.nnode), half)
            f[ndof(nodes, w, 1)] = fy
        last = m.nnode - 1
        f_t = np.zeros(self.n)
        f_t[ndof(last, CW, 0)] = vd.T[0]
        f_t[ndof(last, MW, 0)] = vd.T[1]
        return f, f_t

    def weight_dL0(self, wire: int) -> float:
        """d(vertical load at each end node)/dL0 of an element of `wire` [N/m]."""
        return -0.5 * GRAVITY * self.vd.rho[wire] * (1.0 + self.vd.T[wire] / self.EA[wire])

    def beam_dofs(self, wire: int) -> np.ndarray:
        """Dofs of every element of `wire`, shape (nelem, 6)."""
        e = np.arange(self.mesh.nelem)
        return np.stack(
            [
                ndof(e, wire, 0),
                ndof(e, wire, 1),
                ndof(e, wire, 2),
                ndof(e + 1, wire, 0),
                ndof(e + 1, wire, 1),
                ndof(e + 1, wire, 2),
            ],
            axis=1,
        )

    def dropper_dofs(self) -> np.ndarray:
        """(x, y) dofs of the CW and MW ends of every dropper, shape (ndropper, 4)."""
        dn = self.mesh.dropper_nodes
        return np.stack([ndof(dn, CW, 0), ndof(dn, CW, 1), ndof(dn, MW, 0), ndof(dn, MW, 1)], axis=1)

    def forces(self, q: np.ndarray, lengths: np.ndarray, L0: tuple[np.ndarray, np.ndarray], tangent: bool = True):
        """Internal force vector and (optionally) tangent stiffness at configuration q, with
        unstressed dropper lengths `lengths` and element lengths L0 = (CW, MW) [m]."""
        m, vd = self.mesh, self.vd
        fint = np.zeros(self.n)
        rows, cols, vals = [], [], []
        h = m.h
        for w in (CW, MW):
            d = self.beam_dofs(w)
            fe, ke = corot_beam(q[d], h, L0[w], self.EA[w], vd.EI[w], tangent)
            np.add.at(fint, d, fe)
            if tangent:
                rows.append(np.repeat(d, 6, axis=1).ravel())
                cols.append(np.tile(d, (1, 6)).ravel())
                vals.append(ke.ravel())
        d = self.dropper_dofs()
        fe, ke = dropper_bar(q[d], lengths, vd.k_d, tangent, self.bilateral)
        np.add.at(fint, d, fe)
        sa = ndof(asm.interior_masts(m), CW, 1)
        fint[sa] -= laws.steady_arm_force(vd.k_sa, q[sa])
        if not tangent:
            return fint, None
        rows.append(np.repeat(d, 4, axis=1).ravel())
        cols.append(np.tile(d, (1, 4)).ravel())
        vals.append(ke.ravel())
        K = sp.coo_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(self.n, self.n)
        ).tocsr()
        k_sa = -laws.steady_arm_force(vd.k_sa, 1.0)  # its tangent
        K = K + sp.csr_matrix((np.full(len(sa), k_sa), (sa, sa)), shape=K.shape)
        return fint, K


def _corot_geometry(qe: np.ndarray, h: np.ndarray):
    """Chord length, local rotations and the B-matrix rows of co-rotational elements."""
    dx = h + qe[:, 3] - qe[:, 0]
    dy = qe[:, 4] - qe[:, 1]
    l = np.hypot(dx, dy)
    c, s = dx / l, dy / l
    beta = np.arctan2(dy, dx)
    z0 = np.zeros_like(l)
    r = np.stack([-c, -s, z0, c, s, z0], axis=1)
    zv = np.stack([s, -c, z0, -s, c, z0], axis=1)
    Ba = np.stack([-s / l, c / l, z0 + 1, s / l, -c / l, z0], axis=1)
    Bb = np.stack([-s / l, c / l, z0, s / l, -c / l, z0 + 1], axis=1)
    return l, qe[:, 2] - beta, qe[:, 5] - beta, r, zv, Ba, Bb


def corot_beam(qe: np.ndarray, h: np.ndarray, L0: np.ndarray, EA: float, EI: float, tangent: bool = True):
    """Co-rotational 2D beam elements (Crisfield): qe (n, 6) = (ua, ya, tha, ub, yb, thb), u the
    x-displacement from the design positions (h apart), y absolute; stress-free straight and
    horizontal with length L0. Returns forces (n, 6) and tangents (n, 6, 6)."""
    l, ta, tb, r, zv, Ba, Bb = _corot_geometry(qe, h)
    N = EA * (l - L0) / L0
    Ma = EI / L0 * (4 * ta + 2 * tb)
    Mb = EI / L0 * (2 * ta + 4 * tb)
    f = N[:, None] * r + Ma[:, None] * Ba + Mb[:, None] * Bb
    if not tangent:
        return f, None
    k11, k12 = 4 * EI / L0, 2 * EI / L0

    def outer(a, b):
        return np.einsum("ni,nj->nij", a, b)

    K = (
        (EA / L0)[:, None, None] * outer(r, r)
        + k11[:, None, None] * (outer(Ba, Ba) + outer(Bb, Bb))
        + k12[:, None, None] * (outer(Ba, Bb) + outer(Bb, Ba))
        + (N / l)[:, None, None] * outer(zv, zv)
        + ((Ma + Mb) / l**2)[:, None, None] * (outer(r, zv) + outer(zv, r))
    )
    return f, K


def corot_beam_dL0(qe: np.ndarray, h: np.ndarray, L0: np.ndarray, EA: float, EI: float) -> np.ndarray:
    """Derivative of corot_beam's forces with respect to each element's unstressed length, (n, 6)."""
    l, ta, tb, r, _, Ba, Bb = _corot_geometry(qe, h)
    dN = -EA * l / L0**2
    dMa = -EI / L0**2 * (4 * ta + 2 * tb)
    dMb = -EI / L0**2 * (2 * ta + 4 * tb)
    return dN[:, None] * r + dMa[:, None] * Ba + dMb[:, None] * Bb


def dropper_bar(qe: np.ndarray, L0: np.ndarray, k: float, tangent: bool = True, bilateral: bool = False):
    """Tension-only bars, qe (n, 4) = (xa, ya, xb, yb); force k max(0, l - L0) (k (l - L0)
    when bilateral)."""
    d = qe[:, 2:] - qe[:, :2]  # both ends share the design x: the x-difference of displacements
    l = np.hypot(d[:, 0], d[:, 1])
    e = d / l[:, None]
    N = k * (l - L0) if bilateral else laws.dropper_tension(k, l - L0)
    f = np.concatenate([-N[:, None] * e, N[:, None] * e], axis=1)
    if not tangent:
        return f, None
    active = np.ones_like(l) if bilateral else laws.dropper_is_taut(l - L0).astype(float)
    ee = np.einsum("ni,nj->nij", e, e)
    kb = (k * active)[:, None, None] * ee + (N / l)[:, None, None] * (np.eye(2)[None] - ee)
    K = np.concatenate([np.concatenate([kb, -kb], axis=2), np.concatenate([-kb, kb], axis=2)], axis=1)
    return f, K


@dataclass
class NonlinearState:
    q: np.ndarray
    """Equilibrium configuration (x, y, theta per node and wire), shape (n,)."""
    K: sp.csr_matrix
    """Tangent stiffness at q (full, fixed dofs included)."""
    newton_iterations: int
    load_steps: int


def straight_lengths(model: NonlinearModel) -> tuple[np.ndarray, np.ndarray]:
    """Unstressed element lengths that a straight wire under its tension T would stretch to
    the design spacing: h / (1 + T / EA), per wire."""
    return tuple(model.mesh.h / (1.0 + model.vd.T[w] / model.EA[w]) for w in (CW, MW))


def _linear_guess(model: NonlinearModel, lengths: np.ndarray, L0, lam: float) -> np.ndarray:
    """Configuration from the linearised vertical model at gravity fraction lam; x from the
    straight stretched wire."""
    m, vd, design = model.mesh, model.vd, model.design
    y_lin, _ = lin.step1(m, design.catenary, vd, lengths, gravity_scale=lam)
    q = np.zeros(model.n)
    for w in (CW, MW):
        stretched = np.concatenate([[0.0], np.cumsum(L0[w] * (1.0 + vd.T[w] / model.EA[w]))])
        q[ndof(np.arange(m.nnode), w, 0)] = stretched - m.x
        q[ndof(np.arange(m.nnode), w, 1)] = y_lin[dof(np.arange(m.nnode), w)]
        q[ndof(np.arange(m.nnode), w, 2)] = y_lin[dof(np.arange(m.nnode), w, True)]
    return q


def solve(
    model: NonlinearModel,
    lengths: np.ndarray,
    L0=None,
    guess: np.ndarray | None = None,
    load_steps: int = 1,
    max_cuts: int = 4,
) -> NonlinearState:
    """Nonlinear equilibrium with unstressed dropper lengths `lengths` [m] and element lengths
    L0 = (CW, MW) (default: straight_lengths). With a guess, one Newton solve at full load;
    otherwise gravity in `load_steps` steps (doubled up to `max_cuts` times when one fails)."""
    s = L0 if L0 is not None else straight_lengths(model)
    fixed, fval = model.fixed()
    free = np.setdiff1d(np.arange(model.n), fixed)
    fg, ft = model.external(s)
    if guess is not None:
        q, its = _newton(model, lengths, s, guess, fg + ft, fixed, fval, free, "full load")
        return NonlinearState(q=q, K=model.forces(q, lengths, s)[1], newton_iterations=its, load_steps=1)
    last_err = None
    for cut in range(max_cuts + 1):
        steps = load_steps * 2**cut
        try:
            q_prev, lam_prev, its_total = None, 0.0, 0
            for k in range(1, steps + 1):
                lam = k / steps
                g = _linear_guess(model, lengths, s, lam)
                if q_prev is not None:  # predictor: previous solution + the linear increment
                    g = q_prev + g - _linear_guess(model, lengths, s, lam_prev)
                q_prev, its = _newton(
                    model,
                    lengths,
                    s,
                    g,
                    lam * fg + ft,
                    fixed,
                    fval,
                    free,
                    f"load step {k}/{steps} (gravity x {lam:.3f})",
                )
                lam_prev, its_total = lam, its_total + its
            return NonlinearState(
                q=q_prev, K=model.forces(q_prev, lengths, s)[1], newton_iterations=its_total, load_steps=steps
            )
        except SolveError as e:
            last_err = e
    raise last_err


def _newton(model, lengths, s, q0, fext, fixed, fval, free, where: str):
    q = q0.copy()
    q[fixed] = fval
    fint, K = model.forces(q, lengths, s)
    r = fint - fext
    norm = np.max(np.abs(r[free]))
    for it in range(1, MAX_NEWTON + 1):
        if norm < RESIDUAL_TOL:
            return q, it - 1
        dq = np.zeros(model.n)
        dq[free] = spla.spsolve(K[free][:, free].tocsc(), -r[free])
        step = 1.0
        for _ in range(12):
            qn = q + step * dq
            fn, Kn = model.forces(qn, lengths, s)
            rn = fn - fext
            nn = np.max(np.abs(rn[free]))
            if np.isfinite(nn) and nn < norm:
                break
            step *= 0.5
        q, K, r, norm = qn, Kn, rn, nn
    if norm < RESIDUAL_TOL:
        return q, MAX_NEWTON
    raise SolveError(
        f"nonlinear statics did not converge at {where}: largest residual {norm:.3e} "
        f"after {MAX_NEWTON} Newton iterations (tolerance {RESIDUAL_TOL:g})"
    )


def make_model(mesh: Mesh, design: Design, vd: VariantData) -> NonlinearModel:
    c = design.catenary
    one_section_only(c.sections, "the nonlinear statics")
    return NonlinearModel(
        mesh=mesh, design=design, vd=vd, EA=(c.contact_wire.axial_stiffness, c.messenger_wire.axial_stiffness)
    )


def dropper_forces(model: NonlinearModel, q: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Dropper tensions [N] at configuration q."""
    dn = model.mesh.dropper_nodes
    dx = q[ndof(dn, MW, 0)] - q[ndof(dn, CW, 0)]
    dy = q[ndof(dn, MW, 1)] - q[ndof(dn, CW, 1)]
    return laws.dropper_tension(model.vd.k_d, np.hypot(dx, dy) - lengths)
