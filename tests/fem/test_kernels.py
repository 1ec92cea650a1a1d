"""Warp element laws against the float64 NumPy matrices, the banded solver against SciPy,
and the unilateral laws (contact, dropper) on known cases."""

import numpy as np
import pytest
import warp as wp

from warpcat.design.variants import variant_data
from warpcat.device import init_warp
from warpcat.fem import assembly as asm
from warpcat.fem import laws
from warpcat.fem.band import to_band
from warpcat.kernels.common.banded import ldlt_factor, ldlt_solve_kernel
from warpcat.kernels.common.elements import (
    chain_apply,
    chain_diagonal,
    chain_upper,
    contact_force,
    dropper_is_taut,
    dropper_tension,
    dropper_tension_change,
    hermite,
    steady_arm_force,
)

init_warp()
f64 = wp.float64


@wp.kernel
def _shapes(h: wp.array(dtype=f64), xi: wp.array(dtype=f64), n: wp.array(dtype=wp.vec4d)):
    i = wp.tid()
    n[i] = hermite(xi[i], h[i])


def test_hermite_shapes_match_numpy():
    rng = np.random.default_rng(1)
    h = rng.uniform(0.1, 2.0, 16)
    xi = rng.uniform(0, 1, 16)
    n = wp.zeros(16, dtype=wp.vec4d)
    wp.launch(_shapes, dim=16, inputs=[wp.array(h, dtype=f64), wp.array(xi, dtype=f64), n])
    assert np.allclose(n.numpy(), [asm.hermite(x, hh) for x, hh in zip(xi, h)], rtol=1e-12, atol=1e-14)


def test_band_rows_reproduce_the_assembled_matrices():
    """The kernels apply M and K as band rows of the float64 assembly (warpcat.fem.assembly): a
    row-by-row product with them equals the sparse product, held dofs zeroed where asked."""
    from warpcat.design.presets import preset
    from warpcat.design.variants import make_variants
    from warpcat.fem.band import band_rows
    from warpcat.fem.mesh import build_mesh

    design = preset("en50318-2002")
    mesh = build_mesh(design.catenary, 4)
    vd = variant_data(design, make_variants(design, 90), 0)
    x = np.random.default_rng(3).normal(size=mesh.ndof)
    xp = np.concatenate([np.zeros(5), x, np.zeros(5)])
    for A, keep in ((asm.mass(mesh, design.catenary, vd, lumped=False), False), (asm.stiffness(mesh, vd), True)):
        rows = band_rows(mesh, A, keep_fixed=keep)
        prod = np.array([rows[i] @ xp[i : i + 11] for i in range(mesh.ndof)])
        want = A @ x
        if not keep:
            want[mesh.fixed_dofs] = 0.0
        assert np.allclose(prod, want, rtol=1e-13, atol=1e-9 * np.max(np.abs(want)))


def test_wire_rows_are_the_band_rows_nonzero_entries():
    """The explicit pass multiplies each row of K by the six dofs of its own wire at the three
    nodes around it: those entries equal the band rows' there, every other band entry of K is
    zero, and a matrix that couples the wires (K with the droppers) is refused."""
    from warpcat.design.presets import preset
    from warpcat.design.variants import make_variants
    from warpcat.fem.band import WIRE_ROW_ENTRIES, band_rows, wire_rows
    from warpcat.fem.mesh import CW, MW, build_mesh, dof

    design = preset("en50318-2002")
    mesh = build_mesh(design.catenary, 4)
    vd = variant_data(design, make_variants(design, 90), 0)
    K = asm.stiffness(mesh, vd)
    rows, full = wire_rows(mesh, K), band_rows(mesh, K, keep_fixed=True)
    for i in (dof(7, CW), dof(7, CW, True), dof(7, MW), dof(7, MW, True)):
        cols = list(WIRE_ROW_ENTRIES[i % 2])
        assert np.array_equal(rows[i], full[i, cols])
        assert np.all(np.delete(full[i], cols) == 0)
        wire = (i % 4) // 2
        assert {i - 5 + k for k in cols} == {dof(n, wire, r) for n in (6, 7, 8) for r in (False, True)}
    B = asm.dropper_incidence(mesh)
    with pytest.raises(ValueError, match="couples"):
        wire_rows(mesh, (K + B.T @ B).tocsr())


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
def _laws(k: f64, e0: wp.array(dtype=f64), s: wp.array(dtype=f64), dt: wp.array(dtype=f64), fc: wp.array(dtype=f64)):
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


@wp.kernel
def _point_laws(
    k: f64,
    e0: wp.array(dtype=f64),
    s: wp.array(dtype=f64),
    tension: wp.array(dtype=f64),
    taut: wp.array(dtype=int),
    change: wp.array(dtype=f64),
    arm: wp.array(dtype=f64),
    contact: wp.array(dtype=f64),
):
    i = wp.tid()
    contact[i] = contact_force(k, s[i])
    tension[i] = dropper_tension(k, e0[i])
    taut[i] = dropper_is_taut(e0[i])
    change[i] = dropper_tension_change(k, e0[i], s[i])
    arm[i] = steady_arm_force(k, s[i])


@wp.kernel
def _chain_rows(
    c: wp.array2d(dtype=f64),
    x: wp.array2d(dtype=f64),
    y: wp.array2d(dtype=f64),
    cx: f64,
    cy: f64,
    out: wp.array2d(dtype=f64),
    diag: wp.array2d(dtype=f64),
    upper: wp.array2d(dtype=f64),
    first: wp.array(dtype=int),
):
    """Row k of the chains of a train whose pantograph q has stages first[q] .. first[q + 1] - 1."""
    v, k = wp.tid()
    q = int(0)  # noqa: UP018  (a typed, mutable Warp local)
    while first[q + 1] <= k:
        q += 1
    k0 = first[q]
    k1 = first[q + 1]
    out[v, k] = chain_apply(c, v, x, cx, y, cy, v, k, k0, k1)
    diag[v, k] = chain_diagonal(c, v, k, k0)
    if k + 1 < k1:
        upper[v, k] = chain_upper(c, v, k)


def test_host_and_warp_point_laws_agree_on_random_inputs():
    """One definition per law, two transcriptions (NumPy for the host paths, Warp for the
    kernels): they must agree to round-off."""
    rng = np.random.default_rng(7)
    n = 64
    k = 1.0e5
    e0 = rng.normal(scale=2e-3, size=n)
    e0[:4] = [0.0, -0.0, 1e-300, -1e-300]
    s = rng.normal(scale=3e-3, size=n)
    outs = [
        wp.zeros(n, dtype=f64),
        wp.zeros(n, dtype=int),
        wp.zeros(n, dtype=f64),
        wp.zeros(n, dtype=f64),
        wp.zeros(n, dtype=f64),
    ]
    wp.launch(_point_laws, dim=n, inputs=[f64(k), wp.array(e0, dtype=f64), wp.array(s, dtype=f64), *outs])
    tension, taut, change, arm, contact = (o.numpy() for o in outs)
    assert np.array_equal(contact, [laws.contact_force(k, x) for x in s])
    assert np.array_equal(tension, laws.dropper_tension(k, e0))
    assert np.array_equal(taut.astype(bool), laws.dropper_is_taut(e0))
    assert np.allclose(change, laws.dropper_tension_change(k, e0, s), rtol=1e-15, atol=1e-12)
    assert np.array_equal(arm, laws.steady_arm_force(k, s))
    for split in ((1,), (2,), (3,), (5,), (2, 3), (3, 1, 2)):  # one pantograph's stages, or a train's
        first = np.concatenate([[0], np.cumsum(split)]).astype(np.int32)
        ns = int(first[-1])
        c = rng.uniform(0.0, 5e3, size=(8, ns))
        x, y = rng.normal(size=(8, ns)), rng.normal(size=(8, ns))
        cx, cy = 0.7, -1.3
        out, diag, upper = (wp.zeros((8, ns), dtype=f64) for _ in range(3))
        wp.launch(
            _chain_rows,
            dim=(8, ns),
            inputs=[
                wp.array(c, dtype=f64),
                wp.array(x, dtype=f64),
                wp.array(y, dtype=f64),
                f64(cx),
                f64(cy),
                out,
                diag,
                upper,
                wp.array(first, dtype=int),
            ],
        )
        inner = np.setdiff1d(np.arange(ns - 1), first[1:-1] - 1)  # links within a pantograph
        for v in range(8):
            A = laws.train_chain(c[v], first)
            assert np.allclose(out.numpy()[v], A @ (cx * x[v] + cy * y[v]), rtol=1e-13, atol=1e-9)
            assert np.allclose(diag.numpy()[v], np.diag(A), rtol=1e-15)
            assert np.allclose(upper.numpy()[v, inner], np.diag(A, 1)[inner], rtol=1e-15)
            assert np.all(np.diag(A, 1)[first[1:-1] - 1] == 0.0)  # no link between pantographs


def test_chain_matrix_is_the_series_chain():
    """Two stages: head-frame spring k1 and frame-roof spring k2 (docs/model.md §3 pantograph)."""
    k1, k2 = 4200.0, 50.0
    assert np.array_equal(laws.chain_matrix([k1, k2]), [[k1, -k1], [-k1, k1 + k2]])
