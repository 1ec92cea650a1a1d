"""The second reference line, line-55m, and its two-pantograph train."""

import numpy as np
import pytest

from warpcat.design import presets as P
from warpcat.design.presets import preset
from warpcat.design.variants import make_variants, variant_data
from warpcat.fem import assembly as asm
from warpcat.fem.mesh import CW, MW, build_mesh, dof
from warpcat.statics.linear import static_state
from warpcat.statics.own_droppers import with_own_droppers


def test_line_55m_holds_the_stated_values():
    d = preset("line-55m").validate()
    c = d.catenary
    assert (c.n_spans, c.span_length, c.encumbrance, c.presag) == (20, 55.0, 1.2, 0.055)
    np.testing.assert_allclose(c.droppers.positions, 4.5 + 5.75 * np.arange(9))
    assert (c.contact_wire.tension, c.contact_wire.linear_density, c.contact_wire.bending_stiffness) == (
        22000.0,
        1.35,
        195.0,
    )
    assert (c.messenger_wire.tension, c.messenger_wire.linear_density, c.messenger_wire.bending_stiffness) == (
        16000.0,
        1.08,
        131.7,
    )
    assert (c.droppers.clamp_mass_messenger, c.droppers.clamp_mass_contact) == (0.195, 0.165)
    assert (c.steady_arm.stiffness, c.messenger_support) == (2673.58, 5.0e5)
    assert [s.mass for s in d.pantograph.stages] == [7.5, 9.0, 6.0]
    two = preset("line-55m-double").validate()
    assert [p.offset for p in two.train] == [0.0, 200.0]
    # both pantographs cross the analysis section, away from the line ends
    x0, x1 = two.span_range()
    a0, a1 = two.run.analysis_range(two.catenary)
    assert x0 <= a0 and a1 <= x1 - 200.0 and a0 - (x0 - 200.0) > 2 * 55 and c.length - a1 > 2 * 55
    for path in P.ASSUMED_55M:
        assert "assumed" in P.ASSUMED_55M[path] or "Bruni" in P.ASSUMED_55M[path]


def test_each_dropper_takes_ea_over_its_own_length_and_its_own_mass():
    """EA / length and 0.117 kg/m x length, each dropper its own length (the static state's,
    warpcat.statics.own_droppers); their mean is close to the single length the line used before."""
    d = with_own_droppers(preset("line-55m").validate())
    m = build_mesh(d.catenary, 30)
    vd = variant_data(d, make_variants(d, d.catenary.layout().n_droppers), 0)
    st = static_state(m, d.catenary, vd, d.span_range()[0])
    ell = st.y1[dof(m.dropper_nodes, MW)] - st.y1[dof(m.dropper_nodes, CW)]
    np.testing.assert_allclose(vd.k_d, P.DROPPER_EA / ell, rtol=1e-8)
    np.testing.assert_allclose(d.catenary.droppers.masses(len(ell)), P.DROPPER_LINEAR_DENSITY * ell, rtol=1e-8)
    assert float(np.mean(ell)) == pytest.approx(P.LINE_55M_MEAN_DROPPER_M, abs=5e-4)


def test_elastic_messenger_supports_carry_the_line_in_equilibrium():
    """The messenger's support springs and the CW registration springs at the interior masts,
    with the held ends' reactions, carry every load; a very stiff support gives the rigid
    line's geometry."""
    d = with_own_droppers(preset("line-55m").validate())
    m = build_mesh(d.catenary, 6)
    vd = variant_data(d, make_variants(d, d.catenary.layout().n_droppers), 0)
    st = static_state(m, d.catenary, vd, d.span_range()[0])
    mw = st.y1[dof(m.mast_nodes, MW)]
    assert mw[0] == mw[-1] == 1.2 and np.all(mw[1:-1] < 1.2)
    spring = 5.0e5 * (1.2 - mw[1:-1])
    K, f = asm.stiffness(m, vd), asm.gravity(m, d.catenary, vd)
    B = asm.dropper_incidence(m)
    drop = vd.k_d * np.maximum(B @ st.y1 - st.lengths, 0.0)
    r = K @ st.y1 - f + B.T @ drop  # residual: nonzero only at the held dofs (their reactions)
    held = m.fixed_dofs
    free = np.setdiff1d(np.arange(m.ndof), held)
    assert np.max(np.abs(r[free])) < 1e-6
    weight = -np.sum(asm.gravity(m, d.catenary, vd)[dof(np.arange(m.nnode), CW)]) - np.sum(
        (f - 5.0e5 * 1.2 * np.isin(np.arange(m.ndof), dof(m.mw_sprung, MW)))[dof(np.arange(m.nnode), MW)]
    )
    registration = 2673.58 * (0.0 - st.y1[dof(m.mast_nodes[1:-1], CW)])  # the CW registration springs
    assert np.sum(spring) + np.sum(registration) + np.sum(r[held]) == pytest.approx(weight, rel=1e-9)
    dm = d.catenary.droppers
    one_span = np.mean(dm.masses(180)) * 9  # the droppers' own masses, a span's worth
    span_weight = 9.81 * (55.0 * (1.35 + 1.08) + one_span + 9 * (dm.clamp_mass_contact + dm.clamp_mass_messenger))
    assert 0.97 < spring.mean() / span_weight < 1.0  # each support carries about a span (its registration the rest)
    stiff = with_own_droppers(preset("line-55m"))
    stiff.catenary.messenger_support = 1e13
    stiff.validate()
    rigid = with_own_droppers(preset("line-55m"))
    rigid.catenary.messenger_support = None
    rigid.validate()
    y = [
        static_state(
            build_mesh(x.catenary, 6), x.catenary, variant_data(x, make_variants(x, 180), 0), x.span_range()[0]
        ).y1
        for x in (stiff, rigid)
    ]
    assert np.max(np.abs(y[0] - y[1])) < 1e-6
