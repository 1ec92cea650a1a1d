"""The band LU of the host statics against a general sparse LU, and its refusals."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from warpcat.design.presets import preset
from warpcat.design.variants import make_variants, variant_data
from warpcat.errors import SolveError
from warpcat.fem import assembly as asm
from warpcat.fem.band import hold_fixed, summed
from warpcat.fem.band_lu import BandLU
from warpcat.fem.mesh import build_mesh


def _stiffness_with_droppers():
    d = preset("en50318-2002")
    mesh = build_mesh(d.catenary, 10)
    vd = variant_data(d, make_variants(d, len(mesh.dropper_nodes)), 0)
    K = asm.stiffness(mesh, vd)
    B = asm.dropper_incidence(mesh)
    A = (K + B.T @ sp.diags(np.broadcast_to(vd.k_d, B.shape[0])) @ B).tocsr()
    keep = np.ones(mesh.ndof, bool)
    keep[mesh.fixed_dofs] = False
    free = np.flatnonzero(keep)
    return A[free][:, free]


def test_band_lu_matches_sparse_lu_on_the_catenary():
    A = _stiffness_with_droppers()
    rng = np.random.default_rng(1)
    b = rng.standard_normal((A.shape[0], 3))
    x = BandLU(A).solve(b)
    ref = spla.splu(A.tocsc()).solve(b)
    assert np.max(np.abs(x - ref)) <= 1e-10 * np.max(np.abs(ref))
    assert np.max(np.abs(A @ x - b)) <= 1e-6 * np.max(np.abs(b))
    one = BandLU(A).solve(b[:, 0])
    assert one.shape == (A.shape[0],)
    assert np.array_equal(one, x[:, 0])


def test_band_lu_pivots():
    """A zero on the diagonal needs the row exchange that partial pivoting makes."""
    A = sp.csr_matrix(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 2.0]]))
    b = np.array([1.0, 2.0, 3.0])
    assert np.allclose(A @ BandLU(A, p=1).solve(b), b, rtol=0, atol=1e-14)


def test_band_lu_refuses_singular_and_wide():
    with pytest.raises(SolveError, match="singular"):
        BandLU(sp.csr_matrix(np.array([[1.0, 1.0], [1.0, 1.0]])), p=1)
    with pytest.raises(ValueError, match="bandwidth 2 exceeds 1"):
        BandLU(sp.csr_matrix(np.eye(3) + np.eye(3, k=2)), p=1)


def test_hold_fixed_and_summed_are_the_products_and_sums_they_replace():
    """hold_fixed zeroes the held rows and columns in place and sets their diagonal: the values
    of D A D + (I - D), D the diagonal of ones and zeros, also where a held dof has no diagonal
    entry; summed adds duplicates as np.add.at does, bit for bit."""
    d = preset("en50318-2002")
    mesh = build_mesh(d.catenary, 4)
    vd = variant_data(d, make_variants(d, len(mesh.dropper_nodes)), 0)
    K = asm.stiffness(mesh, vd)
    held = mesh.fixed_dofs
    keep = np.ones(mesh.ndof)
    keep[held] = 0.0
    D = sp.diags(keep)
    lacking = K - sp.diags(K.diagonal() * np.isin(np.arange(mesh.ndof), held[:2]))
    for A in (K, lacking):
        A = sp.csr_matrix(A)
        A.eliminate_zeros()  # in the second, the first two held dofs lack a diagonal entry
        assert np.array_equal(hold_fixed(mesh, A).toarray(), (D @ A @ D + sp.diags(1.0 - keep)).toarray())
    assert sp.csr_matrix(lacking).diagonal()[held[:2]].tolist() == [0.0, 0.0]
    rng = np.random.default_rng(3)
    rows, cols = rng.integers(0, 5, 40), rng.integers(0, 4, 40)
    values = rng.standard_normal(40)
    ref = np.zeros((5, 4))
    np.add.at(ref, (rows, cols), values)
    assert np.array_equal(summed((5, 4), rows, cols, values), ref)
