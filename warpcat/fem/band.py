"""Banded storage of the assembled matrices, as the kernels read them.

The dofs are numbered node by node (CW w, CW θ, MW w, MW θ), so every matrix of the model
has half-bandwidth HALF_BANDWIDTH. The kernels take either the lower band (LDLᵀ factors) or
full band rows; the explicit pass and the Newmark right-hand side take only the six entries
of a row that act on the row's own wire (wire_rows).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from warpcat.fem.mesh import HALF_BANDWIDTH, Mesh


def summed(shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Zeros of `shape` with `values` added at (rows, cols), duplicates summed in their order:
    what np.add.at gives, bit for bit, by one bincount (np.add.at on two indices is an order of
    magnitude slower)."""
    flat = np.ravel_multi_index((rows, cols), shape)
    return np.bincount(flat, weights=values, minlength=shape[0] * shape[1]).reshape(shape)


def hold_fixed(mesh: Mesh, A: sp.spmatrix) -> sp.csr_matrix:
    """A with the fixed dofs' rows and columns replaced by the identity (their entries zeroed in
    place of a product with a diagonal of ones and zeros: the same values)."""
    held = np.zeros(mesh.ndof, dtype=bool)
    held[mesh.fixed_dofs] = True
    C = sp.csr_matrix(A, copy=True)
    C.sum_duplicates()
    rows = np.repeat(np.arange(C.shape[0]), np.diff(C.indptr))
    C.data[held[rows] | held[C.indices]] = 0.0
    diagonal = held[rows] & (C.indices == rows)
    C.data[diagonal] = 1.0
    if np.count_nonzero(diagonal) == np.count_nonzero(held):
        return C
    missing = held & ~np.isin(np.arange(C.shape[0]), rows[diagonal])
    return (C + sp.diags(missing.astype(np.float64))).tocsr()


def to_band(A: sp.csr_matrix, p: int = HALF_BANDWIDTH) -> np.ndarray:
    """Lower band of a symmetric matrix: band[i, j] = A[i, i - j], shape (n, p + 1)."""
    n = A.shape[0]
    C = A.tocoo()
    low = C.row >= C.col
    off = C.row[low] - C.col[low]
    if off.size and off.max() > p:
        raise ValueError(f"matrix bandwidth {off.max()} exceeds {p}")
    return summed((n, p + 1), C.row[low], off, C.data[low])


def band_rows(mesh: Mesh, A: sp.spmatrix, p: int = HALF_BANDWIDTH, keep_fixed: bool = False) -> np.ndarray:
    """Rows of a banded matrix: out[i, k] = A[i, i - p + k], zero outside the matrix and (unless
    keep_fixed) on the rows of the held dofs (their right-hand side is zero), shape (ndof, 2 p + 1)."""
    C = A.tocoo()
    off = C.col - C.row + p
    if np.any(np.abs(C.col - C.row) > p):
        raise ValueError(f"matrix bandwidth exceeds {p}")
    out = summed((A.shape[0], 2 * p + 1), C.row, off, C.data)
    if not keep_fixed:
        out[mesh.fixed_dofs] = 0.0
    return out


WIRE_ROW_ENTRIES = ((1, 2, 5, 6, 9, 10), (0, 1, 4, 5, 8, 9))
"""Band entries (of band_rows, p = 5) of a deflection row and of a rotation row that act on the
same wire's deflection and rotation at the nodes before, at and after the row's node."""


def wire_rows(mesh: Mesh, A: sp.spmatrix, keep_fixed: bool = True) -> np.ndarray:
    """The six band entries of each row of a matrix that couples each wire to itself only
    (M, or K of the beams and steady arm, not the droppers), in the order of WIRE_ROW_ENTRIES,
    zero on the held dofs' rows unless keep_fixed, shape (ndof, 6). Raises ValueError when
    another band entry is nonzero."""
    full = band_rows(mesh, A, keep_fixed=keep_fixed)
    out = np.empty((full.shape[0], 6))
    for r, cols in enumerate(WIRE_ROW_ENTRIES):
        rows = slice(r, None, 2)  # deflection rows are even, rotation rows odd (dof order)
        rest = np.delete(full[rows], cols, axis=1)
        if np.any(rest != 0):
            raise ValueError("the matrix couples a wire's row to dofs other than its own wire's neighbours")
        out[rows] = full[rows][:, cols]
    return out


def row_table(rows: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Band rows of several groups as a table of each group's distinct rows and an index:
    rows[g][i] == table[g, index[g, i]] bitwise. A uniform mesh repeats the same few hundred
    rows (one per element length, wire and dropper-clamp combination), so the passes stream a
    4-byte index per row instead of 11 float64 entries; shapes (ngroup, max distinct, width)
    and (ngroup, ndof)."""
    seen: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}  # equal groups' rows (e.g. the same M) once
    for r in rows:
        if r.tobytes() not in seen:
            seen[r.tobytes()] = np.unique(r, axis=0, return_inverse=True)
    uniq = [seen[r.tobytes()] for r in rows]
    table = np.zeros((len(rows), max(u.shape[0] for u, _ in uniq), rows[0].shape[1]))
    for g, (u, _) in enumerate(uniq):
        table[g, : u.shape[0]] = u
    return table, np.stack([inv.reshape(-1) for _, inv in uniq]).astype(np.int32)
