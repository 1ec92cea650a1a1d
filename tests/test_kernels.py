"""Warp element laws against the float64 NumPy matrices, the banded solver against SciPy,
and the unilateral laws (contact, dropper) on known cases."""

import numpy as np
import pytest
import warp as wp

from warpcat import assembly as asm
from warpcat.kernels.banded import ldlt_factor, ldlt_solve_kernel
from warpcat.kernels.elements import (beam_apply_mass, beam_apply_stiffness, contact_force,
                                      dropper_tension_change, hermite)
from warpcat.model import to_band
from warpcat.simulate import init_warp

init_warp()
f64 = wp.float64


@wp.kernel
def _apply(h: wp.array(dtype=f64), EI: f64, T: f64, rho: f64, u: wp.array(dtype=wp.vec4d),
           xi: wp.array(dtype=f64), ku: wp.array(dtype=wp.vec4d), mu: wp.array(dtype=wp.vec4d),
           n: wp.array(dtype=wp.vec4d)):
    i = wp.tid()
    ku[i] = beam_apply_stiffness(h[i], EI, T, u[i])
    mu[i] = beam_apply_mass(h[i], rho, u[i])
    n[i] = hermite(xi[i], h[i])


def test_beam_element_kernels_match_numpy():
    rng = np.random.default_rng(1)
    h = rng.uniform(0.1, 2.0, 16)
    u = rng.normal(size=(16, 4))
    xi = rng.uniform(0, 1, 16)
    out = [wp.zeros(16, dtype=wp.vec4d) for _ in range(3)]
    wp.launch(_apply, dim=16, inputs=[wp.array(h, dtype=f64), f64(195.0), f64(20000.0), f64(1.35),
                                      wp.array(u, dtype=wp.vec4d), wp.array(xi, dtype=f64), *out])
    ku, mu, n = (o.numpy() for o in out)
    K, M = asm.beam_stiffness(h, 195.0, 20000.0), asm.beam_mass(h, 1.35)
    assert np.allclose(ku, np.einsum("eij,ej->ei", K, u), rtol=1e-12, atol=1e-9)
    assert np.allclose(mu, np.einsum("eij,ej->ei", M, u), rtol=1e-12, atol=1e-12)
    assert np.allclose(n, [asm.hermite(x, hh) for x, hh in zip(xi, h)], rtol=1e-12, atol=1e-14)


def test_banded_ldlt_matches_scipy():
    import scipy.sparse as sp
    rng = np.random.default_rng(2)
    n, p = 40, 5
    A = np.zeros((n, n))
    for k in range(1, p + 1):
        d = rng.normal(size=n - k)
        A += np.diag(d, k) + np.diag(d, -k)
    A += np.diag(np.abs(A).sum(1) + 1.0)
    b = rng.normal(size=(3, n))
    band = wp.array(to_band(sp.csr_matrix(A), p)[None, ...], dtype=f64)
    wp.launch(ldlt_factor, dim=1, inputs=[band])
    x = wp.array(b, dtype=f64)
    wp.launch(ldlt_solve_kernel, dim=3, inputs=[band, x])
    assert np.allclose(x.numpy(), np.linalg.solve(A, b.T).T, rtol=1e-12, atol=1e-13)


@wp.kernel
def _laws(k: f64, e0: wp.array(dtype=f64), s: wp.array(dtype=f64), dt: wp.array(dtype=f64),
          fc: wp.array(dtype=f64)):
    i = wp.tid()
    dt[i] = dropper_tension_change(k, e0[i], s[i])
    fc[i] = contact_force(k, s[i])


def test_dropper_and_contact_laws():
    k = 1.0e5
    e0 = np.array([1e-3, 1e-3, 1e-3, -2e-3, -2e-3, 0.0])
    s = np.array([5e-4, -1e-3, -5e-3, 1e-3, 3e-3, -1e-9])
    dt, fc = wp.zeros(6, dtype=f64), wp.zeros(6, dtype=f64)
    wp.launch(_laws, dim=6, inputs=[f64(k), wp.array(e0, dtype=f64), wp.array(s, dtype=f64), dt, fc])
    total = k * np.maximum(e0, 0) + dt.numpy()
    # taut: linear; compressed: exactly zero force (not a small one); slack at rest: taut after the gap
    assert total[0] == pytest.approx(k * 1.5e-3)
    assert total[1] == 0.0 and total[2] == 0.0
    assert total[3] == 0.0 and total[4] == pytest.approx(k * 1e-3)
    assert total[5] == 0.0
    assert np.array_equal(fc.numpy(), k * np.maximum(s, 0.0))
