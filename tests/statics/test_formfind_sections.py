"""Form-finding of a line of several tension sections: each section alone, with its own wires and
its masts' lifts, and the line's dropper lengths one section after the other."""

import numpy as np
import pytest

from warpcat.design.presets import preset
from warpcat.design.sections import Overlap, Sections, SectionWires, WireValues
from warpcat.errors import DesignError
from warpcat.fem.mesh import CW, MW
from warpcat.statics import formfind as ff
from warpcat.statics import nonlinear as nl

L = 60.0


def overlap_line(overlap=None, wires=None):
    """The reference line's 13 spans as two sections of 8 sharing spans 6-8 (300-480 m)."""
    d = preset("en50318-2002")
    d.catenary.n_spans = 13
    d.catenary.sections = Sections(starts=[0, 5], ends=[8, 13], overlaps=[overlap or Overlap()], wires=wires)
    return d.validate()


def alone(tension=None):
    """The reference line's first 8 spans as a line of one section."""
    d = preset("en50318-2002")
    d.catenary.n_spans = 8
    if tension is not None:
        d.catenary.contact_wire.tension = tension
    return d.validate()


def test_a_line_of_one_section_form_finds_as_before():
    a = ff.formfind(alone(), elements=4)
    (b,) = ff.formfind_sections(alone(), elements=4)
    np.testing.assert_array_equal(a.lengths, b.lengths)


def test_each_section_with_level_overlap_wires_form_finds_as_its_spans_alone():
    """With both wires at working height over the overlap, section 1 (its own CW tension) is
    the reference line's 8 spans at that tension: the same lengths to the optimiser's tolerance."""
    level = Overlap(leaving_lift=[0.0] * 4, entering_lift=[0.0] * 4)
    own = [SectionWires(), SectionWires(contact_wire=WireValues(tension=24000.0))]
    rs = ff.formfind_sections(overlap_line(level, own), elements=4)
    assert len(rs) == 2
    for r, ref in zip(rs, (ff.formfind(alone(), elements=4), ff.formfind(alone(24000.0), elements=4))):
        assert r.max_error_mm < 1e-5
        np.testing.assert_allclose(r.lengths, ref.lengths, rtol=0, atol=1e-8)


def test_the_nonlinear_state_of_each_section_meets_its_overlap_profile():
    d = overlap_line()  # lifts 0, 0, 0.15, 0.5 m and the mirror
    rs = ff.formfind_sections(d, elements=4)
    line = d.catenary.line()
    targets = line.cw_targets()
    lengths = np.concatenate([r.lengths for r in rs])
    assert len(lengths) == line.n_droppers
    first = 0
    for r, sec in zip(rs, line.sections):
        q, m = r.state.q, r.model.mesh
        n = sec.layout.n_droppers
        # the CW at each dropper on pre-sag + lift, to the optimiser's tolerance
        y = q[nl.ndof(m.dropper_nodes, CW, 1)]
        np.testing.assert_allclose(y, targets[first : first + n], rtol=0, atol=1e-8)
        # the anchors and the messenger's supports stand at their masts' lift
        np.testing.assert_allclose(q[nl.ndof(m.mast_nodes[[0, -1]], CW, 1)], sec.lift[[0, -1]], rtol=0, atol=1e-12)
        enc = d.catenary.encumbrance
        np.testing.assert_allclose(q[nl.ndof(m.mast_nodes, MW, 1)], enc + sec.lift, rtol=0, atol=1e-12)
        first += n
    # the leaving section's wire climbs to its anchor, 0.5 m up
    assert rs[0].state.q[nl.ndof(rs[0].model.mesh.dropper_nodes, CW, 1)][-1] > 0.3


def test_form_finding_keeps_a_rigid_messenger_on_every_section():
    d = overlap_line()
    d.catenary.messenger_support = 5.0e5
    with pytest.raises(DesignError) as e:
        ff.formfind_sections(d.validate(), elements=4)
    assert e.value.field == "catenary.messenger_support"
    with pytest.raises(DesignError) as e:
        ff.formfind(overlap_line(), elements=4)
    assert e.value.field == "catenary.sections" and "formfind_sections" in str(e.value)
