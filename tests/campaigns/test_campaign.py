"""Campaign files: expansion, sampling, and the refusals of bad files (no simulation here)."""

import tomllib

import numpy as np
import pytest

from warpcat.campaigns import files as cp
from warpcat.design.paths import LENGTH_ERROR
from warpcat.errors import DesignError

BASE = """
[campaign]
name = "t"
design = "en50318-2002"
"""


def parse(text: str) -> cp.Campaign:
    camp = cp.parse(tomllib.loads(text))
    camp.check_variants()
    return camp


def test_a_grid_is_the_full_factorial_of_its_axes_in_file_order():
    camp = parse(
        BASE
        + """
[[grid]]
path = "catenary.contact_wire.tension"
start = 15000.0
stop = 27000.0
step = 2000.0
[[grid]]
path = "run.speed_kmh"
values = [200, 250, 300]
[[grid]]
path = "pantograph.stages[0].mass"
start = 6.0
stop = 8.0
num = 3
"""
    )
    t = camp.table()
    assert camp.nvariant == 7 * 3 * 3 == len(t["variant"])
    assert list(t["catenary.contact_wire.tension"][:9]) == [15000.0] * 9
    assert list(t["run.speed_kmh"][:3]) == [200.0] * 3 and list(t["pantograph.stages[0].mass"][:3]) == [6.0, 7.0, 8.0]
    assert t["catenary.contact_wire.tension"][-1] == 27000.0 and t["run.speed_kmh"][-1] == 300.0
    # every combination once
    combos = {
        (a, b, c)
        for a, b, c in zip(t["catenary.contact_wire.tension"], t["run.speed_kmh"], t["pantograph.stages[0].mass"])
    }
    assert len(combos) == camp.nvariant


def test_apply_add_and_relative_work_from_the_base_value():
    camp = parse(
        BASE
        + """
[[grid]]
path = "catenary.messenger_wire.tension"
values = [-0.1, 0.0, 0.1]
apply = "relative"
[[grid]]
path = "pantograph.uplift_force"
values = [-20.0, 0.0]
apply = "add"
"""
    )
    t = camp.table()
    assert np.allclose(np.unique(t["catenary.messenger_wire.tension"]), [14400.0, 16000.0, 17600.0])
    assert set(t["pantograph.uplift_force"]) == {100.0, 120.0}


MC = (
    BASE
    + """
samples = {n}
seed = {seed}
sampling = "{method}"

[[vary]]
path = "catenary.droppers.length_error"
per = "dropper"
distribution = "normal"
std = 0.005

[[vary]]
path = "catenary.contact_wire.tension"
apply = "relative"
distribution = "uniform"
low = -0.02
high = 0.02
"""
)


def test_monte_carlo_draws_are_keyed_by_seed_and_sample():
    a = parse(MC.format(n=16, seed=7, method="random")).table()
    b = parse(MC.format(n=16, seed=7, method="random")).table()
    c = parse(MC.format(n=32, seed=7, method="random")).table()
    d = parse(MC.format(n=16, seed=8, method="random")).table()
    err = a[LENGTH_ERROR]
    assert err.shape == (16, 90)  # one draw per dropper of the 10-span line
    assert np.array_equal(err, b[LENGTH_ERROR])
    assert np.array_equal(err, c[LENGTH_ERROR][:16])  # more samples keep the first ones
    assert not np.any(err == d[LENGTH_ERROR])
    # droppers drawn independently, and the tension within its +-2 %
    assert len(np.unique(err)) == err.size
    t = a["catenary.contact_wire.tension"]
    assert np.all((t >= 19600.0) & (t <= 20400.0)) and len(np.unique(t)) == 16


def test_draws_follow_their_distributions():
    camp = parse(
        BASE
        + """
samples = 4000
seed = 1
[[vary]]
path = "catenary.droppers.length_error"
distribution = "normal"
mean = 0.001
std = 0.005
[[vary]]
path = "pantograph.contact_stiffness"
distribution = "truncnorm"
mean = 50000.0
std = 10000.0
low = 45000.0
high = 70000.0
[[vary]]
path = "pantograph.stages[1].damping"
distribution = "lognormal"
median = 90.0
sigma = 0.2
"""
    )
    t = camp.table()
    e = t[LENGTH_ERROR]
    assert e.ndim == 1  # without per = "dropper", one error shared by every dropper
    assert abs(np.mean(e) - 0.001) < 4 * 0.005 / np.sqrt(4000) and abs(np.std(e) / 0.005 - 1) < 0.05
    k = t["pantograph.contact_stiffness"]
    assert k.min() >= 45000.0 and k.max() <= 70000.0
    assert abs(np.median(t["pantograph.stages[1].damping"]) / 90.0 - 1) < 0.02


def test_latin_hypercube_fills_every_stratum_and_sobol_needs_a_power_of_two():
    t = parse(MC.format(n=64, seed=3, method="lhs")).table()
    u = (t["catenary.contact_wire.tension"] / 20000.0 - 1 + 0.02) / 0.04  # back to (0, 1)
    assert sorted(np.floor(u * 64).astype(int)) == list(range(64))
    t = parse(MC.format(n=64, seed=3, method="sobol")).table()
    assert t[LENGTH_ERROR].shape == (64, 90)
    with pytest.raises(DesignError, match="campaign.samples.*power of 2"):
        parse(MC.format(n=100, seed=3, method="sobol"))


def test_nominal_adds_the_unperturbed_sample_zero():
    camp = parse(
        MC.format(n=4, seed=1, method="random").replace('sampling = "random"', 'sampling = "random"\nnominal = true')
    )
    t = camp.table()
    assert camp.nvariant == 5
    assert np.all(t[LENGTH_ERROR][0] == 0.0) and t["catenary.contact_wire.tension"][0] == 20000.0
    plain = parse(MC.format(n=4, seed=1, method="random")).table()
    assert np.array_equal(t[LENGTH_ERROR][1:], plain[LENGTH_ERROR])


def test_chunks_keep_mesh_changing_fields_apart_and_matrix_groups_together():
    camp = parse(
        BASE
        + """
chunk = 4
[[grid]]
path = "catenary.span_length"
values = [58.0, 60.0]
[[grid]]
path = "run.speed_kmh"
values = [200, 220, 240]
[[grid]]
path = "catenary.contact_wire.tension"
values = [18000.0, 20000.0]
"""
    )
    t = camp.table()
    chunks = camp.chunks(t)
    assert sorted(np.concatenate([c.variants for c in chunks]).tolist()) == list(range(12))
    for c in chunks:
        assert len(c.variants) <= 4 and len(set(t["catenary.span_length"][c.variants])) == 1
    first = chunks[0].variants  # sorted by tension inside a span length
    assert list(t["catenary.contact_wire.tension"][first]) == [18000.0, 18000.0, 18000.0, 20000.0]
    job = camp.job(chunks[0], t)
    assert job.design.catenary.span_length == 58.0
    assert sorted(job.overrides) == ["cw_tension", "speed_kmh"]


@pytest.mark.parametrize(
    "text, key",
    [
        (BASE + "[camp]\nx = 1\n", "camp"),
        (BASE.replace('design = "en50318-2002"', 'design = "en50318-2002"\nsamplez = 4'), "campaign.samplez"),
        (BASE + '[[grid]]\npath = "catenary.contact_wire.tensoin"\nvalues = [1.0]\n', "grid[0].path"),
        (BASE + "[run]\nspeed = 250.0\n", "run.speed"),
        (
            BASE + '[[grid]]\npath = "catenary.contact_wire.tension"\nvalues = [20000.0, -5.0]\n',
            "catenary.contact_wire.tension",
        ),
        (BASE + '[[grid]]\npath = "run.speed_kmh"\nvalues = [250.0, 450.0]\n', "run.speed_kmh"),
        (
            BASE
            + 'samples = 4\nseed = 1\n[[vary]]\npath = "pantograph.uplift_force"\ndistribution = "normal"\nstd = 0.0\n',
            "vary[0].std",
        ),
        (
            BASE + 'samples = 4\nseed = 1\n[[vary]]\npath = "pantograph.uplift_force"\ndistribution = "uniform"\n'
            "low = 130.0\nhigh = 110.0\n",
            "vary[0].high",
        ),
        (
            BASE
            + 'samples = 4\nseed = 1\n[[vary]]\npath = "pantograph.uplift_force"\ndistribution = "gauss"\nstd = 1.0\n',
            "vary[0].distribution",
        ),
        (
            BASE
            + 'samples = 4\nseed = 1\n[[vary]]\npath = "pantograph.uplift_force"\ndistribution = "normal"\nsd = 1.0\n',
            "vary[0].sd",
        ),
        (
            BASE + 'samples = 4\nseed = 1\n[[vary]]\npath = "pantograph.uplift_force"\nper = "dropper"\n'
            'distribution = "normal"\nstd = 1.0\n',
            "vary[0].per",
        ),
        (
            BASE + 'samples = 4\n[[vary]]\npath = "pantograph.uplift_force"\ndistribution = "normal"\nstd = 1.0\n',
            "campaign.seed",
        ),
        (BASE + "samples = 4\n", "campaign.samples"),
        # a normal draw of the uplift can reach zero: refused before anything runs, naming the key
        (
            BASE + 'samples = 2000\nseed = 1\n[[vary]]\npath = "pantograph.uplift_force"\ndistribution = "normal"\n'
            "mean = 120.0\nstd = 40.0\n",
            "pantograph.uplift_force",
        ),
        (
            BASE + 'samples = 4\nseed = 1\n[[vary]]\npath = "catenary.droppers.length_error"\ndistribution = "normal"\n'
            "std = 2.0\n",
            LENGTH_ERROR,
        ),
        (
            BASE
            + '[[grid]]\npath = "run.speed_kmh"\nvalues = [250.0]\n'
            + '[[grid]]\npath = "run.speed_kmh"\nvalues = [300.0]\n',
            "grid[1].path",
        ),
        (BASE.replace('"en50318-2002"', '"nowhere.toml"'), "campaign.design"),
        (BASE + '[set]\n"catenary.n_spans" = 0\n', "set.catenary.n_spans"),
    ],
)
def test_bad_campaign_files_are_refused_naming_the_key(text, key):
    with pytest.raises(DesignError) as e:
        parse(text)
    assert e.value.field == key, str(e.value)


def test_a_misspelt_path_gets_the_nearest_name():
    with pytest.raises(DesignError, match="did you mean 'pantograph.stages\\[0\\].mass'"):
        parse(BASE + '[[grid]]\npath = "pantograph.stage[0].mass"\nvalues = [7.0]\n')


def test_the_shipped_campaigns_load():
    sizes = {}
    for name in ("speed_tension", "dropper_tolerance_mc", "en50318"):
        camp = cp.load(f"sweeps/{name}.toml")
        sizes[name] = camp.nvariant
    assert sizes == {"speed_tension": 13 * 18, "dropper_tolerance_mc": 1024, "en50318": 2}
    mc = cp.load("sweeps/dropper_tolerance_mc.toml")
    assert mc.table()[LENGTH_ERROR].shape == (1024, 90)
