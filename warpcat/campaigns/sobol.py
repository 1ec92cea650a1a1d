"""Variance-based (Sobol) sensitivity indices of a campaign's inputs: `sampling = "saltelli"`.

Plan (Saltelli): two matrices A and B of n points each in the unit cube of every [[vary]]
dimension, from one scrambled Sobol sequence of twice that dimension (seeded); for each group g
of inputs the matrix AB_g, A with g's columns taken from B. The variants of a grid point are
A, B, AB_1 .. AB_G in that order, n each, so a campaign of G groups runs n (G + 2) variants a
grid point; each row's uniforms go through the inputs' inverse CDFs as every draw does.

A group is one [[vary]] input, or part of a per-dropper input: `group = "all"` (every dropper
one group, the default), "span" (the droppers of each span) or "position" (the same dropper
position in every span). scipy.stats.sobol_indices cannot group inputs, so the estimators are
written here; with one input a group they are scipy's 'saltelli_2010' (a test compares them):

- first order S_g = mean(f_B (f_ABg - f_A)) / V (Saltelli et al. 2010),
- total ST_g = mean((f_A - f_ABg)^2) / (2 V) (Jansen 1999),

V the variance of f over A and B together, f centred on their mean first. Confidence
intervals: percentiles of the estimates over bootstrap resamples of the n rows (the same rows
of A, B and every AB_g).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

GROUPINGS = ("all", "span", "position")
"""How a per-dropper input is grouped."""
BOOTSTRAP = 1000
"""Bootstrap resamples of the confidence intervals."""
LEVEL = 0.95
"""Confidence level of the intervals."""


@dataclass(frozen=True)
class InputGroup:
    name: str
    """How the report names it."""
    input: int
    """Index of its [[vary]] input."""
    columns: tuple[int, ...]
    """Its columns of that input (0 for a scalar input; the droppers of a per-dropper one)."""


def groups(vary, dropper_span: np.ndarray | None) -> list[InputGroup]:
    """The groups of a campaign's [[vary]] inputs (each Input with .path, .per, .group);
    `dropper_span`: the span of each dropper of the line."""
    out = []
    for i, inp in enumerate(vary):
        if inp.per != "dropper":
            out.append(InputGroup(inp.path, i, (0,)))
            continue
        nd = len(dropper_span)
        how = inp.group or "all"
        if how == "all":
            out.append(InputGroup(f"{inp.path} (every dropper)", i, tuple(range(nd))))
        elif how == "span":
            for s in np.unique(dropper_span):
                cols = tuple(int(j) for j in np.flatnonzero(dropper_span == s))
                out.append(InputGroup(f"{inp.path}, span {s + 1}", i, cols))
        else:
            first = np.concatenate([[0], np.flatnonzero(np.diff(dropper_span)) + 1])
            position = np.arange(nd) - first[dropper_span]
            for p in np.unique(position):
                cols = tuple(int(j) for j in np.flatnonzero(position == p))
                out.append(InputGroup(f"{inp.path}, dropper {p + 1} of every span", i, cols))
    return out


def plan(seed: int, n: int, dims: list[int], grouped: list[InputGroup]) -> list[np.ndarray]:
    """Uniforms of each input, shape (n (G + 2), dims[i]): the rows of A, B, AB_1 .. AB_G."""
    total = sum(dims)
    points = qmc.Sobol(d=2 * total, scramble=True, rng=np.random.default_rng(seed)).random(n)
    A, B = points[:, :total], points[:, total:]
    offset = np.concatenate([[0], np.cumsum(dims)])
    rows = [A, B]
    for g in grouped:
        ab = A.copy()
        cols = offset[g.input] + np.asarray(g.columns)
        ab[:, cols] = B[:, cols]
        rows.append(ab)
    u = np.concatenate(rows)
    tiny = np.finfo(float).eps  # a quantile of exactly 0 or 1 would map to an infinite draw
    u = np.clip(u, tiny, 1.0 - tiny)
    return [u[:, offset[i] : offset[i + 1]] for i in range(len(dims))]


def _estimates(fa: np.ndarray, fb: np.ndarray, fab: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first order, total) of each group from f_A, f_B (n,) and f_AB (G, n), the outputs first
    centred on the mean over A and B (as scipy does: it lowers the first-order estimate's scatter)."""
    mean = np.mean(np.concatenate([fa, fb]))
    fa, fb, fab = fa - mean, fb - mean, fab - mean
    var = np.var(np.concatenate([fa, fb]))
    first = np.mean(fb * (fab - fa), axis=-1) / var
    total = 0.5 * np.mean((fa - fab) ** 2, axis=-1) / var
    return first, total


def indices(y: np.ndarray, n: int, ngroup: int, seed: int = 0, bootstrap: int = BOOTSTRAP) -> dict:
    """First-order and total indices of each group from one output y over a grid point's
    n (G + 2) variants (the plan's order), with LEVEL bootstrap confidence intervals; None
    where y is not finite somewhere (a variant flagged)."""
    y = np.asarray(y, dtype=float)
    if y.shape != (n * (ngroup + 2),) or not np.all(np.isfinite(y)):
        return None
    fa, fb, fab = y[:n], y[n : 2 * n], y[2 * n :].reshape(ngroup, n)
    first, total = _estimates(fa, fb, fab)
    rng = np.random.default_rng(seed)
    boot_f, boot_t = np.empty((bootstrap, ngroup)), np.empty((bootstrap, ngroup))
    for b in range(bootstrap):
        k = rng.integers(0, n, n)
        boot_f[b], boot_t[b] = _estimates(fa[k], fb[k], fab[:, k])
    lo, hi = 100 * (1 - LEVEL) / 2, 100 * (1 + LEVEL) / 2
    return {
        "first": first.tolist(),
        "total": total.tolist(),
        "first_ci": np.percentile(boot_f, [lo, hi], axis=0).T.tolist(),
        "total_ci": np.percentile(boot_t, [lo, hi], axis=0).T.tolist(),
    }
