"""A pantograph through an overlap: a contact on every wire in reach, the force on each wire
recorded, their sum the pantograph's; the Newmark kernel against the float64 reference."""

import copy

import numpy as np
import pyarrow.parquet as pq
import pytest

from warpcat.cli.main import main
from warpcat.design.io import design_to_toml
from warpcat.design.presets import preset
from warpcat.design.sections import Overlap, Sections, SectionWires, WireValues
from warpcat.dynamics.batch import run_batch
from warpcat.reference.numpy_explicit import reference_explicit_run
from warpcat.reference.scipy_newmark import reference_run

SPEED = 250.0


OWN = [
    SectionWires(),
    SectionWires(contact_wire=WireValues(tension=24000.0), messenger_wire=WireValues(tension=12000.0)),
]
"""The second section's own tensions (the catenary's: CW 20 kN, MW 16 kN)."""


def short_line(sections: bool = False, leaving=None, entering=None, wires=None):
    """The reference line cut to 8 spans; `sections`: 13 spans as two sections of 8 joined by a
    3-span overlap, the second starting at mast 5 (300 m), inside the default analysis section
    (240-360 m), with lifts `leaving`, `entering` (default: 0, 0, 0.15, 0.5 m and the mirror)
    and the sections' own `wires`."""
    d = preset("en50318-2002")
    d.catenary.n_spans = 8
    if sections:
        d.catenary.n_spans = 13
        d.catenary.sections = Sections(
            starts=[0, 5],
            ends=[8, 13],
            overlaps=[Overlap(leaving_lift=leaving, entering_lift=entering)],
            wires=wires,
        )
    return d.validate()


def test_a_second_wire_out_of_reach_leaves_the_single_section_result():
    one = short_line()
    # the leaving wire keeps its working height to its anchor; the entering one comes down from
    # 2 m to 0.5 m over the overlap, far above the head
    two = short_line(True, leaving=[0.0] * 4, entering=[2.0, 1.5, 1.0, 0.5])
    a = reference_run(one, elements=4, dt=5e-4, speed_kmh=SPEED)
    b = reference_run(two, elements=4, dt=5e-4, speed_kmh=SPEED)
    assert a.nsteps[0] == b.nsteps[0] and b.wires is not None
    assert not b.wires[0, 0, 1].any()
    x = one.run.span_range(one.catenary)[0] + SPEED / 3.6 * a.record_dt * np.arange(1, a.fc.shape[1] + 1)
    assert x[-1] > 330.0  # the run reaches well into the overlap
    assert np.max(np.abs(a.fc - b.fc)) <= 1e-9 * np.max(np.abs(a.fc))


def test_the_pantograph_passes_from_the_leaving_wire_to_the_entering_one():
    d = short_line(True)  # lifts 0, 0, 0.15, 0.5 m and their mirror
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


@pytest.mark.parametrize(
    "offsets, wires, measured",
    [((0.0,), None, (1.9e-11,)), ((0.0, 20.0), None, (5.1e-11, 1.0e-10)), ((0.0,), OWN, (4.4e-11,))],
    ids=["one", "two pantographs", "own tensions"],
)
def test_the_newmark_kernel_matches_the_reference_through_an_overlap(offsets, wires, measured):
    """From 280 m (the first section alone) through the crossing to 430 m, 8 elements, 0.5 ms:
    the kernel's force on each wire and its sum agree with the float64 reference to round-off
    (`measured` when written, relative to each pantograph's largest force: one pantograph 1.9e-11,
    75 records touching both wires, and the same run without the overlap 2.1e-11; two, 20 m
    apart, 5.1e-11 and 1.0e-10, the trailing one losing contact in 17 records; the entering section
    at tensions of its own, CW 24 kN and MW 12 kN, 4.4e-11; on an Intel Xeon the first two gave
    4.4e-11 and 5.9e-11, 1.9e-10)."""
    d = short_line(True, wires=wires)
    if len(offsets) > 1:
        d.pantographs = [copy.deepcopy(d.pantograph) for _ in offsets]
        for p, o in zip(d.pantographs, offsets):
            p.offset = o
        d.pantograph = None
    d.run.start_position = 280.0 + offsets[-1] / 2  # the first on the first section alone
    d.run.analysis_start, d.run.analysis_end = 300.0, 420.0
    d.validate()
    dt = 5e-4
    steps = int(150.0 / (SPEED / 3.6 * dt))
    w = run_batch(d, {}, elements=8, dt=dt, max_steps=steps)
    r = reference_run(d, elements=8, dt=dt, speed_kmh=SPEED, max_steps=steps)
    n = r.fc.shape[1]
    assert w.ok(0) and r.ok(0) and w.wires.shape[:3] == (1, len(offsets), 2)
    for q, m in enumerate(measured):
        scale = np.max(np.abs(r.pantograph(q).fc[0]))
        err = np.max(np.abs(w.pantograph(q).fc[0, :n] - r.pantograph(q).fc[0])) / scale
        wires = np.max(np.abs(w.wires[0, q, :, :n] - r.wires[0, q])) / scale
        print("pantograph", q, "agreement", err, "wires", wires, "lost", int((r.pantograph(q).fc[0] <= 0).sum()))
        assert err < 3 * m and wires < 3 * m
        assert ((r.wires[0, q] > 0).all(axis=0)).sum() > 20  # both wires carry this pantograph a while


@pytest.mark.parametrize("wires", [None, OWN], ids=["shared wires", "own tensions"])
def test_the_explicit_kernel_matches_its_reference_through_an_overlap(wires):
    """The same passage on the explicit kernel and the NumPy explicit reference, 6 elements at the
    stable step: each wire's force agreed to 2.5e-14 relative when written (67 records on both);
    with the entering section at tensions of its own, 2.1e-14."""
    d = short_line(True, wires=wires)
    d.run.start_position = 280.0
    d.run.analysis_start, d.run.analysis_end = 300.0, 420.0
    d.validate()
    w = run_batch(d, {}, integrator="explicit", elements=6)
    r = reference_explicit_run(d, elements=6)
    n = r.fc.shape[1]
    scale = np.max(np.abs(r.fc[0]))
    assert w.ok(0) and r.ok(0) and (w.dt, w.nsteps[0]) == (r.dt, r.nsteps[0])
    assert np.max(np.abs(w.fc[0, :n] - r.fc[0])) < 3 * 2.5e-14 * scale
    assert np.max(np.abs(w.wires[0, 0, :, :n] - r.wires[0, 0])) < 3 * 2.5e-14 * scale
    assert ((r.wires[0, 0] > 0).all(axis=0)).sum() > 20


def test_an_overlap_lift_is_a_campaign_axis(tmp_path):
    """The lift at an overlap mast is a design field: a campaign grid over it runs each value in a
    batch of its own, and the crossing moves the overlap's force."""
    d = short_line(True, leaving=[0.0, 0.0, 0.15, 0.5], entering=[0.5, 0.15, 0.0, 0.0])
    d.run.second_analysis = [360.0, 420.0]  # the overlap's middle span, the crossing's
    (tmp_path / "overlap.toml").write_text(design_to_toml(d.validate()))
    (tmp_path / "lifts.toml").write_text(
        """
[campaign]
name = "lifts"
design = "overlap.toml"
chunk = 2

[run]
elements_between_droppers = 2
dt = 1e-3
start_position = 280.0
end_position = 440.0
analysis_start = 300.0
analysis_end = 420.0

[[grid]]
path = "catenary.sections.overlaps[0].leaving_lift[2]"
values = [0.1, 0.25]

[[grid]]
path = "catenary.sections.overlaps[0].entering_lift[1]"
values = [0.1, 0.25]
"""
    )
    out = tmp_path / "out"
    assert main(["sweep", str(tmp_path / "lifts.toml"), "--out", str(out), "--quiet"]) == 0
    t = pq.read_table(out / "table.parquet").to_pydict()
    assert t["status"] == ["ok"] * 4
    assert t["catenary.sections.overlaps[0].leaving_lift[2]"] == [0.1, 0.1, 0.25, 0.25]
    # the crossing's peak over the second analysis section moves with the lifts, value by value
    assert len({round(x, 6) for x in t["second_max_N"]}) == 4 and np.all(np.isfinite(t["second_std_N"]))
    assert np.all(np.isfinite(t["second_uplift_mm"]))  # the second section's masts are recorded too
    assert np.ptp(t["second_max_N"]) > 20.0


def test_a_variant_through_an_overlap_is_the_same_alone_and_in_a_pack():
    """Batch invariance on a line of two sections: each speed of a 16-variant batch, in packs of
    one matrix group and in mixed packs, gives bitwise the forces it gives alone."""
    d = short_line(True)
    d.run.start_position = 280.0
    d.run.analysis_start, d.run.analysis_end = 300.0, 420.0
    d.validate()
    speeds = list(np.linspace(240.0, 300.0, 16))
    batch = run_batch(d, {"speed_kmh": speeds}, elements=2, dt=1e-3, max_steps=2000)
    mixed = run_batch(d, {"speed_kmh": speeds}, elements=2, dt=1e-3, max_steps=2000, mixed=True)
    assert (batch.packing, mixed.packing) == ("group", "mixed")
    for k in (0, 9):
        alone = run_batch(d, {"speed_kmh": [speeds[k]]}, elements=2, dt=1e-3, max_steps=2000)
        n = alone.nrec(0)
        for r in (batch, mixed):
            np.testing.assert_array_equal(r.fc[k, :n], alone.fc[0, :n])
            np.testing.assert_array_equal(r.wires[k, :, :, :n], alone.wires[0, :, :, :n])
