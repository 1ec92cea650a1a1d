"""Per matrix group, what the Newmark kernel needs to resolve droppers and contact locally:
the LDL^T factor of the step matrix and each dropper's response on a window of nodes.

The step matrix A = K + K_d + a0 M + a1 C is dominated by a0 M, so its inverse decays
geometrically away from a load (by roughly 0.2 per node at the default mesh and step). A
dropper's response t_j = A^-1 q_j (q_j = e_cw - e_mw at its node) is kept on the nodes where
it is above TRUNCATION times its peak; what is cut off is below round-off. The same window,
one node wider, bounds the contact's response, solved with the factor in the kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import warp as wp

from warpcat.fem.band import row_table, to_band, wire_rows
from warpcat.fem.mesh import HALF_BANDWIDTH, Mesh
from warpcat.kernels.common.banded import ldlt_factor
from warpcat.kernels.newmark.kernel import Influence
from warpcat.statics.groups import MatrixGroup

TRUNCATION = 1e-17
"""Relative size below which a response is cut off (float64 round-off is 1.1e-16)."""


@dataclass
class GroupInfluence:
    """Host side of one matrix group's responses."""

    window: int
    """Half-width W [nodes]."""
    t: np.ndarray
    """t_j on nodes node_j - W .. node_j + W [m/N], shape (ndropper, 4 (2 W + 1))."""
    reach: int
    """Largest |i - j| of droppers whose windows overlap."""
    g: np.ndarray
    """G[j, k] = q_(j - reach + k)^T t_j [m/N], shape (ndropper, 2 reach + 1)."""


def dropper_loads(group: MatrixGroup) -> sp.csc_matrix:
    """Q with column j = q_j = e_cw - e_mw at dropper j's node (-Bᵀ), shape (ndof, ndropper)."""
    return (-group.B.T).tocsc()


def group_influence(mesh: Mesh, group: MatrixGroup, A: sp.csr_matrix) -> GroupInfluence:
    """Responses of the droppers to unit load pairs under the group's step matrix A (fixed dofs
    as identity rows and columns)."""
    Q = dropper_loads(group)
    T = spla.splu(A.tocsc()).solve(Q.toarray())  # (ndof, nd)
    nodes = mesh.dropper_nodes
    per_node = np.abs(T).reshape(mesh.nnode, 4, -1).max(axis=1)  # (nnode, nd)
    W = 1
    for j, node in enumerate(nodes):
        big = np.flatnonzero(per_node[:, j] > TRUNCATION * per_node[:, j].max())
        W = max(W, int(np.max(np.abs(big - node))))
    W += 1
    nd = len(nodes)
    t = np.zeros((nd, 4 * (2 * W + 1)))
    for j, node in enumerate(nodes):
        lo = 4 * (node - W)
        a, b = max(lo, 0), min(lo + t.shape[1], mesh.ndof)
        t[j, a - lo : b - lo] = T[a:b, j]
    G = Q.T @ T  # (nd, nd): q_i^T t_j
    reach = 0
    for j in range(nd):
        near = np.flatnonzero(np.abs(nodes - nodes[j]) <= W)
        reach = max(reach, int(np.max(np.abs(near - j))))
    g = np.zeros((nd, 2 * reach + 1))
    for j in range(nd):
        for k in range(2 * reach + 1):
            i = j - reach + k
            if 0 <= i < nd and abs(nodes[i] - nodes[j]) <= W:
                g[j, k] = G[i, j]
    return GroupInfluence(window=W, t=t, reach=reach, g=g)


def device_influence(mesh: Mesh, groups: list[MatrixGroup], dt: float, damped: bool, device):
    """The kernel's Influence struct for the step matrices (time step dt [s]) of the matrix
    groups: the band factor (1/D on the diagonal), the responses (padded to the widest group)
    and the wire rows of M and K (K only when stiffness-proportional damping, `damped`, needs
    it). Returns it and the widest window [nodes]."""
    matrices = [g.step_matrix(mesh, dt) for g in groups]
    infl = [group_influence(mesh, g, A) for g, A in zip(groups, matrices)]
    band = wp.array(np.stack([to_band(A, HALF_BANDWIDTH) for A in matrices]), dtype=wp.float64, device=device)
    wp.launch(ldlt_factor, dim=band.shape[0], inputs=[band], device=device)
    b = band.numpy()
    b[:, :, 0] = 1.0 / b[:, :, 0]
    b = np.concatenate([b, np.zeros((b.shape[0], HALF_BANDWIDTH, b.shape[2]))], axis=1)  # rows past the end
    nwin = max(i.t.shape[1] for i in infl)
    ng = max(i.g.shape[1] for i in infl)
    nd = len(mesh.dropper_nodes)
    t = np.zeros((len(infl), nd, nwin))
    g = np.zeros((len(infl), nd, ng))
    for k, i in enumerate(infl):
        t[k, :, : i.t.shape[1]] = i.t
        g[k, :, : i.g.shape[1]] = i.g
    f = Influence()
    f.band = wp.array(b, dtype=wp.float64, device=device)
    f.window = wp.array(np.array([i.window for i in infl], dtype=np.int32), dtype=int, device=device)
    f.t = wp.array(t, dtype=wp.float64, device=device)
    f.reach = wp.array(np.array([i.reach for i in infl], dtype=np.int32), dtype=int, device=device)
    f.g = wp.array(g, dtype=wp.float64, device=device)
    mass, f_mass_row = row_table([wire_rows(mesh, g.M, keep_fixed=False) for g in groups])
    f.mass = wp.array(mass, dtype=wp.float64, device=device)
    f.mass_row = wp.array(f_mass_row, dtype=int, device=device)
    if damped:
        stiff, stiff_row = row_table([wire_rows(mesh, g.K, keep_fixed=False) for g in groups])
    else:
        stiff, stiff_row = np.zeros((1, 1, 6)), np.zeros((1, 1), dtype=np.int32)
    f.stiffness = wp.array(stiff, dtype=wp.float64, device=device)
    f.stiffness_row = wp.array(stiff_row, dtype=int, device=device)
    return f, max(i.window for i in infl)
