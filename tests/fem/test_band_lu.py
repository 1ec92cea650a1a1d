"""The band LU of the host statics against a general sparse LU, and its refusals."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from warpcat.design.presets import preset
from warpcat.design.variants import make_variants, variant_data
from warpcat.errors import SolveError
from warpcat.fem import assembly as asm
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
