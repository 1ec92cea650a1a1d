"""A pantograph through an overlap on the float64 Newmark reference: a contact on every wire in
reach, the force on each wire recorded, their sum the pantograph's."""

import copy

import numpy as np

from warpcat.design.presets import preset
from warpcat.design.sections import Overlap
from warpcat.reference.scipy_newmark import reference_run

SPEED = 250.0


def short_line():
    """The reference line cut to 8 spans: with a 3-span overlap its second section starts at
    mast 5 (300 m), inside the default analysis section (240-360 m)."""
    d = preset("en50318-2002")
    d.catenary.n_spans = 8
    return d.validate()


def test_a_second_wire_out_of_reach_leaves_the_single_section_result():
    one = short_line()
    two = copy.deepcopy(one)
    # the leaving wire keeps its working height to its anchor; the entering one comes down from
    # 2 m to 0.5 m over the overlap, far above the head
    two.catenary.overlap = Overlap(leaving_lift=[0.0] * 4, entering_lift=[2.0, 1.5, 1.0, 0.5])
    two.validate()
    a = reference_run(one, elements=4, dt=5e-4, speed_kmh=SPEED)
    b = reference_run(two, elements=4, dt=5e-4, speed_kmh=SPEED)
    assert a.nsteps[0] == b.nsteps[0] and b.wires is not None
    assert not b.wires[0, 0, 1].any()
    x = one.run.span_range(one.catenary)[0] + SPEED / 3.6 * a.record_dt * np.arange(1, a.fc.shape[1] + 1)
    assert x[-1] > 330.0  # the run reaches well into the overlap
    assert np.max(np.abs(a.fc - b.fc)) <= 1e-9 * np.max(np.abs(a.fc))


def test_the_pantograph_passes_from_the_leaving_wire_to_the_entering_one():
    d = short_line()
    d.catenary.overlap = Overlap()  # lifts 0, 0, 0.15, 0.5 m and their mirror
    d.run.analysis_start, d.run.analysis_end = 300.0, 420.0
    d.validate()
    dt = 1e-3
    x0 = d.run.span_range(d.catenary)[0]
    r = reference_run(d, elements=2, dt=dt, speed_kmh=SPEED, max_steps=int((440.0 - x0) / (SPEED / 3.6 * dt)))
    w = r.wires[0, 0]
    x = x0 + SPEED / 3.6 * r.record_dt * np.arange(1, w.shape[1] + 1)
    np.testing.assert_array_equal(w.sum(axis=0), r.fc[0])
    # the entering wire is out of reach until the crossing (mid-span of 360-420 m), the leaving
    # one after it; around the crossing the head touches both
    assert not w[1, x < 370.0].any() and not w[0, x > 400.0].any()
    both = (w[0] > 0) & (w[1] > 0)
    assert both.any() and np.all((x[both] > 370.0) & (x[both] < 400.0))
    assert w[0, x < 370.0].mean() > 50.0 and w[1, x > 400.0].mean() > 50.0
