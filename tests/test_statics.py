"""Steps 1 and 2 of the linearised vertical model."""

import copy

import numpy as np
import pytest

from warpcat import assembly as asm
from warpcat import statics
from warpcat.mesh import CW, MW, build_mesh, dof
from warpcat.params import make_variants
from warpcat.presets import preset


def _setup(presag=0.0, n=8, overrides=None):
    d = copy.deepcopy(preset("en50318-2002"))
    d.catenary.presag = presag
    m = build_mesh(d.catenary, n)
    var = make_variants(d, len(m.dropper_nodes), overrides)
    return d, m, asm.variant_data(d, var, 0)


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
    d, m, vd = _setup(presag)
    ell = statics.design_lengths(m, d, vd)
    y1, e0 = statics.step1(m, d, vd, ell)
    target = statics.presag_targets(m, d)
    assert np.max(np.abs(y1[dof(m.dropper_nodes, CW)] - target)) < 1e-9
    assert np.all(e0 > 0)  # every dropper in tension
    assert np.allclose(y1[dof(m.mast_nodes, MW)], d.catenary.encumbrance)
    # mid-span pre-sag of 55 mm at the middle dropper of each span
    assert target[4] == pytest.approx(-presag)
    # total vertical equilibrium of the CW: the droppers carry its weight (+ half the steady arms)
    F = vd.k_d * e0
    cw_weight = vd.rho[0] * 9.81 * d.catenary.length + 9 * vd.m_sa * 9.81 / 2
    end_reactions = F.sum() - cw_weight
    assert abs(end_reactions) < 0.1 * cw_weight


def test_dropper_offset_can_slacken_a_dropper():
    d, m, vd = _setup()
    ell = statics.design_lengths(m, d, vd)
    ell2 = ell.copy()
    ell2[40] += 0.06  # 60 mm too long: more than the CW sags without it, so slack
    y1, e0 = statics.step1(m, d, vd, ell2)
    assert e0[40] < 0
    assert np.all(np.delete(e0, 40) > 0)


def test_step2_contact_force_balances_the_pantograph():
    d, m, vd = _setup()
    st = statics.static_state(m, d, vd, 30.0)
    # springs unstretched at y = 0: contact force = uplift - k_roof * y_frame
    assert st.contact_force == pytest.approx(vd.uplift - vd.stage_k[-1] * st.y_panto[-1], rel=1e-9)
    assert st.contact_force == pytest.approx(116.0, abs=1.0)
    assert st.u2[dof(m.element_at(30.0), CW)] > 0.03  # pushed up about 50 mm at mid-span
