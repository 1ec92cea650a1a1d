"""Several pantographs on one train: the kernels against the float64 references, a lowered
trailing pantograph, superposition where the model is linear, and what a run reports."""

import copy
import json

import numpy as np
import pytest

from warpcat.cli.main import main
from warpcat.design.io import design_from_dict, design_to_toml
from warpcat.design.presets import preset
from warpcat.dynamics.batch import run_batch
from warpcat.errors import DesignError
from warpcat.reference import numpy_explicit as rex
from warpcat.reference.scipy_newmark import reference_run


def train(offsets, base=None):
    """The reference line under len(offsets) copies of its pantograph, offsets [m] behind the first."""
    d = copy.deepcopy(base or preset("en50318-2002"))
    one = d.pantograph
    d.pantograph = None
    d.pantographs = []
    for o in offsets:
        p = copy.deepcopy(one)
        p.offset = o
        d.pantographs.append(p)
    return d.validate()


@pytest.mark.parametrize(
    "offset, steps, measured",
    [
        (40.0, 4000, (6.1e-11, 3.9e-11)),  # the trailing pantograph meets the first one's waves
        (2.5, 2000, (3.4e-11, 3.7e-11)),  # each contact inside the other's response window
    ],
)
def test_two_pantographs_match_the_float64_newmark_reference(offset, steps, measured):
    """Same model, mesh, dt and stopping rule; each pantograph's contact-force record agreed to
    `measured` (relative to its largest value) when this test was written."""
    d = train([0.0, offset])
    dt = 2.5e-4
    w = run_batch(d, {"speed_kmh": [250.0]}, integrator="newmark", elements=15, dt=dt, max_steps=steps)
    r = reference_run(d, speed_kmh=250.0, elements=15, dt=dt, max_steps=steps)
    n = r.nrec(0)
    assert w.nrec(0) == n and w.ok(0) and r.ok(0) and w.npanto == 2 and w.panto.shape[2] == 4
    for q in range(2):
        a, b = w.pantograph(q).fc[0, :n], r.pantograph(q).fc[0, :n]
        assert np.max(np.abs(a - b)) < 3 * measured[q] * np.max(np.abs(b))
    for a, b in ((w.panto[0, :n], r.panto[0, :n]), (w.mast[0, :n], r.mast[0, :n])):
        assert np.max(np.abs(a - b)) <= np.spacing(np.max(np.abs(b)).astype(np.float32))
    # the two forces differ: the second pantograph is a pantograph of its own
    assert np.max(np.abs(w.pantograph(0).fc[0, :n] - w.pantograph(1).fc[0, :n])) > 1.0


def test_two_pantographs_match_the_float64_explicit_reference():
    """Each pantograph's force record agreed to `measured` (relative) when this test was written."""
    measured = (3.6e-13, 4.4e-12)
    d = train([0.0, 40.0])
    d.run.analysis_start, d.run.analysis_end = 80.0, 200.0
    steps = 6000
    w = run_batch(d, integrator="explicit", elements=10, max_steps=steps)
    r = rex.reference_explicit_run(d, elements=10, max_steps=steps)
    n = r.nrec(0)
    assert (w.dt, w.nsteps[0]) == (r.dt, r.nsteps[0]) and w.ok(0) and r.ok(0)
    for q in range(2):
        a, b = w.pantograph(q), r.pantograph(q)
        assert np.max(np.abs(a.fc[0, :n] - b.fc[0, :n])) < 3 * measured[q] * np.max(np.abs(b.fc[0, :n]))
        assert (a.n_analysis[0], a.n_loss[0]) == (b.n_analysis[0], b.n_loss[0]) and a.n_analysis[0] > 0
    assert np.max(np.abs(w.panto[0, :n] - r.panto[0, :n])) <= np.spacing(np.abs(r.panto).max())


@pytest.mark.parametrize("integrator", ["newmark", "explicit"])
def test_a_lowered_trailing_pantograph_leaves_the_first_bitwise(integrator):
    """A second pantograph with no uplift and no contact stiffness (lowered) changes nothing of
    the first's run: the same start, the same force to the last bit."""
    one = preset("en50318-2002")
    one.run.start_position = 230.0
    two = train([0.0, 200.0], one)
    two.pantographs[1].uplift_force = two.pantographs[1].contact_stiffness = 0.0
    two.validate()
    kw = dict(integrator=integrator, elements=6, max_steps=6000, dt=5e-4 if integrator == "newmark" else None)
    kw["whole"] = True  # the train's answer is complete later (its last pantograph runs 200 m behind)
    a, b = run_batch(one, **kw), run_batch(two, **kw)
    assert np.array_equal(a.fc, b.pantograph(0).fc) and np.array_equal(a.mast, b.mast)
    assert np.array_equal(a.static_contact_force, b.static_contact_force)
    assert np.all(b.pantograph(1).fc == 0.0)


def test_superposition_of_the_uplifts_where_the_model_is_linear():
    """At 60 km/h with 60-80 N uplifts no dropper slackens and no contact opens, so the forces
    are affine in the two uplifts: F(a, a) + F(b, b) = F(a, b) + F(b, a), to round-off (measured
    1.3e-11 relative over the whole run). With 140 N the nearest droppers slacken and the same
    identity misses by 15 % (checked when this test was written), so it tests the coupling."""
    d = train([0.0, 40.0])
    up = [[60.0, 60.0], [80.0, 80.0], [60.0, 80.0], [80.0, 60.0]]
    r = run_batch(d, {"uplift_force": up, "speed_kmh": [60.0] * 4}, integrator="newmark", elements=6, dt=1e-3)
    fc = r.train["fc"]
    assert np.all(r.status == 0) and fc.min() > 20.0  # contact closed throughout
    residual = fc[0] + fc[1] - fc[2] - fc[3]
    assert np.max(np.abs(residual)) < 1e-9 * np.max(fc)
    # and the first pantograph feels the second's uplift (the coupling is not zero)
    assert np.max(np.abs(fc[2, 0] - fc[0, 0])) > 1e-3


def test_run_json_lists_every_pantograph(tmp_path, capsys):
    f = tmp_path / "two.toml"
    f.write_text(design_to_toml(train([0.0, 200.0])))
    assert main(["run", "--design", str(f), "--json", "--elements", "4", "--dt", "1e-3"]) == 0
    out = json.loads(capsys.readouterr().out)
    p = out["pantographs"]
    assert [e["offset_m"] for e in p] == [0.0, 200.0]
    for key in ("mean_N", "std_N", "stat_max_N", "stat_min_N", "max_N", "min_N", "uplift_mm", "contact_loss_pct"):
        assert p[0][key] == out[key]  # the top level stays the first pantograph's
        assert isinstance(p[1][key], float)
    assert p[1]["mean_N"] != p[0]["mean_N"] and p[1]["uplift_mm"] == p[0]["uplift_mm"]  # uplift: the train's
    s = p[1]["spectrum"]
    assert s["integral_N2"] == pytest.approx(s["variance_N2"], rel=0.05)


@pytest.mark.parametrize(
    "edit, field, words",
    [
        (lambda d: d["pantographs"][0].__setitem__("offset", 5.0), "pantographs[0].offset", "behind the first"),
        (lambda d: d["pantographs"][1].__setitem__("offset", 0.0), "pantographs[1].offset", "larger than"),
        (lambda d: d.__setitem__("pantograph", d["pantographs"][0]), "pantographs", "not both"),
        (lambda d: d["pantographs"][1].__setitem__("offset", 560.0), "run.start_position", "behind the first"),
        (lambda d: d["pantographs"][0].__setitem__("uplift_force", 0.0), "pantographs[0].uplift_force", "> 0"),
    ],
)
def test_bad_trains_are_refused_by_field(edit, field, words):
    import tomllib

    data = tomllib.loads(design_to_toml(train([0.0, 200.0])))
    edit(data)
    with pytest.raises(DesignError) as e:
        design_from_dict(data)
    assert e.value.field == field and words in str(e.value)


def test_a_campaign_varies_the_spacing_and_a_trailing_pantograph(tmp_path):
    from warpcat.campaigns.files import load

    design = tmp_path / "two.toml"
    design.write_text(design_to_toml(train([0.0, 200.0])))
    camp = tmp_path / "c.toml"
    camp.write_text(
        f'[campaign]\nname = "train"\ndesign = "{design}"\n'
        "[run]\nelements_between_droppers = 4\ndt = 1e-3\n"
        '[[grid]]\npath = "pantographs[1].offset"\nvalues = [150.0, 200.0]\n'
        '[[grid]]\npath = "pantographs[1].uplift_force"\nvalues = [100.0, 140.0]\n'
    )
    c = load(camp)
    table = c.table()
    chunks = c.chunks(table)
    assert c.nvariant == 4 and len(chunks) == 2  # the spacing splits the batches, the uplift does not
    job = c.job(chunks[0], table)
    assert job.overrides["uplift_force"].shape == (2, 2)
    assert list(job.overrides["uplift_force"][:, 1]) == [100.0, 140.0]
    assert job.design.pantographs[1].offset == 150.0
