"""Step-1 states of many variants at once (``kernels/common/statics.py``): each row its own
unstressed dropper lengths (Monte Carlo tolerance studies) on its matrix group's stiffness,
all rows in one Warp launch."""

from __future__ import annotations

import numpy as np
import warp as wp

from warpcat.design.spec import Catenary, Design
from warpcat.design.variants import make_variants, variant_data
from warpcat.device import get_device
from warpcat.fem.band import hold_fixed, to_band
from warpcat.fem.mesh import HALF_BANDWIDTH, Mesh, build_mesh
from warpcat.kernels.common.statics import static_lengths
from warpcat.statics import linear as lin
from warpcat.statics.groups import MatrixGroup, make_group
from warpcat.statics.own_droppers import with_own_droppers

WORKSPACE_BYTES_CPU = 256 * 2**20
"""Band factors and solutions one launch of the step-1 kernel may hold on a CPU (a few hundred
rows: enough to keep every core busy)."""
WORKSPACE_BYTES_CUDA = 4 * 2**30
"""The same on a GPU, where a launch needs thousands of rows to fill the device."""


def step1_rows(
    mesh: Mesh,
    catenary: Catenary,
    groups: list[MatrixGroup],
    row_group: np.ndarray,
    lengths: np.ndarray,
    device: str = "cpu",
) -> tuple[np.ndarray, np.ndarray, list[str | None], np.ndarray]:
    """Linear step-1 equilibria of rows with unstressed lengths `lengths` (nrow, ndropper) [m]
    on the matrix groups `groups` (row r uses groups[row_group[r]]).
    Returns y1 (nrow, ndof), e0 (nrow, ndropper), why each row failed (None: solved) and the
    active-set passes of each row (-1: did not settle, 0: not run)."""
    nrow, nd = lengths.shape
    y1 = np.zeros((nrow, mesh.ndof))
    e0 = np.zeros((nrow, nd))
    errors: list[str | None] = [None] * nrow
    passes = np.zeros(nrow, dtype=int)
    dev = get_device(device)
    fixed, fvals = mesh.fixed_dofs, lin._fixed_values(mesh, catenary)
    # each row factors its own band: launches of a bounded number of rows bound that workspace
    budget = WORKSPACE_BYTES_CUDA if dev.is_cuda else WORKSPACE_BYTES_CPU
    rows_per_launch = max(1, budget // (8 * mesh.ndof * (HALF_BANDWIDTH + 2)))
    for g in np.unique(row_group):
        rows = np.flatnonzero(row_group == g)
        grp = groups[g]
        B = grp.B
        if grp.error:
            for r in rows:
                errors[r] = grp.error
            continue
        f0 = grp.gravity - grp.K[:, fixed] @ fvals
        f0[fixed] = fvals
        shared = _put_group(mesh, grp, f0, dev)
        k_d = wp.array(np.asarray(grp.data.k_d, dtype=np.float64), dtype=wp.float64, device=dev)  # each dropper's
        for chunk in np.array_split(rows, -(-len(rows) // rows_per_launch)):
            n = len(chunk)
            band, y, active, status, ell = _put_rows(mesh, lengths[chunk], dev)
            wp.launch(
                static_lengths,
                dim=n,
                device=dev,
                inputs=[
                    *shared,
                    k_d,
                    ell,
                    band,
                    y,
                    active,
                    status,
                ],
            )
            yc = y.numpy()
            y1[chunk] = yc
            e0[chunk] = (B @ yc.T).T - lengths[chunk]
            passes[chunk] = status.numpy()
            del band, y, yc  # before the next launch allocates its own
        for r in rows:
            if passes[r] < 0 or not np.all(np.isfinite(y1[r])):
                errors[r] = (
                    "static solve failed: step 1 (gravity and tension): active set did not settle"
                    if passes[r] < 0
                    else "static solve failed: step 1 solution is not finite"
                )
    return y1, e0, errors, passes


def _put_group(mesh: Mesh, grp: MatrixGroup, f0: np.ndarray, device) -> tuple:
    """The static kernel's inputs shared by a matrix group's rows on `device` (its io): the band
    of K with the held dofs as identity rows, the load with the held values, the dropper nodes."""
    band0 = wp.array(to_band(hold_fixed(mesh, grp.K), HALF_BANDWIDTH)[None], dtype=wp.float64, device=device)
    nodes = wp.array(mesh.dropper_nodes.astype(np.int32), dtype=int, device=device)
    return band0, wp.array(f0, dtype=wp.float64, device=device), nodes


def _put_rows(mesh: Mesh, lengths: np.ndarray, device) -> tuple:
    """The static kernel's per-row arrays of one launch on `device`: each row's band workspace,
    solution, active set and status, and its unstressed lengths (nrow, ndropper) [m]."""
    n, nd = lengths.shape
    return (
        wp.zeros((n, mesh.ndof, HALF_BANDWIDTH + 1), dtype=wp.float64, device=device),
        wp.zeros((n, mesh.ndof), dtype=wp.float64, device=device),
        wp.zeros((n, nd), dtype=int, device=device),
        wp.zeros(n, dtype=int, device=device),
        wp.array(lengths, dtype=wp.float64, device=device),
    )


def static_states(
    design: Design, lengths: np.ndarray, elements: int = 30, device: str = "cpu"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linear step-1 equilibria of the design's matrices for unstressed dropper lengths
    `lengths`, shape (nvariant, ndropper) [m]. Returns heights/slopes y1 (nvariant, ndof),
    dropper elongations e0 (nvariant, ndropper) (< 0: slack) and the active-set passes per
    variant (-1: did not settle)."""
    mesh = build_mesh(design.catenary, elements)
    lengths = np.atleast_2d(np.asarray(lengths, dtype=np.float64))
    nv, nd = lengths.shape
    if nd != len(mesh.dropper_nodes):
        raise ValueError(f"lengths has {nd} droppers per variant, the line has {len(mesh.dropper_nodes)}")
    design = with_own_droppers(design)
    grp = make_group(mesh, design.catenary, variant_data(design, make_variants(design, nd), 0), design.span_range()[0])
    y1, e0, _, passes = step1_rows(mesh, design.catenary, [grp], np.zeros(nv, dtype=int), lengths, device)
    return y1, e0, passes
