"""LU factors of the model's banded matrices (LAPACK gbtrf/gbtrs, partial pivoting), for the
host-side statics: the dofs are numbered node by node, so K, M and K with its droppers all
have half-bandwidth HALF_BANDWIDTH, and a band factor of the line's 11 000 dofs costs about a
million flops where a general sparse LU spends milliseconds ordering them."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lapack

from warpcat.errors import SolveError
from warpcat.fem.band import summed
from warpcat.fem.mesh import HALF_BANDWIDTH


class BandLU:
    """The LU factor of a square banded matrix (half-bandwidth at most `p`; None: the matrix's
    own, which a factor's and a solve's work grow with), equilibrated; `solve(b)` for one
    right-hand side (n,) or several (n, k)."""

    def __init__(self, A: sp.spmatrix, p: int | None = HALF_BANDWIDTH, what: str = "static solve"):
        C = A.tocoo()
        n = A.shape[0]
        own = int(np.max(np.abs(C.row - C.col))) if C.nnz else 0
        if p is None:
            p = max(own, 1)
        elif own > p:
            raise ValueError(f"matrix bandwidth {own} exceeds {p}")
        # equilibrated first, s A s with s = |diag A|^-1/2: a deflection's and a rotation's rows
        # differ by orders of magnitude, and a factor of the raw matrix loses digits to that
        d = np.abs(A.diagonal())
        self.s = np.where(d > 0, 1.0 / np.sqrt(np.where(d > 0, d, 1.0)), 1.0)
        # gbtrf's storage: A[i, j] at ab[2p + i - j, j], p more rows above for the pivots' fill
        ab = summed((3 * p + 1, n), 2 * p + C.row - C.col, C.col, self.s[C.row] * C.data * self.s[C.col])
        self.lu, self.piv, info = lapack.dgbtrf(ab, p, p, overwrite_ab=True)
        if info != 0:
            raise SolveError(f"{what}: the matrix is singular")
        self.p, self.what = p, what

    def solve(self, b: np.ndarray) -> np.ndarray:
        one = b.ndim == 1
        s = self.s[:, None]
        y, info = lapack.dgbtrs(self.lu, self.p, self.p, s * (b[:, None] if one else b), self.piv)
        x = s * y
        if info != 0 or not np.all(np.isfinite(x)):
            raise SolveError(f"{self.what}: the solution is not finite")
        return x[:, 0] if one else x
