"""The plain-C Newmark step of warpcat.studies.ceiling against NumPy/SciPy, and its measurement."""

import math
import os
import shutil

import numpy as np
import pytest
import scipy.sparse.linalg as spla

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not found")


def numpy_step(ps, u, v, a):
    """One linear Newmark step of one variant in float64: rhs = M (a0 u + a2 v + a) + C (a1 u + v),
    C = alpha M + beta K, zero on fixed dofs; A w = rhs; average-acceleration update."""
    from warpcat.fem import assembly as asm

    mesh, vd, co, dt = ps.mesh, ps.vd, ps.coeffs, ps.dt
    M = asm.mass(mesh, ps.design.catenary, vd, lumped=False)
    K = asm.stiffness(mesh, vd)
    rhs = M @ (co["cm_u"] * u + co["cm_v"] * v + a) + K @ (co["ck_u"] * u + co["ck_v"] * v)
    rhs[mesh.fixed_dofs] = 0.0
    w = spla.spsolve(ps.A.tocsc(), rhs)
    return w, co["a1"] * (w - u) - v, co["a0"] * (w - u - dt * v) - a


def rel(x, ref):
    return float(np.max(np.abs(x - ref)) / np.max(np.abs(ref)))


@pytest.mark.parametrize("damping", [(0.0, 0.0), (0.3, 2e-4)], ids=["undamped", "rayleigh"])
@pytest.mark.parametrize("lanes", [1, 8])
def test_step_matches_numpy(lanes, damping):
    from warpcat.studies import ceiling

    ps = ceiling.build_system(elements=4, alpha=damping[0], beta=damping[1])
    assert ps.stiff == (damping[1] != 0.0)
    u, v, a = ceiling.random_state(ps, lanes, npack=2, seed=lanes)
    u0, v0, a0 = u.copy(), v.copy(), a.copy()
    ceiling.run(ps, u, v, a, 1, local=False)
    for p in range(2):
        for l in range(lanes):
            w, vn, an = numpy_step(ps, u0[p, :, l], v0[p, :, l], a0[p, :, l])
            assert rel(u[p, :, l], w) < 1e-12
            # v and a come from w - u, a small difference: a rounding of w of eps |w| shows up
            # as a1 eps |w| in v and a0 eps |w| in a, so measure them on that scale
            co, wmax = ps.coeffs, np.max(np.abs(w))
            assert np.max(np.abs(v[p, :, l] - vn)) < 1e-12 * co["a1"] * wmax
            assert np.max(np.abs(a[p, :, l] - an)) < 1e-12 * co["a0"] * wmax


def test_local_part_changes_state_and_sums_droppers():
    from warpcat.studies import ceiling

    ps = ceiling.build_system(elements=4)
    u, v, a = ceiling.random_state(ps, 8)
    ul, vl, al = u.copy(), v.copy(), a.copy()
    acc = np.zeros((1, 8))
    ceiling.run(ps, u, v, a, 1, local=False)
    ceiling.run(ps, ul, vl, al, 1, local=True, acc=acc)
    du = ul - u
    assert 0.0 < np.max(np.abs(du)) < 1e-6  # 1e-6 m/N times the compliance near the contact
    nodes = ps.mesh.dropper_nodes
    np.testing.assert_allclose(acc[0], (ul[0, 4 * nodes + 2] - ul[0, 4 * nodes]).sum(axis=0), rtol=1e-12)


@pytest.mark.parametrize("lanes", [1, 8])
def test_measure_figures(lanes):
    from warpcat.studies.ceiling import measure

    r = measure(elements=4, steps=5, lanes=lanes)
    assert r is not None and r["lanes"] == lanes and r["ndof"] > 0
    for k in (
        "ns_per_variant_step",
        "variant_steps_per_s",
        "flops_per_variant_step",
        "bytes_per_variant_step",
        "fma_peak_gflops",
        "share_of_peak",
    ):
        assert math.isfinite(r[k]) and r[k] > 0, k
    assert r["compiler"].startswith("gcc") and "-O3" in r["flags"]


def test_the_fma_peak_is_built_for_this_processor_and_bounds_the_c_step():
    """The peak's vector width follows the processor's widest instruction set, and the C step
    (the default mesh, a pack of 8) runs below it: a share of peak is at most 1."""
    from warpcat.studies import ceiling

    flags = set(open("/proc/cpuinfo").read().split()) if os.path.exists("/proc/cpuinfo") else set()
    build = ceiling.fma_peak_isa()
    if "avx512f" in flags:
        assert build == {"isa": "avx512f", "width": 8, "chains": 16}
    elif "avx2" in flags and "fma" in flags:
        assert build == {"isa": "avx2+fma", "width": 4, "chains": 12}
    r = ceiling.measure(steps=50, lanes=8)
    assert r["achieved_gflops"] < r["fma_peak_gflops"]
    assert 0 < r["share_of_peak"] <= 1.0
    assert ceiling.share_of_peak(2.0, 1.0) is None and ceiling.share_of_peak(1.0, 2.0) == 0.5
