"""Steps 1 and 2 of the linearised vertical model."""

import copy

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from warpcat.design.presets import preset
from warpcat.design.variants import make_variants, variant_data
from warpcat.fem import assembly as asm
from warpcat.fem.mesh import CW, MW, build_mesh, dof
from warpcat.statics import linear as statics


def _setup(presag=0.0, n=8, overrides=None):
    d = copy.deepcopy(preset("en50318-2002"))
    d.catenary.presag = presag
    m = build_mesh(d.catenary, n)
    var = make_variants(d, len(m.dropper_nodes), overrides)
    return d, m, variant_data(d, var, 0)


def test_mesh_nodes_at_masts_and_droppers():
    d, m, _ = _setup(n=30)
    L = d.catenary.span_length
    assert np.allclose(m.x[m.mast_nodes], L * np.arange(11))
    assert np.allclose(m.x[m.dropper_nodes[:9]], d.catenary.droppers.positions)
    # the longest interval (6.5 m) has 30 elements, the 5 m ones round(30 * 5 / 6.5) = 23
    assert np.sum((m.x > 17.0) & (m.x <= 23.5)) == 30
    assert np.sum((m.x > 0.0) & (m.x <= 5.0)) == 23


@pytest.mark.parametrize("presag", [0.0, 0.055])
def test_step1_contact_wire_on_presag_targets(presag):
    d, m, vd = _setup(presag, n=30)
    ell = statics.design_lengths(m, d.catenary, vd)
    y1, e0 = statics.step1(m, d.catenary, vd, ell)
    target = statics.presag_targets(m, d.catenary)
    assert np.max(np.abs(y1[dof(m.dropper_nodes, CW)] - target)) < 1e-9
    assert np.all(e0 > 0)  # every dropper in tension
    assert np.allclose(y1[dof(m.mast_nodes, MW)], d.catenary.encumbrance)
    # mid-span pre-sag of 55 mm at the middle dropper of each span
    assert target[4] == pytest.approx(-presag)
    # vertical equilibrium of the CW: the droppers carry its weight (+ half the steady arms) but
    # for what the two line ends hold. Between a line end and the first dropper (a = 5 m, both on
    # y = 0) a string gives the end w a / 2; the beam's hogging moment F_1 lam / 2 at the first
    # dropper (boundary layer lam = sqrt(EI/T), dropper force F_1) takes F_1 lam / (2 a) of it.
    # Measured at 30 elements: the FE is 0.06 % (presag 0) / 0.03 % (0.055) off this, 0.08 % at
    # 60 and 120 (what the closed form neglects); the bending term is 2.1 % / 4.6 %.
    F = vd.k_d * e0
    wc = vd.rho[0] * 9.81
    cw_weight = wc * d.catenary.length + 9 * vd.m_sa * 9.81 / 2
    a = d.catenary.droppers.positions[0]
    assert d.catenary.span_length - d.catenary.droppers.positions[-1] == pytest.approx(a)
    lam = np.sqrt(vd.EI[0] / vd.T[0])
    ends = wc * a - (F[0] + F[-1]) * lam / (2 * a)
    assert cw_weight - F.sum() == pytest.approx(ends, rel=3e-3)


def test_dropper_offset_can_slacken_a_dropper():
    d, m, vd = _setup()
    ell = statics.design_lengths(m, d.catenary, vd)
    ell2 = ell.copy()
    ell2[40] += 0.06  # 60 mm too long: more than the CW sags without it, so slack
    y1, e0 = statics.step1(m, d.catenary, vd, ell2)
    assert e0[40] < 0
    assert np.all(np.delete(e0, 40) > 0)


@pytest.mark.parametrize("presag", [0.0, 0.055])
@pytest.mark.parametrize("x0", [30.0, 33.2, 62.0])  # on a dropper, between droppers, by a mast
@pytest.mark.parametrize("uplift", [120.0, 300.0])  # the preset's; one that slackens droppers
def test_step2_contact_force_is_the_series_spring_closed_form(presag, x0, uplift):
    """Step 2 against springs in series. Catenary: static compliance c at x0 (CW displacement per
    unit upward point load, from a separate linear solve with step 2's taut droppers) plus the
    displacement u_s from releasing the step-1 tension of droppers that went slack in step 2;
    then contact k_c, head-frame spring k1, frame-roof spring k2 (unstretched at y = 0) and the
    uplift F_up on the frame:
        F_c = (F_up - k2 (y_cw0 + u_s)) / (1 + k2 (c + 1/k_c + 1/k1)),
    y_cw0 the step-1 CW height at x0. Measured (8 elements): at the preset's 120 N no dropper
    changes state (u_s = 0; the dropper under x0 = 30 m loses 0.50 of its 0.86 mm elongation);
    at 300 N one or two droppers next to x0 go slack (u_s = -10 to -54 mm) except at
    (presag 0, x0 = 33.2) and (presag 0.055, x0 = 62). Over all 12 cases the closed form matches
    to 6e-15 relative, the CW displacement at x0 to 7e-15, the pantograph positions to 8e-16 m,
    both sides then solved by SuperLU; the reference is now refined in extended precision (a float64
    solve alone is off by up to 3.3e-14 relative in c by SuperLU, 1.9e-14 by the band LU)."""
    d, m, vd = _setup(presag, overrides={"uplift_force": [uplift]})
    st = statics.static_state(m, d.catenary, vd, x0)
    k1, k2 = vd.stage_k  # head first: head-frame, frame-roof
    assert len(vd.stage_k) == 2
    B = asm.dropper_incidence(m)
    taut2 = st.e0 + B @ st.u2 > 0
    if uplift == 300.0 and x0 == 30.0:
        assert not taut2[4] and st.e0[4] > 0  # the u_s path is exercised
    Ka = (asm.stiffness(m, vd) + B.T @ sp.diags(vd.k_d * taut2) @ B).tocsr()
    free = np.setdiff1d(np.arange(m.ndof), m.fixed_dofs)
    A = Ka[free][:, free]
    lu = spla.splu(A.tocsc())
    A_ext = A.toarray().astype(np.longdouble)
    n = asm.contact_vector(m, x0)  # CW displacement at x0, and the nodal loads of a point load

    def cw_at_x0(load):
        """n . u for Ka u = load, refined with residuals in extended precision: a float64 solve
        alone is off by up to 3e-14 relative here (condition number 1e4), as much as the
        closed form's tolerance."""
        b = load[free].astype(np.longdouble)
        u = lu.solve(load[free]).astype(np.longdouble)
        for _ in range(3):
            u = u + lu.solve(np.asarray(b - A_ext @ u, dtype=np.float64))
        return float(n[free].astype(np.longdouble) @ u)

    c = cw_at_x0(n)
    u_s = cw_at_x0(B.T @ (vd.k_d * np.where(taut2, 0.0, np.maximum(st.e0, 0.0))))
    y_cw0 = n @ st.y1
    fc = (vd.uplift[0] - k2 * (y_cw0 + u_s)) / (1 + k2 * (c + 1 / vd.k_c[0] + 1 / k1))
    assert c > 0 and fc > 0
    assert st.contact_force == pytest.approx(fc, rel=5e-14, abs=0)
    # the CW is pushed up by c F_c (+ u_s), the head sits F_c / k_c above it, the frame F_c / k1
    # above the head
    assert n @ st.u2 == pytest.approx(c * fc + u_s, rel=5e-14, abs=0)
    y_head = y_cw0 + c * fc + u_s + fc / vd.k_c[0]
    assert st.y_panto == pytest.approx([y_head, y_head + fc / k1], rel=0, abs=2e-15)


def test_step2_variants_with_the_same_matrices_share_their_factors():
    """Step-2 factors are reused across variants whose matrices and active set agree: each
    variant's state equals its own solve bitwise, and dropper-offset variants build one factor
    per active set met (the set each starts from, the set it settles on), not one per solve.
    At 300 N the dropper by x0 goes slack in every one of these variants: 2 factors for 12
    solves."""
    d, m, vd = _setup(overrides={"uplift_force": [300.0]})
    ell = statics.design_lengths(m, d.catenary, vd)
    B = asm.dropper_incidence(m)
    rng = np.random.default_rng(3)
    shared = statics.Factors()
    x0 = 30.0
    met = set()
    for _ in range(6):
        y1, e0 = statics.step1(m, d.catenary, vd, ell + rng.normal(0.0, 0.005, len(ell)))
        alone = statics.step2(m, vd, y1, e0, x0)
        again = statics.step2(m, vd, y1, e0, x0, factors=shared, matrices=("group 0",))
        for a, b in zip(alone, again):
            assert np.array_equal(a, b)
        met.add(np.concatenate([e0 > 0, [True]]).tobytes())
        met.add(np.concatenate([e0 + B @ alone[0] > 0, alone[2] > 0]).tobytes())
    assert shared.built == len(met) == 2
