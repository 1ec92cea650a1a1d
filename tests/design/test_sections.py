"""Tension sections and overlaps: the line they make, the mesh a chain a section, the statics
that bring each contact wire to its overlap profile, and what refuses them."""

import tomllib

import numpy as np
import pytest
import scipy.sparse as sp

from warpcat.design.io import design_from_dict, design_to_toml
from warpcat.design.paths import check_path, kernel_parameter, with_values
from warpcat.design.presets import preset
from warpcat.design.sections import Overlap, Sections, SectionWires, WireValues
from warpcat.design.variants import make_variants, stage_first, variant_data
from warpcat.errors import DesignError
from warpcat.fem import assembly as asm
from warpcat.fem.mesh import CW, MW, build_mesh, dof
from warpcat.statics.linear import static_state

L = 60.0
"""Span length of the reference line [m]."""


def overlapped(**fields) -> object:
    """The reference line's spans, 17 of them, as two tension sections of 10 spans joined by a
    3-span overlap (spans 8-10)."""
    d = preset("en50318-2002")
    d.catenary.n_spans = 17
    d.catenary.sections = Sections(starts=[0, 7], ends=[10, 17], **fields)
    return d.validate()


def test_two_sections_make_one_line_with_a_shared_overlap():
    d = overlapped()
    line = d.catenary.line()
    a, b = line.sections
    assert b.x0 == 7 * L and line.length == 17 * L == d.catenary.length
    assert line.n_droppers == d.catenary.layout().n_droppers + 3 * 9  # the overlap's spans twice
    np.testing.assert_array_equal(a.lift[-4:], [0.0, 0.0, 0.15, 0.5])
    np.testing.assert_array_equal(b.lift[:4], [0.5, 0.15, 0.0, 0.0])
    assert not a.lift[:-4].any() and not b.lift[4:].any()
    span = line.dropper_span
    # the overlap's spans 8-10 of the line hold droppers of both sections
    assert set(span[line.dropper_section == 0]) == set(range(10))
    assert set(span[line.dropper_section == 1]) == set(range(7, 17))
    # the file form reads back as the same line
    again = design_from_dict(tomllib.loads(design_to_toml(d)))
    assert again.catenary.sections == d.catenary.sections


@pytest.mark.parametrize(
    "fields, path, words",
    [
        ({"starts": [0, 4], "ends": [10, 17]}, "catenary.sections.starts[1]", "share 2 to 5 spans"),
        ({"starts": [0, 7], "ends": [10, 16]}, "catenary.sections.starts", "cover the line"),
        ({"starts": [0, 7], "ends": [10, 18]}, "catenary.sections.ends[1]", "last <= 17"),
        ({"starts": [0], "ends": [17]}, "catenary.sections.starts", "2 to 20 masts"),
        ({"starts": [0, 3, 5], "ends": [6, 10, 17]}, "catenary.sections.starts[2]", "inside the overlap before it"),
        (
            {"starts": [0, 7], "ends": [10, 17], "overlaps": [Overlap(leaving_lift=[0.0, 0.1, 0.5])]},
            "catenary.sections.overlaps[0].leaving_lift",
            "4 values",
        ),
        (
            {"starts": [0, 7], "ends": [10, 17], "overlaps": [Overlap(entering_lift=[0.0, 0.0, 0.1, 3.0])]},
            "catenary.sections.overlaps[0].entering_lift[3]",
            "[0, 2.0] m",
        ),
    ],
)
def test_a_bad_overlap_is_refused_by_its_field(fields, path, words):
    d = preset("en50318-2002")
    d.catenary.n_spans = 17
    d.catenary.sections = Sections(**fields)
    with pytest.raises(DesignError) as e:
        d.validate()
    assert e.value.field == path and words in str(e.value)


def test_each_section_is_a_chain_of_its_own_held_at_its_anchors():
    d = overlapped()
    one = build_mesh(preset("en50318-2002").catenary, 4)
    m = build_mesh(d.catenary, 4)
    assert one.chains is None and one.nchain == 1
    n = one.nnode
    np.testing.assert_array_equal(m.chains, [0, n, 2 * n])
    # section 1's nodes are section 0's, 7 spans along
    np.testing.assert_array_equal(m.x[:n], one.x)
    np.testing.assert_allclose(m.x[n:], one.x + 7 * L, rtol=0, atol=1e-12)
    assert m.nelem == 2 * one.nelem and n - 1 not in m.elements
    # the CW is held at each section's two anchors, the MW at every mast of both
    held_cw = m.fixed_dofs[m.fixed_dofs % 4 == 0] // 4
    np.testing.assert_array_equal(held_cw, [0, n - 1, n, 2 * n - 1])
    assert len(asm.interior_masts(m)) == 2 * 9


def test_the_statics_bring_each_contact_wire_to_its_overlap_profile():
    d = overlapped()
    m = build_mesh(d.catenary, 4)
    var = make_variants(d, d.catenary.line().n_droppers, {})
    vd = variant_data(d, var, 0, stage_first(d.train), np.zeros(1))
    st = static_state(m, d.catenary, vd, x0=L / 2)
    y = st.y1
    target = d.catenary.line().cw_targets()
    np.testing.assert_allclose(y[dof(m.dropper_nodes, CW)], target, rtol=0, atol=1e-9)
    # the lift at an overlap mast raises the whole catenary there: the MW's support and the
    # anchors of the CW
    lift = m.lift
    np.testing.assert_allclose(y[dof(m.mast_nodes, MW)], d.catenary.encumbrance + lift, rtol=0, atol=1e-12)
    np.testing.assert_allclose(y[dof(m.ends, CW)], lift[np.isin(m.mast_nodes, m.ends)], rtol=0, atol=1e-12)
    # the leaving wire climbs from its working height to its anchor over the overlap
    n = m.chains[1]
    x = m.x[:n]
    over = x >= 8 * L
    cw = y[dof(np.arange(n), CW)]
    assert cw[over].max() == pytest.approx(0.5) and cw[x <= 8 * L].max() < 0.01


def test_a_symmetric_overlap_offers_the_pantograph_both_wires_alike_at_its_centre():
    """Mirror lifts: at the overlap's centre both wires stand at the same height and are as stiff,
    so a static pantograph there shares its force half and half."""
    d = overlapped(overlaps=[Overlap(leaving_lift=[0.0, 0.0, 0.1, 0.5])])  # entering: the mirror
    m = build_mesh(d.catenary, 4)
    var = make_variants(d, d.catenary.line().n_droppers, {})
    vd = variant_data(d, var, 0, stage_first(d.train), np.zeros(1))
    st = static_state(m, d.catenary, vd, x0=L / 2)
    centre = 8.5 * L
    n0, n1 = (asm.contact_vector(m, centre, c) for c in (0, 1))
    assert n0 @ st.y1 == pytest.approx(n1 @ st.y1, abs=1e-9)
    B = asm.dropper_incidence(m)
    K = (asm.stiffness(m, vd) + B.T @ sp.diags(vd.k_d) @ B).toarray()
    free = np.setdiff1d(np.arange(m.ndof), m.fixed_dofs)
    Kf = K[np.ix_(free, free)]
    c0, c1 = (v[free] @ np.linalg.solve(Kf, v[free]) for v in (n0, n1))
    assert c0 == pytest.approx(c1, rel=1e-9)
    # before the centre the leaving wire is the lower one (it only starts to climb), after it the
    # entering one, by as much
    before = [asm.contact_vector(m, centre - 10.0, c) @ st.y1 for c in (0, 1)]
    after = [asm.contact_vector(m, centre + 10.0, c) @ st.y1 for c in (0, 1)]
    assert before[0] < before[1] - 0.01 and after[1] < after[0] - 0.01
    assert before[1] - before[0] == pytest.approx(after[0] - after[1], abs=1e-9)


def test_a_train_must_start_on_the_first_section_alone():
    late = overlapped()
    late.run.start_position = 7 * L + 10.0
    with pytest.raises(DesignError) as e:
        late.validate()
    assert e.value.field == "run.start_position" and "first tension section" in str(e.value)


LEVEL = Overlap(leaving_lift=[0.0] * 4, entering_lift=[0.0] * 4)
"""An overlap whose wires both stay at working height: each section then stands as a line of its
own spans would."""
OWN = SectionWires(
    contact_wire=WireValues(tension=24000.0), messenger_wire=WireValues(tension=12000.0, linear_density=1.2)
)
"""Section 1's own wires: the CW at 24 kN, the MW at 12 kN and 1.2 kg/m (the catenary's: 20 kN;
16 kN and 1.07 kg/m)."""


def statics(d, overrides=None):
    m = build_mesh(d.catenary, 4)
    var = make_variants(d, d.catenary.line().n_droppers, overrides)
    vd = variant_data(d, var, 0, stage_first(d.train), np.zeros(1))
    return m, vd, static_state(m, d.catenary, vd, x0=L / 2)


def test_a_section_with_wires_of_its_own_stands_as_its_spans_alone_would():
    d = overlapped(overlaps=[LEVEL], wires=[SectionWires(), OWN])
    alone = preset("en50318-2002")
    alone.catenary.n_spans = 10
    alone.catenary.contact_wire.tension = 24000.0
    alone.catenary.messenger_wire.tension, alone.catenary.messenger_wire.linear_density = 12000.0, 1.2
    alone.validate()
    m, vd, st = statics(d)
    m1, vd1, st1 = statics(alone)
    n = m.chains[1]
    np.testing.assert_allclose(st.y1[4 * n :], st1.y1, rtol=0, atol=1e-12)
    # the first section keeps the catenary's wires: it stands as the reference line's 10 spans
    ref = preset("en50318-2002")
    ref.catenary.n_spans = 10
    m0, vd0, st0 = statics(ref.validate())
    np.testing.assert_allclose(st.y1[: 4 * n], st0.y1, rtol=0, atol=1e-12)
    # section 1's stiffness and masses are those of its spans alone, to round-off (its nodes
    # stand 7 spans along, so the element lengths differ in the last bits)
    for lumped in (False, True):
        np.testing.assert_allclose(
            asm.mass(m, d.catenary, vd, lumped).toarray()[4 * n :, 4 * n :],
            asm.mass(m1, alone.catenary, vd1, lumped).toarray(),
            rtol=0,
            atol=1e-12,
        )
    k = asm.stiffness(m1, vd1).toarray()
    np.testing.assert_allclose(asm.stiffness(m, vd).toarray()[4 * n :, 4 * n :], k, rtol=0, atol=1e-9 * abs(k).max())


def test_a_section_with_wires_of_its_own_keeps_them_when_the_catenary_s_are_varied():
    """A campaign's tension is the catenary's: sections that have their own keep theirs."""
    d = overlapped(wires=[SectionWires(), OWN])
    m, vd, _ = statics(d, {"cw_tension": [21000.0], "mw_density": [1.1]})
    np.testing.assert_array_equal(vd.section_wires[:, 0, 0], [21000.0, 24000.0])
    np.testing.assert_array_equal(vd.section_wires[:, 1, 1], [1.1, 1.2])
    np.testing.assert_array_equal(vd.section_wires[:, 1, 0], [16000.0, 12000.0])
    T, rho, EI = asm.element_wire(m, vd, MW)
    first = m.elements < m.chains[1]
    assert set(T[first]) == {16000.0} and set(T[~first]) == {12000.0} and set(rho[~first]) == {1.2}


def test_sections_with_the_catenary_s_wires_given_as_their_own_assemble_bitwise_alike():
    same = SectionWires(contact_wire=WireValues(tension=20000.0), messenger_wire=WireValues(linear_density=1.07))
    d0 = overlapped()
    d1 = overlapped(wires=[same, SectionWires()])
    (m, vd0, st0), (_, vd1, st1) = statics(d0), statics(d1)
    assert vd0.section_wires is None and vd1.section_wires is not None
    for a, b in (
        (asm.stiffness(m, vd0), asm.stiffness(m, vd1)),
        (asm.mass(m, d0.catenary, vd0, False), asm.mass(m, d1.catenary, vd1, False)),
    ):
        assert (a != b).nnz == 0
    np.testing.assert_array_equal(asm.gravity(m, d0.catenary, vd0), asm.gravity(m, d1.catenary, vd1))
    np.testing.assert_array_equal(st0.y1, st1.y1)


def test_a_section_s_own_wires_are_checked_by_their_field():
    d = preset("en50318-2002")
    d.catenary.n_spans = 17
    d.catenary.sections = Sections(
        starts=[0, 7], ends=[10, 17], wires=[SectionWires(), SectionWires(contact_wire=WireValues(tension=-1.0))]
    )
    with pytest.raises(DesignError) as e:
        d.validate()
    assert e.value.field == "catenary.sections.wires[1].contact_wire.tension"
    d.catenary.sections.wires = [SectionWires()]
    with pytest.raises(DesignError) as e:
        d.validate()
    assert e.value.field == "catenary.sections.wires" and "one table per section: 2" in str(e.value)
    # the speed must stay below every section's contact-wire wave speed: 8 kN on 1.35 kg/m is 277 km/h
    d.catenary.sections.wires = [SectionWires(), SectionWires(contact_wire=WireValues(tension=8000.0))]
    d.run.speed_kmh = 290.0
    with pytest.raises(DesignError) as e:
        d.validate()
    assert e.value.field == "run.speed_kmh" and "277.1 km/h" in str(e.value)
    # a variant above it is flagged, the rest of the batch goes on
    d.run.speed_kmh = 250.0
    d.validate()
    var = make_variants(d, d.catenary.line().n_droppers, {"speed_kmh": [250.0, 280.0]})
    assert list(var.invalid) == [1] and "277.1 km/h" in var.invalid[1]
    # the file form keeps them
    again = design_from_dict(tomllib.loads(design_to_toml(d)))
    assert again.catenary.sections == d.catenary.sections


def test_a_section_s_own_tension_is_a_campaign_input():
    """A design field that changes the matrices: a campaign runs each value in a batch of its own."""
    d = overlapped(wires=[SectionWires(), OWN])
    path = "catenary.sections.wires[1].contact_wire.tension"
    assert check_path(d, path, "grid.path") is float and kernel_parameter(path) is None
    changed = with_values(d, {path: 26000.0}).validate()
    assert changed.catenary.section_wires()[1][0].tension == 26000.0
    assert d.catenary.section_wires()[1][0].tension == 24000.0
    # a section without its own wires has no such field: the error names the nearest
    with pytest.raises(DesignError) as e:
        check_path(overlapped(), path, "grid.path")
    assert "did you mean" in str(e.value)
