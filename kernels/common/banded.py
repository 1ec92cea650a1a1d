"""Banded LDL^T factorisation and solve of symmetric positive definite matrices, one
matrix per thread. Storage: band[i, j] = A[i, i - j] for j = 0..p (lower band); after
factoring, band[i, 0] = D[i] and band[i, j] = L[i, i - j]."""

import warp as wp

f64 = wp.float64


@wp.func
def ldlt_factor_one(band: wp.array3d(dtype=f64), b: int):
    """Factor band[b] in place."""
    n = band.shape[1]
    p = band.shape[2] - 1
    for i in range(n):
        jmin = wp.max(0, i - p)
        for j in range(jmin, i):
            acc = band[b, i, i - j]
            for k in range(wp.max(jmin, j - p), j):
                acc = acc - band[b, i, i - k] * band[b, j, j - k] * band[b, k, 0]
            band[b, i, i - j] = acc / band[b, j, 0]
        d = band[b, i, 0]
        for k in range(jmin, i):
            lik = band[b, i, i - k]
            d = d - lik * lik * band[b, k, 0]
        band[b, i, 0] = d


@wp.kernel
def ldlt_factor(band: wp.array3d(dtype=f64)):
    """Factor band[tid] in place."""
    ldlt_factor_one(band, wp.tid())


@wp.func
def ldlt_solve(band: wp.array3d(dtype=f64), b: int, x: wp.array2d(dtype=f64), v: int):
    """Solve L D L^T z = x[v] in place with the factor band[b]."""
    n = band.shape[1]
    p = band.shape[2] - 1
    for i in range(n):
        acc = x[v, i]
        for k in range(wp.max(0, i - p), i):
            acc = acc - band[b, i, i - k] * x[v, k]
        x[v, i] = acc
    for i in range(n):
        x[v, i] = x[v, i] / band[b, i, 0]
    for ii in range(n):
        i = n - 1 - ii
        acc = x[v, i]
        for k in range(i + 1, wp.min(n, i + p + 1)):
            acc = acc - band[b, k, k - i] * x[v, k]
        x[v, i] = acc


@wp.kernel
def ldlt_solve_kernel(band: wp.array3d(dtype=f64), x: wp.array2d(dtype=f64)):
    """Solve for every row of x with factor band[tid % nfactor] (for tests)."""
    v = wp.tid()
    ldlt_solve(band, v % band.shape[0], x, v)


@wp.func
def band_entry(factor: wp.array3d(dtype=f64), g: int, r: int, j: int) -> f64:
    """factor[g, r, j], with identity rows (1/D = 1, L = 0) before and after the matrix."""
    if r < 0 or r >= factor.shape[1]:
        if j == 0:
            return f64(1.0)
        return f64(0.0)
    return factor[g, r, j]


@wp.kernel
def windowed_responses(factor: wp.array3d(dtype=f64), base: wp.array(dtype=int), load: int, y: wp.array3d(dtype=f64)):
    """The response A^-1 q of a load q = e_load - e_(load + 2) (a dropper: its CW deflection
    minus its MW deflection) on a window of rows, one (factor g, window w) a thread:
    y[g, w, k] for rows base[w] + k of factor[g] (1/D in column 0, L below), rows outside the
    matrix taken as identity rows. The forward pass starts at the load, the rows before it
    being zero; the operations are those of a row-by-row NumPy solve, in order."""
    g, w = wp.tid()
    n = y.shape[2]
    p = factor.shape[2] - 1
    r0 = base[w]
    for k in range(n):
        y[g, w, k] = f64(0.0)
    y[g, w, load] = f64(1.0)
    y[g, w, load + 2] = f64(-1.0)
    for k in range(load + 1, n):
        acc = y[g, w, k]
        for j in range(1, wp.min(p, k) + 1):
            acc = acc - band_entry(factor, g, r0 + k, j) * y[g, w, k - j]
        y[g, w, k] = acc
    for k in range(n):
        y[g, w, k] = y[g, w, k] * band_entry(factor, g, r0 + k, 0)
    for kk in range(n - 1):
        k = n - 2 - kk
        acc = y[g, w, k]
        for j in range(1, wp.min(p, n - 1 - k) + 1):
            acc = acc - band_entry(factor, g, r0 + k + j, j) * y[g, w, k + j]
        y[g, w, k] = acc
