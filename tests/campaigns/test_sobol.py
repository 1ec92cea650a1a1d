"""Sobol indices: the estimators on the Ishigami function (known indices, and scipy's), grouped
inputs, and a Saltelli campaign on a catenary."""

import math

import numpy as np
import pytest
from scipy import stats

from warpcat.campaigns import sobol
from warpcat.cli.main import main

# Ishigami, a = 7, b = 0.1, inputs uniform on [-pi, pi]: known first-order and total indices
A_, B_ = 7.0, 0.1
VAR = A_**2 / 8 + B_ * math.pi**4 / 5 + B_**2 * math.pi**8 / 18 + 0.5
S1 = (0.5 * (1 + B_ * math.pi**4 / 5) ** 2 / VAR, A_**2 / 8 / VAR, 0.0)
S13 = B_**2 * math.pi**8 * (1 / 18 - 1 / 50) / VAR
ST = (S1[0] + S13, S1[1], S13)


def ishigami(x):
    return np.sin(x[0]) + A_ * np.sin(x[1]) ** 2 + B_ * x[2] ** 4 * np.sin(x[0])


class _In:
    def __init__(self, path, per=None, group=None):
        self.path, self.per, self.group = path, per, group


def _run(groups, n=2**13, seed=4):
    u = sobol.plan(seed, n, [1, 1, 1], groups)
    x = np.stack([stats.uniform(-math.pi, 2 * math.pi).ppf(c[:, 0]) for c in u])
    return ishigami(x)


def test_the_estimators_recover_the_ishigami_indices_and_agree_with_scipy():
    vary = [_In("x1"), _In("x2"), _In("x3")]
    g = sobol.groups(vary, None)
    n = 2**13
    y = _run(g, n)
    ix = sobol.indices(y, n, 3, bootstrap=200)
    np.testing.assert_allclose(ix["first"], S1, atol=0.03)
    np.testing.assert_allclose(ix["total"], ST, atol=0.03)
    for k in range(3):  # the intervals hold the known values
        assert ix["first_ci"][k][0] <= S1[k] <= ix["first_ci"][k][1]
        assert ix["total_ci"][k][0] <= ST[k] <= ix["total_ci"][k][1]
    res = stats.sobol_indices(
        func={"f_A": y[None, :n], "f_B": y[None, n : 2 * n], "f_AB": y[2 * n :].reshape(3, 1, n)}, n=n
    )
    np.testing.assert_allclose(ix["first"], np.ravel(res.first_order), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ix["total"], np.ravel(res.total_order), rtol=1e-12, atol=1e-15)


def test_a_group_of_inputs_has_the_indices_of_their_union():
    """x1 and x3 as one group: its first-order index is S1 + S3 + S13, its total 1 - S2."""
    g = [sobol.InputGroup("x1 and x3", 0, (0,)), sobol.InputGroup("x2", 1, (0,))]
    # the group takes x1 and x3 from B together: a plan over two inputs, the first 2-wide
    n = 2**13
    u = sobol.plan(5, n, [2, 1], [sobol.InputGroup("x1 and x3", 0, (0, 1)), g[1]])
    x = np.stack([stats.uniform(-math.pi, 2 * math.pi).ppf(c) for c in (u[0][:, 0], u[1][:, 0], u[0][:, 1])])
    ix = sobol.indices(ishigami(x), n, 2, bootstrap=100)
    assert ix["first"][0] == pytest.approx(S1[0] + S13, abs=0.03)
    assert ix["total"][0] == pytest.approx(1 - S1[1], abs=0.03)
    assert ix["first"][1] == pytest.approx(S1[1], abs=0.03)


def test_per_dropper_groups_by_span_and_by_position():
    span = np.repeat(np.arange(3), 4)
    by_span = sobol.groups([_In("e", per="dropper", group="span")], span)
    assert [g.columns for g in by_span] == [(0, 1, 2, 3), (4, 5, 6, 7), (8, 9, 10, 11)]
    by_pos = sobol.groups([_In("e", per="dropper", group="position")], span)
    assert [g.columns for g in by_pos] == [(0, 4, 8), (1, 5, 9), (2, 6, 10), (3, 7, 11)]
    assert sobol.groups([_In("e", per="dropper")], span)[0].columns == tuple(range(12))


LINE = """[run]
elements_between_droppers = 2
dt = 5e-4
start_position = 30.0
end_position = 150.0
analysis_start = 60.0
analysis_end = 120.0

[set]
"catenary.n_spans" = 3
"""
"""A 3-span line on a coarse mesh (as tests/campaigns/test_sweep.py's): a run in a fraction of a second."""

SALTELLI = """
[campaign]
name = "sobol"
design = "en50318-2002"
samples = 16
sampling = "saltelli"
seed = 3
chunk = 256

{line}
[[vary]]
path = "catenary.contact_wire.tension"
distribution = "uniform"
low = 18000.0
high = 22000.0

[[vary]]
path = "run.speed_kmh"
distribution = "uniform"
low = 200.0
high = 260.0

[[vary]]
path = "catenary.droppers.length_error"
per = "dropper"
group = "span"
distribution = "normal"
std = 0.005
""".replace("{line}", LINE)


def test_a_saltelli_campaign_reports_the_indices_of_its_groups(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(SALTELLI)
    out = tmp_path / "out"
    assert main(["sweep", str(f), "--out", str(out), "--yes"]) == 0
    assert main(["report", str(out)]) == 0
    capsys.readouterr()
    md = (out / "report.md").read_text()
    assert "**Sobol indices** (16 base samples, 112 runs a grid point" in md
    for name in ("catenary.contact_wire.tension", "run.speed_kmh", "length_error, span 1", "length_error, span 3"):
        assert name in md
    # 16 base samples cannot rank: each statistic says so, with its widest top-3 half-width
    assert md.count("**the ranking does not resolve** (a top-3 interval is ±") >= 5
    assert (out / "plots" / "sobol_sigma_over_fm.png").stat().st_size > 1000
    bad = tmp_path / "bad.toml"
    bad.write_text(SALTELLI.replace('group = "span"', 'group = "mast"'))
    assert main(["sweep", str(bad), "--plan"]) == 2
    assert "group = 'mast'" in capsys.readouterr().err


TWO = """
[campaign]
name = "two"
design = "en50318-2002"
samples = 128
sampling = "saltelli"
seed = 9
chunk = 1024

{line}
[[vary]]
path = "catenary.contact_wire.tension"
distribution = "uniform"
low = 18000.0
high = 22000.0

[[vary]]
path = "run.speed_kmh"
distribution = "uniform"
low = 200.0
high = 240.0
""".replace("{line}", LINE)


def test_saltelli_on_a_catenary_agrees_with_a_brute_force_estimate(tmp_path):
    """Two inputs, tension and speed, on a small line: the campaign's indices of sigma against
    Gauss-Legendre quadrature of the same model on a 12 x 12 grid (V = Var y, V_i = Var E[y|x_i];
    S_i = V_i / V, ST_1 = 1 - V_2 / V), inside the 95 % bootstrap intervals. Measured when this
    test was written: brute force S 0.359, 0.498 and ST 0.502, 0.641; Saltelli S 0.425 [0.26,
    0.59], 0.547 [0.37, 0.73] and ST 0.508 [0.38, 0.66], 0.642 [0.50, 0.82]."""
    from warpcat.campaigns import runner as sw
    from warpcat.campaigns.report import summarize
    from warpcat.design.presets import preset
    from warpcat.dynamics.batch import run_batch
    from warpcat.post import en50318 as en

    f = tmp_path / "two.toml"
    f.write_text(TWO)
    sw.sweep(f, tmp_path / "out", progress=False)
    data, _, _ = summarize(tmp_path / "out")
    ix = data["sobol"]["points"][0]["indices"]["std_N"]

    d = preset("en50318-2002")
    d.catenary.n_spans = 3
    r = d.run
    r.start_position, r.end_position, r.analysis_start, r.analysis_end = 30.0, 150.0, 60.0, 120.0
    nodes, w = np.polynomial.legendre.leggauss(12)
    w = w / 2  # weights of the uniform distribution on [-1, 1]
    tension = 20000.0 + 2000.0 * nodes
    speed = 220.0 + 20.0 * nodes
    T, V = np.meshgrid(tension, speed, indexing="ij")
    res = run_batch(d, {"cw_tension": T.ravel(), "speed_kmh": V.ravel()}, elements=2, dt=5e-4)
    y = np.array([en.run_statistics(res, k)["std_N"] for k in range(res.nvariant)]).reshape(12, 12)
    mean = w @ y @ w
    var = w @ (y**2) @ w - mean**2
    v_tension = w @ (y @ w) ** 2 - mean**2
    v_speed = w @ (w @ y) ** 2 - mean**2
    brute_first = (v_tension / var, v_speed / var)
    brute_total = (1 - v_speed / var, 1 - v_tension / var)
    for k in range(2):
        lo, hi = ix["first_ci"][k]
        assert lo <= brute_first[k] <= hi, (k, brute_first[k], ix["first_ci"][k])
        lo, hi = ix["total_ci"][k]
        assert lo <= brute_total[k] <= hi, (k, brute_total[k], ix["total_ci"][k])
    assert max(brute_total) > 0.3  # not a trivial case: an input that matters
