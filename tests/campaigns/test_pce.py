"""Sobol indices from a polynomial chaos expansion (warpcat.campaigns.pce, `sampling = "pce"`):
the basis is orthonormal, the indices of a known polynomial and of the Ishigami function come
out, and on a small catenary case the indices agree with a Saltelli estimate at a large base
sample."""

import json
import math
import tomllib

import numpy as np
import pytest
from scipy import stats
from scipy.stats import qmc

from warpcat.campaigns import pce
from warpcat.campaigns.files import parse
from warpcat.cli.main import main
from warpcat.errors import DesignError


def test_the_basis_is_orthonormal_under_its_distribution():
    rng = np.random.default_rng(0)
    v = [pce.Variable("uniform", 0.0, 1.0), pce.Variable("normal", 0.0, 1.0)]
    x = np.column_stack([rng.uniform(size=400_000), rng.normal(size=400_000)])
    alphas = pce.multi_indices(2, 3, 2)
    psi = pce.design_matrix(x, v, alphas)
    gram = psi.T @ psi / len(x)
    assert np.allclose(gram, np.eye(len(alphas)), atol=0.02)
    assert len(pce.multi_indices(4, 3, 2)) == 4 * 3 + 6 * 3  # degrees 1..3 alone, pairs (1,1), (1,2), (2,1)


def test_the_indices_of_a_known_polynomial_come_from_its_coefficients():
    # y = 2 P1(x1) + P1(x1) P1(x2) + 0 x3 in orthonormal Legendre terms: V = 4 + 1
    n = 256
    u = qmc.Sobol(3, scramble=True, rng=np.random.default_rng(2)).random(n)
    v = [pce.Variable("uniform", 0.0, 1.0)] * 3
    p1 = math.sqrt(3) * (2 * u - 1)
    y = 5.0 + 2 * p1[:, 0] + p1[:, 0] * p1[:, 1]
    r = pce.indices(u, y, v, [np.array([0]), np.array([1]), np.array([2]), np.array([0, 1])], bootstrap=20)
    assert r["first"] == pytest.approx([0.8, 0.0, 0.0, 1.0], abs=1e-9)
    assert r["total"] == pytest.approx([1.0, 0.2, 0.0, 1.0], abs=1e-9)
    assert r["mean"] == pytest.approx(5.0) and r["std"] == pytest.approx(math.sqrt(5.0)) and r["loo_error"] < 1e-20


def test_the_ishigami_indices():
    n = 400
    u = qmc.Sobol(3, scramble=True, rng=np.random.default_rng(1)).random(512)[:n]
    x = -math.pi + 2 * math.pi * u
    v = [pce.variable(pce.UNIFORM_PI)] * 3
    r = pce.indices(x, pce.ishigami(x), v, [np.array([j]) for j in range(3)], bootstrap=50)
    first, total = pce.ishigami_indices()
    assert first.tolist() == pytest.approx([0.3139, 0.4424, 0.0], abs=1e-4)
    assert np.max(np.abs(np.array(r["first"]) - first)) < 2e-3
    assert np.max(np.abs(np.array(r["total"]) - total)) < 2e-3
    assert r["loo_error"] < 1e-3 and r["cv_error"] < 1e-3 and r["resolved"]
    for (lo, hi), t in zip(r["total_ci"], total):
        assert lo - 2e-3 <= t <= hi + 2e-3


def test_noise_does_not_resolve():
    # y independent of 40 inputs: the folds see no structure, whatever terms the whole set picks
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 1.0, (256, 40))
    v = [pce.Variable("uniform", 0.0, 1.0)] * 40
    r = pce.indices(x, rng.normal(size=256), v, [np.array([j]) for j in range(40)], degrees=(1, 2), bootstrap=20)
    assert r["cv_error"] > 0.9 and not r["resolved"]


def test_a_distribution_the_expansion_cannot_take_is_refused():
    assert pce.variable(stats.norm(1.0, 2.0)) == pce.Variable("normal", 1.0, 2.0)
    with pytest.raises(ValueError, match="uniform or normal"):
        pce.variable(stats.lognorm(0.5))


BASE = """
[campaign]
name = "p"
design = "en50318-2002"
samples = 64
sampling = "pce"
seed = 3

[[vary]]
path = "run.speed_kmh"
distribution = "uniform"
low = 240.0
high = 260.0
"""


@pytest.mark.parametrize(
    "extra, field, words",
    [
        (
            '[[vary]]\npath = "catenary.contact_wire.tension"\ndistribution = "lognormal"\n'
            "median = 2e4\nsigma = 0.01\n",
            "vary[1].distribution",
            "uniform or normal",
        ),
        ("", None, None),
    ],
)
def test_a_pce_campaign_is_checked_when_read(tmp_path, extra, field, words):
    data = tomllib.loads(BASE + extra)
    if field is None:
        camp = parse(data, tmp_path)
        assert camp.sampling == "pce" and camp.nvariant == 64
        return
    with pytest.raises(DesignError) as e:
        parse(data, tmp_path)
    assert e.value.field == field and words in e.value.allowed
    data = tomllib.loads(BASE)
    data["campaign"]["samples"] = 60
    with pytest.raises(DesignError) as e:
        parse(data, tmp_path)
    assert e.value.field == "campaign.samples"
    data = tomllib.loads(BASE)
    data["campaign"]["nominal"] = True
    with pytest.raises(DesignError) as e:
        parse(data, tmp_path)
    assert e.value.field == "campaign.nominal"


SMALL = """
[campaign]
name = "{name}"
design = "en50318-2002"
samples = {samples}
sampling = "{sampling}"
seed = 7
chunk = 1024

[run]
elements_between_droppers = 2
dt = 5e-4
start_position = 30.0
end_position = 150.0
analysis_start = 60.0
analysis_end = 120.0

[set]
"catenary.n_spans" = 3

[[vary]]
path = "catenary.contact_wire.tension"
distribution = "uniform"
low = 18000.0
high = 22000.0

[[vary]]
path = "catenary.messenger_wire.tension"
distribution = "uniform"
low = 14400.0
high = 17600.0

[[vary]]
path = "run.speed_kmh"
distribution = "uniform"
low = 200.0
high = 280.0
"""


@pytest.mark.slow
def test_the_expansion_agrees_with_saltelli_at_a_large_base_sample(tmp_path):
    """A short line with three inputs: Saltelli at 1 024 base samples (5 120 runs) against the
    expansion of 128 runs; every total index of sigma within the Saltelli interval widened by
    the expansion's own."""
    out = {}
    for name, sampling, samples in (("sal", "saltelli", 1024), ("pce", "pce", 128)):
        f = tmp_path / f"{name}.toml"
        f.write_text(SMALL.format(name=name, sampling=sampling, samples=samples))
        assert main(["sweep", str(f), "--out", str(tmp_path / name), "--quiet"]) == 0
        assert main(["report", str(tmp_path / name), "--results", str(tmp_path / "r")]) == 0
        out[name] = json.loads((tmp_path / "r" / f"campaign-{name}.json").read_text())
    sal = out["sal"]["sobol"]["points"][0]["indices"]["std_N"]
    pc = out["pce"]["pce"]["indices"]["std_N"]
    for t_s, (a, b), t_p, (c, d) in zip(sal["total"], sal["total_ci"], pc["total"], pc["total_ci"]):
        assert max(a, c) - 0.02 <= min(b, d) + 0.02, (t_s, (a, b), t_p, (c, d))
    assert pc["loo_error"] < 0.1 and pc["cv_error"] < 0.1


def test_a_ranking_resolves_on_its_three_largest_totals_and_the_fit():
    total = [0.1, 0.5, 0.3, 0.2, 0.05]
    ci = [[0.0, 0.4], [0.46, 0.54], [0.27, 0.33], [0.16, 0.24], [0.0, 0.1]]
    # the top three are inputs 1, 2 and 3; input 0's wide interval does not count
    assert pce.top_half_width(total, ci) == pytest.approx(0.04)
    assert pce.resolved(0.05, total, ci)
    assert not pce.resolved(pce.RESOLVED_ERROR * 1.01, total, ci)  # the expansion misses too much
    ci[3] = [0.14, 0.26]
    assert pce.top_half_width(total, ci) == pytest.approx(0.06)
    assert not pce.resolved(0.05, total, ci)
