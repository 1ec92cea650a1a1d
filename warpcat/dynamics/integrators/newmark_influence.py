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
from warpcat.kernels.common.banded import ldlt_factor, windowed_responses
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
    reach, g = _couplings(nodes, W, lambda i, j: G[i, j])
    return GroupInfluence(window=W, t=t, reach=reach, g=g)


def _couplings(nodes: np.ndarray, W: int, coupling) -> tuple[int, np.ndarray]:
    """The reach R (largest |i - j| of droppers whose nodes lie within W of each other) and the
    table g[j, k] = coupling(i, j) = q_i^T t_j for i = j - R + k where they do, else 0."""
    nd = len(nodes)
    reach = 0
    for j in range(nd):
        near = np.flatnonzero(np.abs(nodes - nodes[j]) <= W)
        reach = max(reach, int(np.max(np.abs(near - j))))
    g = np.zeros((nd, 2 * reach + 1))
    for j in range(nd):
        for k in range(2 * reach + 1):
            i = j - reach + k
            if 0 <= i < nd and abs(nodes[i] - nodes[j]) <= W:
                g[j, k] = coupling(i, j)
    return reach, g


WINDOW_START = 48
"""Half-width [nodes] of the first local solve of each dropper's response (doubled until the
response has fallen below TRUNCATION well inside it)."""
WINDOW_SLACK = 16
"""Nodes the local solve reaches past the kept window: what it leaves out is below TRUNCATION
times 0.2 ** WINDOW_SLACK (the decay per node at the default mesh and step) of the peak."""


def windowed_influence(mesh: Mesh, groups: list[MatrixGroup], factor: np.ndarray, device="cpu") -> list[GroupInfluence]:
    """The responses t_j = A^-1 q_j of every dropper of every group, solved on a window of
    nodes around the dropper with the groups' LDL^T band factors (`factor`: 1/D in column 0,
    L below, as the kernel reads it), all columns at once: the forward pass starts at the
    load (the rows before it are zero), the backward pass ends R nodes before it. The window
    grows until the kept response (above TRUNCATION of its peak) ends WINDOW_SLACK nodes inside
    it. Equal to group_influence's full solves to round-off."""
    nodes = mesh.dropper_nodes
    nd, ng = len(nodes), len(groups)
    R = WINDOW_START
    while True:
        x = _local_solves(mesh, factor, nodes, R, device)  # (ng, nd, 4 (2 R + 1))
        per_node = np.abs(x).reshape(ng, nd, 2 * R + 1, 4).max(axis=3)
        peak = per_node.max(axis=2, keepdims=True)
        offset = np.abs(np.arange(-R, R + 1))
        widths = np.max(np.where(per_node > TRUNCATION * peak, offset, 0), axis=(1, 2)) + 1  # each group's W
        if int(widths.max()) + WINDOW_SLACK <= R or R >= mesh.nnode:  # R >= nnode: the whole mesh
            break
        R *= 2
    out = []
    for g in range(ng):
        W = int(widths[g])
        t = x[g, :, 4 * (R - W) : 4 * (R + W + 1)]

        def on_window(i, j, t=t, W=W):
            """q_i^T t_j: t_j at dropper i's CW deflection minus its MW deflection."""
            off = 4 * (nodes[i] - nodes[j] + W)
            return t[j, off] - t[j, off + 2]

        reach, gg = _couplings(nodes, W, on_window)
        out.append(GroupInfluence(window=W, t=np.ascontiguousarray(t), reach=reach, g=gg))
    return out


def _local_solves(mesh: Mesh, factor: np.ndarray, nodes: np.ndarray, R: int, device="cpu") -> np.ndarray:
    """A^-1 q_j on nodes node_j - R .. node_j + R of every group and dropper (zero outside the
    mesh), shape (ngroup, ndropper, 4 (2 R + 1)); `factor` (ngroup, ndof (+ rows), 6). One
    thread a group and dropper (kernels/common/banded.py)."""
    ng, nd, ndof = factor.shape[0], len(nodes), mesh.ndof
    n = 4 * (2 * R + 1)
    base = 4 * (nodes - R)  # each window's first dof (< 0 or past the mesh: identity rows), (nd,)
    rows = base[:, None] + np.arange(n)[None, :]  # (nd, n)
    dev = wp.get_device(device)
    y = wp.zeros((ng, nd, n), dtype=wp.float64, device=dev)
    wp.launch(
        windowed_responses,
        dim=(ng, nd),
        device=dev,
        inputs=[
            wp.array(np.ascontiguousarray(factor[:, :ndof]), dtype=wp.float64, device=dev, copy=not dev.is_cpu),
            wp.array(base.astype(np.int32), dtype=int, device=dev),
            4 * R,  # the window's dof of the dropper's CW deflection
            y,
        ],
    )
    y = y.numpy()
    # rows outside the mesh are identity rows of a zero load: zero; in the mesh the window's
    # edge rows lack only what lies beyond it (below TRUNCATION, see windowed_influence)
    outside = (rows < 0) | (rows >= ndof)
    y[:, outside] = 0.0
    return y


def device_influence(mesh: Mesh, groups: list[MatrixGroup], dt: float, damped: bool, device):
    """The kernel's Influence struct for the step matrices (time step dt [s]) of the matrix
    groups: the band factor (1/D on the diagonal), the responses (padded to the widest group)
    and the wire rows of M and K (K only when stiffness-proportional damping, `damped`, needs
    it). Returns it and the widest window [nodes]."""
    band = np.stack([to_band(g.step_matrix(mesh, dt), HALF_BANDWIDTH) for g in groups])
    band = wp.array(band, dtype=wp.float64, device=device)
    wp.launch(ldlt_factor, dim=band.shape[0], inputs=[band], device=device)
    b = band.numpy()
    b[:, :, 0] = 1.0 / b[:, :, 0]
    infl = windowed_influence(mesh, groups, b, device)  # every group's responses from its factor at once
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
    rows = {}  # groups that differ in their tensions only share one M (make_group)
    for g in groups:
        if id(g.M) not in rows:
            rows[id(g.M)] = wire_rows(mesh, g.M, keep_fixed=False)
    mass, f_mass_row = row_table([rows[id(g.M)] for g in groups])
    f.mass = wp.array(mass, dtype=wp.float64, device=device)
    f.mass_row = wp.array(f_mass_row, dtype=int, device=device)
    if damped:
        stiff, stiff_row = row_table([wire_rows(mesh, g.K, keep_fixed=False) for g in groups])
    else:
        stiff, stiff_row = np.zeros((1, 1, 6)), np.zeros((1, 1), dtype=np.int32)
    f.stiffness = wp.array(stiff, dtype=wp.float64, device=device)
    f.stiffness_row = wp.array(stiff_row, dtype=int, device=device)
    return f, max(i.window for i in infl)
