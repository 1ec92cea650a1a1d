"""Each dropper its own stiffness (EA over its own length) and mass (a density times it):
the fixed point of the lengths, and one value for every dropper given dropper by dropper is
today's model bitwise. The kernels against the float64 references with droppers that all differ:
tests/dynamics/test_dynamics.py."""

import copy

import numpy as np
import pytest

from warpcat.design.presets import DROPPER_EA, DROPPER_LINEAR_DENSITY, LINE_55M_MEAN_DROPPER_M, preset
from warpcat.dynamics.batch import run_batch
from warpcat.errors import DesignError
from warpcat.statics.own_droppers import TOLERANCE_M, own_lengths, with_own_droppers


def _own(name: str):
    d = copy.deepcopy(preset(name))
    d.catenary.droppers.axial_stiffness = DROPPER_EA
    d.catenary.droppers.linear_density = DROPPER_LINEAR_DENSITY
    return d


def test_own_lengths_are_the_fixed_point_of_their_stiffness_and_mass():
    d = _own("line-55m")
    r = with_own_droppers(d)
    dd = r.catenary.droppers
    k, m = np.array(dd.stiffness_each), np.array(dd.mass_each)
    assert dd.axial_stiffness is None and dd.linear_density is None and len(k) == len(m) == 180
    ell = own_lengths(d, k, m)  # the static state with these values gives back their lengths
    np.testing.assert_allclose(k * ell, DROPPER_EA, rtol=1e-8)
    np.testing.assert_allclose(m / ell, DROPPER_LINEAR_DENSITY, rtol=1e-8)
    assert np.max(np.abs(DROPPER_EA / k - ell)) < 10 * TOLERANCE_M
    # the droppers differ (short at mid-span, long at the masts) around the mean the preset uses
    assert ell.max() / ell.min() > 1.3
    assert np.mean(ell) == pytest.approx(LINE_55M_MEAN_DROPPER_M, abs=1e-3)
    assert with_own_droppers(r) is r  # nothing left to fill


def test_one_value_given_dropper_by_dropper_is_the_single_value_bitwise():
    for name in ("en50318-2002", "line-55m"):
        d = preset(name)
        e = copy.deepcopy(d)
        nd = d.catenary.layout().n_droppers
        e.catenary.droppers.stiffness_each = [d.catenary.droppers.stiffness] * nd
        e.catenary.droppers.mass_each = [d.catenary.droppers.mass] * nd
        for integrator in ("newmark", "explicit"):
            a = run_batch(d, {"speed_kmh": [250.0, 300.0]}, integrator=integrator, elements=6, max_steps=2000)
            b = run_batch(e, {"speed_kmh": [250.0, 300.0]}, integrator=integrator, elements=6, max_steps=2000)
            assert np.array_equal(a.fc, b.fc) and np.array_equal(a.mast, b.mast), (name, integrator)


def test_per_dropper_stiffness_per_variant_in_a_batch_equals_each_alone():
    """A (nvariant, ndropper) override gives each variant its droppers' own stiffness; the
    batch's variants equal the same designs run alone (and a 1-D override sets every dropper)."""
    d = preset("en50318-2002")
    nd = d.catenary.layout().n_droppers
    rng = np.random.default_rng(1)
    ks = 1e5 * (1.0 + 0.3 * rng.random((3, nd)))
    batch = run_batch(d, {"dropper_stiffness": ks}, elements=6, max_steps=1500)
    for v in range(3):
        e = copy.deepcopy(d)
        e.catenary.droppers.stiffness_each = [float(x) for x in ks[v]]
        alone = run_batch(e, elements=6, max_steps=1500)
        assert np.array_equal(batch.fc[v], alone.fc[0]), v
    one = run_batch(d, {"dropper_stiffness": [1.2e5]}, elements=6, max_steps=1500)
    e = copy.deepcopy(d)
    e.catenary.droppers.stiffness = 1.2e5
    assert np.array_equal(one.fc, run_batch(e, elements=6, max_steps=1500).fc)


def test_bad_per_dropper_values_name_the_field():
    d = _own("en50318-2002")
    nd = d.catenary.layout().n_droppers
    d.catenary.droppers.stiffness_each = [1e5] * nd
    with pytest.raises(DesignError, match="stiffness_each.*give axial_stiffness or stiffness_each"):
        d.validate()
    e = preset("en50318-2002")
    e.catenary.droppers.mass_each = [0.1] * (nd - 1)
    with pytest.raises(DesignError, match=f"mass_each.*one value per dropper of the line: {nd}"):
        e.validate()
    e.catenary.droppers.mass_each = [0.1] * (nd - 1) + [-0.1]
    with pytest.raises(DesignError, match=rf"mass_each\[{nd - 1}\]"):
        e.validate()


def test_a_campaign_cannot_vary_the_single_stiffness_of_droppers_with_their_own(tmp_path):
    from warpcat.campaigns.files import load

    path = tmp_path / "c.toml"
    body = '[campaign]\nname = "c"\ndesign = "{d}"\nsamples = 2\nseed = 1\n\n[[vary]]\npath = "catenary.droppers.{f}"\n'
    body += 'distribution = "uniform"\nlow = 0.1\nhigh = 0.2\n'
    path.write_text(body.format(d="line-55m", f="stiffness"))
    with pytest.raises(DesignError, match="not used.*catenary.droppers.axial_stiffness"):
        load(path)
    path.write_text(body.format(d="line-55m", f="mass"))
    with pytest.raises(DesignError, match="not used.*catenary.droppers.linear_density"):
        load(path)
    path.write_text(body.format(d="en50318-2002", f="mass"))
    assert load(path).name == "c"  # one mass for every dropper: varied as before


def test_the_uplift_following_the_curve_is_set_on_a_line_whose_droppers_are_filled_in():
    from warpcat.design.variants import make_variants
    from warpcat.dynamics.prepare import prepare
    from warpcat.post.statistics import SHIPPED_CRITERIA
    from warpcat.studies import acceptance

    d = preset("line-55m")
    before = d.pantograph.uplift_force
    acceptance.follow_curve(d, SHIPPED_CRITERIA, "ac")
    p = d.pantograph
    assert p.uplift_force != before  # set on the design itself, not on a copy
    curve = SHIPPED_CRITERIA.systems["ac"].mean_force
    own = with_own_droppers(d)
    nd = d.catenary.layout().n_droppers
    v = 320.0
    ov = {"uplift_force": [p.uplift_force], "speed_kmh": [v]}  # the batch adds c v^2 at the variant's speed
    prep = prepare(own, make_variants(own, nd, ov), "newmark", 30)
    # on the curve up to the affine fit's error (two trial uplifts, 100 and 200 N; droppers that
    # slacken make the statics piecewise affine): 138.24 against 138.13 N when written; the
    # preset's own uplift would give 117.5 N
    assert prep.states[0].contact_force[0] == pytest.approx(curve.f0 + curve.c * v**2, abs=0.5)
