"""Float64 element matrices and global sparse assembly of the linearised vertical model.

This is the NumPy/SciPy side of the physics (statics, the SciPy reference, the explicit
stable-step estimate). The Warp kernels in ``warpcat.kernels.common.elements`` implement the
same element laws; tests compare the two.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from warpcat.design.spec import GRAVITY, Catenary
from warpcat.design.variants import VariantData
from warpcat.fem import laws
from warpcat.fem.mesh import CW, MW, Mesh, dof


def hermite(xi: float, h: float) -> np.ndarray:
    """Hermite cubic shape functions at xi = (x - x_e)/h for dofs [w1, th1, w2, th2]."""
    return np.array(
        [1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, h * (-(xi**2) + xi**3)]
    )


def beam_stiffness(h: np.ndarray, EI, T) -> np.ndarray:
    """Bending + geometric (tension) stiffness of Hermite beam elements, shape (n, 4, 4); EI and T
    one value for all, or one an element."""
    h = np.asarray(h, float)[:, None, None]
    EI, T = _per_element(EI, 3), _per_element(T, 3)
    kb = np.array([[12, 6, -12, 6], [6, 4, -6, 2], [-12, -6, 12, -6], [6, 2, -6, 4]], float)
    # powers of h: bending EI/h^3 * [12, 6h, ...]; geometric T/(30h) * [36, 3h, ...]
    p = np.array([[0, 1, 0, 1], [1, 2, 1, 2], [0, 1, 0, 1], [1, 2, 1, 2]])
    kg = np.array([[36, 3, -36, 3], [3, 4, -3, -1], [-36, -3, 36, -3], [3, -1, -3, 4]], float)
    return EI / h**3 * kb * h**p + T / (30 * h) * kg * h**p


def _per_element(value, ndim: int):
    """A scalar as it is, one value an element shaped (n, 1, ...) to broadcast over `ndim` axes."""
    a = np.asarray(value, float)
    return value if a.ndim == 0 else a.reshape((-1,) + (1,) * (ndim - 1))


def beam_mass(h: np.ndarray, rho) -> np.ndarray:
    """Consistent mass of Hermite beam elements, shape (n, 4, 4); rho one value for all or one an
    element."""
    h = np.asarray(h, float)[:, None, None]
    rho = _per_element(rho, 3)
    m = np.array([[156, 22, 54, -13], [22, 4, 13, -3], [54, 13, 156, -22], [-13, -3, -22, 4]], float)
    p = np.array([[0, 1, 0, 1], [1, 2, 1, 2], [0, 1, 0, 1], [1, 2, 1, 2]])
    return rho * h / 420 * m * h**p


def beam_mass_hrz(h: np.ndarray, rho) -> np.ndarray:
    """HRZ-lumped mass of Hermite beam elements: rho h/2 per node, rho h^3/78 per rotation; (n, 4)."""
    h = np.asarray(h, float)[:, None]
    rho = _per_element(rho, 2)
    return rho * h * np.concatenate([0.5 + 0 * h, h**2 / 78, 0.5 + 0 * h, h**2 / 78], axis=1)


def beam_gravity(h: np.ndarray, rho) -> np.ndarray:
    """Consistent nodal loads of the self-weight q = -rho g, shape (n, 4)."""
    h = np.asarray(h, float)[:, None]
    rho = _per_element(rho, 2)
    q = -rho * GRAVITY
    return q * np.concatenate([h / 2, h**2 / 12, h / 2, -(h**2) / 12], axis=1)


def element_wire(mesh: Mesh, vd: VariantData, wire: int) -> tuple:
    """(T, rho, EI) of `wire` in each element: the variant's three numbers, or where the line's
    sections have wires of their own (VariantData.section_wires) an array of each, shape (nelem,)."""
    if vd.section_wires is None:
        return vd.T[wire], vd.rho[wire], vd.EI[wire]
    chain = np.searchsorted(mesh.chain_starts, mesh.elements, side="right") - 1
    own = vd.section_wires[chain, wire]
    return own[:, 0], own[:, 1], own[:, 2]


def _element_dofs(mesh: Mesh, wire: int) -> np.ndarray:
    e = mesh.elements
    return np.stack([dof(e, wire), dof(e, wire, True), dof(e + 1, wire), dof(e + 1, wire, True)], axis=1)


def _scatter(mesh: Mesh, wire: int, ke: np.ndarray) -> sp.coo_matrix:
    d = _element_dofs(mesh, wire)
    rows = np.repeat(d, 4, axis=1).ravel()
    cols = np.tile(d, (1, 4)).ravel()
    return sp.coo_matrix((ke.ravel(), (rows, cols)), shape=(mesh.ndof, mesh.ndof))


def interior_masts(mesh: Mesh) -> np.ndarray:
    """Node indices of the masts with a steady arm (all but the two ends of each section)."""
    if mesh.chains is None:
        return mesh.mast_nodes[1:-1]
    return np.setdiff1d(mesh.mast_nodes, mesh.ends)


def interior_lift(mesh: Mesh) -> np.ndarray:
    """Contact-wire lift at each of interior_masts [m] (zeros where the mesh has no lifts)."""
    if mesh.mast_lift is None:
        return np.zeros(len(interior_masts(mesh)))
    keep = ~np.isin(mesh.mast_nodes, mesh.ends)
    return mesh.lift[keep]


def mast_heights(mesh: Mesh, nodes: np.ndarray) -> np.ndarray:
    """Contact-wire lift at the masts among `nodes` [m] (nodes that are masts)."""
    return mesh.lift[np.searchsorted(mesh.mast_nodes, nodes)]


def dropper_masses(mesh: Mesh, catenary: Catenary) -> np.ndarray:
    """Dropper and clamp masses on vertical dofs [kg], shape (ndof,): each dropper half on each
    of its nodes, the clamps on theirs."""
    d = catenary.droppers
    half = d.masses(len(mesh.dropper_nodes)) / 2
    m = np.zeros(mesh.ndof)
    m[dof(mesh.dropper_nodes, CW)] += d.clamp_mass_contact + half
    m[dof(mesh.dropper_nodes, MW)] += d.clamp_mass_messenger + half
    return m


def point_masses(mesh: Mesh, catenary: Catenary, vd: VariantData) -> np.ndarray:
    """Lumped point masses on vertical dofs [kg], shape (ndof,): dropper and clamp masses, and
    the steady arm's inertia (laws.steady_arm_inertia) at the CW of each interior mast."""
    m = dropper_masses(mesh, catenary)
    m[dof(interior_masts(mesh), CW)] += laws.steady_arm_inertia(vd.m_sa)
    return m


def stiffness(mesh: Mesh, vd: VariantData) -> sp.csr_matrix:
    """Beam stiffness of both wires plus the steady-arm restraint (the tangent of
    laws.steady_arm_force) and the messenger's elastic supports, no droppers, (ndof, ndof)."""
    K = 0
    for w in (CW, MW):
        T, _, EI = element_wire(mesh, vd, w)
        K = K + _scatter(mesh, w, beam_stiffness(mesh.h, EI, T))
    sa = np.zeros(mesh.ndof)
    sa[dof(interior_masts(mesh), CW)] = -laws.steady_arm_force(vd.k_sa, 1.0)
    if len(mesh.mw_sprung):
        sa[dof(mesh.mw_sprung, MW)] += vd.k_ms
    return (K.tocsr() + sp.diags(sa)).tocsr()


def mass(mesh: Mesh, catenary: Catenary, vd: VariantData, lumped: bool) -> sp.csr_matrix:
    """Mass matrix: consistent (Newmark) or HRZ-lumped diagonal (explicit), with point masses."""
    if lumped:
        diag = np.zeros(mesh.ndof)
        for w in (CW, MW):
            np.add.at(diag, _element_dofs(mesh, w), beam_mass_hrz(mesh.h, element_wire(mesh, vd, w)[1]))
        return sp.diags(diag + point_masses(mesh, catenary, vd)).tocsr()
    M = sum(_scatter(mesh, w, beam_mass(mesh.h, element_wire(mesh, vd, w)[1])) for w in (CW, MW))
    return (M.tocsr() + sp.diags(point_masses(mesh, catenary, vd))).tocsr()


def gravity(mesh: Mesh, catenary: Catenary, vd: VariantData) -> np.ndarray:
    """Static load vector [N], shape (ndof,): the self-weight of the wires, the point masses and
    the steady arms' share (laws.steady_arm_weight), and on an elastic messenger support
    k_ms times the encumbrance (the spring is unstretched there; K holds k_ms). In a line of
    several sections the masts of an overlap carry their lift: a steady arm registers its wire
    that high (k_sa times the lift), the messenger's support stands that much higher."""
    f = np.zeros(mesh.ndof)
    if len(mesh.mw_sprung):
        f[dof(mesh.mw_sprung, MW)] += vd.k_ms * (catenary.encumbrance + mast_heights(mesh, mesh.mw_sprung))
    for w in (CW, MW):
        np.add.at(f, _element_dofs(mesh, w), beam_gravity(mesh.h, element_wire(mesh, vd, w)[1]))
    f[dof(interior_masts(mesh), CW)] -= laws.steady_arm_weight(vd.m_sa)
    if mesh.mast_lift is not None:  # the steady arm registers the wire at its mast's lift
        f[dof(interior_masts(mesh), CW)] -= laws.steady_arm_force(vd.k_sa, interior_lift(mesh))
    return f - GRAVITY * dropper_masses(mesh, catenary)


def dropper_incidence(mesh: Mesh) -> sp.csr_matrix:
    """B with B @ u = MW minus CW vertical displacement at each dropper, (ndropper, ndof)."""
    nd = len(mesh.dropper_nodes)
    rows = np.repeat(np.arange(nd), 2)
    cols = np.stack([dof(mesh.dropper_nodes, MW), dof(mesh.dropper_nodes, CW)], axis=1).ravel()
    vals = np.tile([1.0, -1.0], nd)
    return sp.csr_matrix((vals, (rows, cols)), shape=(nd, mesh.ndof))


def contact_vector(mesh: Mesh, xp: float, chain: int = 0) -> np.ndarray:
    """Vector n with n @ u = the vertical displacement of `chain`'s CW at x = xp (Hermite
    interpolation)."""
    e = mesh.element_at(xp, chain)
    h = mesh.x[e + 1] - mesh.x[e]
    n = np.zeros(mesh.ndof)
    n[[dof(e, CW), dof(e, CW, True), dof(e + 1, CW), dof(e + 1, CW, True)]] = hermite((xp - mesh.x[e]) / h, h)
    return n
