"""Sobol indices from a sparse polynomial chaos expansion: `sampling = "pce"`.

The campaign's [[vary]] inputs are drawn on one scrambled Sobol' sequence (space-filling, as
`sampling = "sobol"`). Each output y is expanded on polynomials orthonormal under the inputs'
distributions, y ~ sum_a c_a Psi_a(x): Legendre in (2u - 1) for a uniform input, probabilists'
Hermite in the standard score for a normal one, products over the inputs with total degree at
most p (and at most 3 inputs a term, 2 beyond FEW inputs), p chosen among DEGREES
(degree-adaptive). The terms are chosen by least-angle regression (scikit-learn's Lars, its path
cross-validated by LassoLarsCV), then refitted by least squares on the chosen terms (the
LARS-OLS hybrid of Blatman and Sudret 2011).

Two errors are stated, both mean squares over the variance of y. The leave-one-out error of the
least-squares refit comes from its hat matrix, e_i = r_i / (1 - h_ii), without refitting; its
terms were chosen from all the runs, so it is optimistic where many candidates could fit the
runs by chance (on the 93-input tolerance study 0.17, where the folds below found 0.46). The
cross-validated error is that of the LARS path over 5 folds, each fold choosing its own terms:
the error on runs the fit has not seen. The degree is the one with the smallest cross-validated
error, and a ranking counts as resolved (`resolved`) only where that error is at most
RESOLVED_ERROR and the intervals of the TOP largest total indices are at most HALF_WIDTH either
side.

Because the basis is orthonormal, the output's variance is the sum of c_a^2 over a != 0, and
a group's first-order index is the share of the terms that hold its inputs only, its total
index the share of the terms that hold any of them (Sudret 2008). The intervals are percentiles
over bootstrap resamples of the design's rows, each refitted on the chosen terms (so they leave
out the uncertainty of the choice itself).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import hermite_e, legendre
from scipy import stats
from sklearn.linear_model import LassoLarsCV

DEGREES = tuple(range(1, 13))
"""The total degrees tried (degree-adaptive: the one with the smallest leave-one-out error)."""
MAX_CANDIDATES = 15_000
"""Most candidate terms a degree may bring; higher degrees are not tried past it."""
INTERACTION = 3
"""Most inputs a term may hold (2 where the inputs are more than FEW)."""
FEW = 10
BOOTSTRAP = 500
LEVEL = 0.95
RESOLVED_ERROR = 0.1
"""The largest cross-validated error of an expansion whose indices rank the inputs: beyond it a
tenth of the statistic's variance is not in the expansion, and whatever the expansion cannot
fit it spreads over spurious terms."""
HALF_WIDTH = 0.05
TOP = 3
"""A ranking resolves when the intervals of its TOP largest total indices are at most
HALF_WIDTH either side."""


@dataclass(frozen=True)
class Variable:
    """One input dimension as the expansion sees it."""

    kind: str
    """'uniform' (Legendre) or 'normal' (Hermite)."""
    loc: float
    scale: float
    """uniform: low and width; normal: mean and standard deviation."""


def variable(dist) -> Variable:
    """The Variable of a frozen scipy.stats uniform or normal distribution (ValueError otherwise)."""
    name = dist.dist.name
    if name == "uniform":
        low, high = dist.support()
        return Variable("uniform", float(low), float(high - low))
    if name == "norm":
        return Variable("normal", float(dist.mean()), float(dist.std()))
    raise ValueError(f"a polynomial chaos expansion takes uniform or normal inputs, not {name}")


def _standard(x: np.ndarray, v: Variable) -> np.ndarray:
    return 2.0 * (x - v.loc) / v.scale - 1.0 if v.kind == "uniform" else (x - v.loc) / v.scale


def _univariate(z: np.ndarray, kind: str, degree: int) -> np.ndarray:
    """Orthonormal polynomials of degree 0..degree at z, shape (len(z), degree + 1)."""
    out = np.empty((len(z), degree + 1))
    for n in range(degree + 1):
        c = np.zeros(n + 1)
        c[n] = 1.0
        if kind == "uniform":
            out[:, n] = legendre.legval(z, c) * math.sqrt(2 * n + 1)
        else:
            out[:, n] = hermite_e.hermeval(z, c) / math.sqrt(math.factorial(n))
    return out


def multi_indices(dim: int, degree: int, interaction: int = INTERACTION) -> np.ndarray:
    """Every multi-index of total degree 1..degree with at most `interaction` nonzero entries,
    shape (nterm, dim) (the constant term left out)."""
    rows = []
    for k in range(1, min(interaction, dim) + 1):
        for support in itertools.combinations(range(dim), k):
            for degs in itertools.product(range(1, degree + 1), repeat=k):
                if sum(degs) <= degree:
                    a = np.zeros(dim, dtype=np.int16)
                    a[list(support)] = degs
                    rows.append(a)
    return np.array(rows, dtype=np.int16).reshape(-1, dim)


def design_matrix(x: np.ndarray, variables: list[Variable], alphas: np.ndarray) -> np.ndarray:
    """Psi_a(x_i) for every row of x (n, dim) and term a, shape (n, nterm)."""
    degree = int(alphas.max()) if alphas.size else 0
    uni = [_univariate(_standard(x[:, j], v), v.kind, degree) for j, v in enumerate(variables)]
    psi = np.ones((x.shape[0], len(alphas)))
    for j in range(x.shape[1]):
        deg = alphas[:, j]
        used = deg > 0
        if used.any():
            psi[:, used] *= uni[j][:, deg[used]]
    return psi


@dataclass
class Expansion:
    alphas: np.ndarray
    """The chosen terms' multi-indices, shape (nterm, dim)."""
    coefficients: np.ndarray
    """c_0 (the mean) then one per chosen term."""
    loo_error: float
    """Leave-one-out mean square error over the variance of y."""
    candidates: int
    """Terms LARS chose from."""
    degree: int = 0
    """The total degree of the candidates."""
    cv_error: float = math.nan
    """The K-fold cross-validated mean square error over the variance of y, each fold choosing its
    own terms (LassoLarsCV's path, at the chosen penalty): the error on runs the fit has not seen."""

    @property
    def variance(self) -> float:
        return float(np.sum(self.coefficients[1:] ** 2))


def _ols(psi: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """Least squares with a constant column, and the leave-one-out relative error."""
    a = np.column_stack([np.ones(len(y)), psi])
    q, r = np.linalg.qr(a)
    c = np.linalg.solve(r, q.T @ y)
    h = np.sum(q**2, axis=1)
    res = y - a @ c
    loo = res / np.maximum(1.0 - h, 1e-12)
    return c, float(np.mean(loo**2) / np.var(y)) if np.var(y) > 0 else 0.0


def interaction_order(dim: int, interaction: int | None = None) -> int:
    """Most inputs a term may hold: `interaction`, else INTERACTION (2 beyond FEW inputs), at most dim."""
    return min(dim, interaction or (INTERACTION if dim <= FEW else 2))


def candidates(dim: int, degree: int, interaction: int | None = None) -> int:
    """How many terms of total degree 1..degree with at most `interaction` inputs there are."""
    k_max = interaction_order(dim, interaction)
    return sum(math.comb(dim, k) * math.comb(degree, k) for k in range(1, k_max + 1))


def fit(x: np.ndarray, y: np.ndarray, variables: list[Variable], degrees=DEGREES, interaction=None) -> Expansion:
    """The sparse expansion of y (n,) over inputs x (n, dim) at the degree of `degrees` with the
    smallest cross-validated error (a degree past MAX_CANDIDATES terms is not tried; the search
    stops once the error has risen at two degrees in a row)."""
    dim = x.shape[1]
    inter = interaction_order(dim, interaction)
    best, worse = None, 0
    for degree in degrees:
        if best is not None and candidates(dim, degree, inter) > MAX_CANDIDATES:
            break
        e = fit_degree(x, y, variables, degree, inter)
        if best is None or e.cv_error < best.cv_error:
            best, worse = e, 0
        else:
            worse += 1
            if worse == 2:
                break
    return best


def fit_degree(x: np.ndarray, y: np.ndarray, variables: list[Variable], degree: int, interaction: int) -> Expansion:
    """The sparse expansion of y over terms of total degree <= degree."""
    alphas = multi_indices(x.shape[1], degree, interaction)
    psi = design_matrix(x, variables, alphas)
    lars = LassoLarsCV(fit_intercept=True, cv=5, max_n_alphas=1000).fit(psi, y)
    chosen = np.flatnonzero(lars.coef_ != 0.0)
    if len(chosen) >= len(y) - 1:  # keep the least-squares refit determined
        chosen = chosen[np.argsort(-np.abs(lars.coef_[chosen]))[: len(y) // 2]]
    c, loo = _ols(psi[:, chosen], y)
    cv = float(np.min(lars.mse_path_.mean(axis=1)) / np.var(y)) if np.var(y) > 0 else 0.0
    return Expansion(alphas[chosen], c, loo, len(alphas), degree, cv)


def sobol_indices(e: Expansion, groups: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(first order, total) of each group of input columns from the coefficients."""
    var = e.variance
    active = e.alphas > 0
    first, total = np.zeros(len(groups)), np.zeros(len(groups))
    if var == 0.0:
        return first, total
    c2 = e.coefficients[1:] ** 2
    for g, cols in enumerate(groups):
        inside = np.zeros(active.shape[1], dtype=bool)
        inside[cols] = True
        touches = active[:, inside].any(axis=1)
        only = touches & ~active[:, ~inside].any(axis=1)
        first[g], total[g] = c2[only].sum() / var, c2[touches].sum() / var
    return first, total


def indices(
    x: np.ndarray,
    y: np.ndarray,
    variables: list[Variable],
    groups: list[np.ndarray],
    *,
    degrees=DEGREES,
    interaction: int | None = None,
    bootstrap: int = BOOTSTRAP,
    seed: int = 0,
) -> dict | None:
    """First-order and total indices of each group with LEVEL bootstrap intervals, the
    leave-one-out error and the expansion's size; None where y is not finite somewhere."""
    y = np.asarray(y, dtype=float)
    if not np.all(np.isfinite(y)) or len(y) < 10:
        return None
    e = fit(x, y, variables, degrees, interaction)
    first, total = sobol_indices(e, groups)
    psi = design_matrix(x, variables, e.alphas)
    rng = np.random.default_rng(seed)
    bf, bt = np.empty((bootstrap, len(groups))), np.empty((bootstrap, len(groups)))
    for b in range(bootstrap):
        k = rng.integers(0, len(y), len(y))
        c, _ = _ols(psi[k], y[k])
        bf[b], bt[b] = sobol_indices(Expansion(e.alphas, c, 0.0, e.candidates), groups)
    lo, hi = 100 * (1 - LEVEL) / 2, 100 * (1 + LEVEL) / 2
    return {
        "first": first.tolist(),
        "total": total.tolist(),
        "first_ci": np.percentile(bf, [lo, hi], axis=0).T.tolist(),
        "total_ci": np.percentile(bt, [lo, hi], axis=0).T.tolist(),
        "loo_error": e.loo_error,
        "cv_error": e.cv_error,
        "resolved": resolved(e.cv_error, total, np.percentile(bt, [lo, hi], axis=0).T),
        "terms": int(len(e.alphas)),
        "candidates": int(e.candidates),
        "degree": int(e.degree),
        "mean": float(e.coefficients[0]),
        "std": math.sqrt(e.variance),
    }


def top_half_width(total, total_ci, top: int = TOP) -> float:
    """The widest half-width of the intervals of the `top` largest total indices."""
    k = np.argsort(-np.asarray(total))[:top]
    return float(np.max((np.asarray(total_ci)[k, 1] - np.asarray(total_ci)[k, 0]) / 2.0))


def resolved(cv_error: float, total: np.ndarray, total_ci: np.ndarray, top: int = TOP) -> bool:
    """Whether the expansion ranks the inputs: its cross-validated error at most RESOLVED_ERROR and
    the intervals of its `top` largest total indices at most HALF_WIDTH either side."""
    return bool(cv_error <= RESOLVED_ERROR and top_half_width(total, total_ci, top) <= HALF_WIDTH)


def ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    """The Ishigami function of x (n, 3) in [-pi, pi]^3."""
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a: float = 7.0, b: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """The Ishigami function's exact (first order, total) indices."""
    v1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * math.pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


UNIFORM_PI = stats.uniform(loc=-math.pi, scale=2 * math.pi)
