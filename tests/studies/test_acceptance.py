"""Verdicts: a mean force that follows the speed, `warpcat assess`, the probability of
non-compliance of a campaign and the statistics one run does not decide."""

import copy
import json

import numpy as np
import pytest

from warpcat.campaigns import compliance
from warpcat.cli.main import main
from warpcat.design.io import design_to_toml
from warpcat.design.presets import preset
from warpcat.design.sections import Sections
from warpcat.design.variants import make_variants
from warpcat.dynamics.batch import run_batch
from warpcat.errors import DesignError
from warpcat.post import en50318 as en
from warpcat.post import spread
from warpcat.post.statistics import SHIPPED_CRITERIA
from warpcat.studies import acceptance


def short(d):
    """A 3-span piece of the reference line: runs in seconds."""
    d = copy.deepcopy(d)
    d.catenary.n_spans = 3
    r = d.run
    r.start_position, r.end_position, r.analysis_start, r.analysis_end = 30.0, 150.0, 60.0, 120.0
    return d


COARSE = {"elements": 2, "dt": 5e-4}


def test_the_uplift_follows_f0_plus_c_v_squared_and_the_mean_force_follows_it():
    d = short(preset("en50318-2002"))
    d.pantograph.uplift_force, d.pantograph.uplift_speed_coefficient = 90.0, 0.00047
    var = make_variants(d, d.catenary.layout().n_droppers, {"speed_kmh": [150.0, 250.0, 320.0]})
    assert var.values["uplift_force"][:, 0].tolist() == pytest.approx([90 + 0.00047 * v**2 for v in (150, 250, 320)])
    assert var.design_values["uplift_force"][0, 0] == pytest.approx(90 + 0.00047 * 250**2)  # the design's speed
    r = run_batch(d, {"speed_kmh": [150.0, 320.0]}, **COARSE)
    # the roof spring takes a share of the uplift: the static contact force is affine in it
    static = r.static_contact_force
    assert static[1] / static[0] == pytest.approx((90 + 0.00047 * 320**2) / (90 + 0.00047 * 150**2), rel=1e-6)
    # the speed term is only the uplift's value: the run equals one with that constant uplift
    same = short(preset("en50318-2002"))
    same.pantograph.uplift_force = 90.0 + 0.00047 * 320.0**2
    const = run_batch(same, {"speed_kmh": [320.0]}, **COARSE)
    assert np.array_equal(const.fc[0, : const.nrec(0)], r.fc[1, : r.nrec(1)])
    # a constant uplift is unchanged: the same arrays as before the coefficient existed
    plain = short(preset("en50318-2002"))
    assert make_variants(plain, 90).values["uplift_force"].tolist() == [[120.0]]


def test_a_speed_dependent_uplift_holds_batch_invariance():
    d = short(preset("en50318-2002"))
    d.pantograph.uplift_speed_coefficient = 0.0004
    speeds = [210.0, 260.0, 300.0]
    batch = run_batch(d, {"speed_kmh": speeds}, **COARSE)
    for v in (0, 2):
        alone = run_batch(d, {"speed_kmh": speeds[v : v + 1]}, **COARSE)
        n = alone.nrec(0)
        assert np.array_equal(alone.fc[0, :n], batch.fc[v, :n])
        assert en.run_statistics(alone, 0) == en.run_statistics(batch, v)


def test_a_lowered_pantograph_has_no_speed_term():
    d = preset("line-55m-double")
    d.pantographs[1].uplift_force, d.pantographs[1].contact_stiffness = 0.0, 0.0
    d.pantographs[1].uplift_speed_coefficient = 0.001
    with pytest.raises(DesignError) as e:
        d.validate()
    assert e.value.field == "pantographs[1].uplift_speed_coefficient"


def test_assess_checks_one_and_two_pantographs_against_the_table():
    d = preset("en50318-2002")
    d.catenary.steady_arm.uplift_space = 0.2
    data = acceptance.assess(d, SHIPPED_CRITERIA, "ac", 250.0, [200.0], source="en50318-2002", repeats=1, **{})
    assert [c["kind"] for c in data["cases"]] == ["single", "multiple"]
    assert data["cases"][1]["offsets_m"] == [0.0, 200.0]
    for c in data["cases"]:
        run = c["runs"][0]
        assert run["ran"] and run["speed_kmh"] == 250.0
        for p in run["pantographs"]:
            # the static contact force on the AC curve (the uplift above it by the roof spring's share)
            assert p["static_contact_force_N"] == pytest.approx(90 + 0.00047 * 250**2, rel=1e-6)
            assert p["uplift_N"] > p["static_contact_force_N"]
            rows = {r["id"]: r for r in p["criteria"]}
            s = rows["sigma_max"]
            assert s["value"] == pytest.approx(p["statistics"]["std_N"] / p["statistics"]["mean_N"])
            assert s["pass"] == (s["value"] <= 0.3) and s["margin"] == pytest.approx(0.3 - s["value"])
            assert rows["mean_force"]["limit"] == pytest.approx(90 + 0.00047 * 250**2)
        ids = {r["id"] for r in run["pantographs"][0]["criteria"]}
        assert ("steady_arm_uplift" in ids) == (c["kind"] == "multiple")
    up = {r["id"]: r for r in data["cases"][1]["runs"][0]["pantographs"][1]["criteria"]}["steady_arm_uplift"]
    assert up["limit"] == pytest.approx(100.0) and up["pass"] == (up["value"] <= 100.0)
    failing = [c["case"] for c in data["cases"] if any(_fails(r) for r in c["runs"])]
    assert data["passed"] == (not failing) and data["failed_cases"] == failing
    text = acceptance.render(data)
    assert "two pantographs 200 m apart" in text and "P2 verdict" in text and "measurement only" in text


def _fails(run):
    return any(r["pass"] is False and r["binding"] for p in run["pantographs"] for r in p["criteria"])


def test_assess_on_the_command_line(capsys, tmp_path):
    args = ["assess", "--preset", "en50318-2002", "--line-speed", "250", "--elements", "2", "--dt", "5e-4"]
    code = main(args + ["--spacing", "--json", "--strict", "--repeats", "1"])
    data = json.loads(capsys.readouterr().out)
    assert len(data["cases"]) == 1 and code == (0 if data["passed"] else 1)
    bad = tmp_path / "bad.toml"
    bad.write_text('[[criterion]]\nid = "x"\nstatistic = "sigma"\nop = "<"\nlimit = 1.0\n')
    assert main(args + ["--criteria", str(bad)]) == 2
    assert "criterion[0].statistic" in capsys.readouterr().err


def test_one_run_decides_the_reference_line_but_not_a_pantograph_that_loses_contact():
    # the reference line at 250 km/h: the perturbed runs agree to round-off
    d = short(preset("en50318-2002"))
    r = run_batch(d, {"speed_kmh": spread.speeds(250.0, 4)}, **COARSE)
    t = spread.spread(spread.repeat_statistics(r, 0), {"std_N": 0.075, "max_N": 0.64})
    assert t["std_N"]["spread"] < 1e-6 and t["max_N"]["spread"] < 1e-5
    assert t["std_N"]["decided"] and t["max_N"]["decided"] and t["mean_N"]["decided"] is None
    # line-55m-double at 300 km/h: the trailing pantograph loses contact and its extremes scatter
    d = preset("line-55m-double")
    r = run_batch(d, {"speed_kmh": spread.speeds(300.0, 4)}, elements=4, dt=5e-4)
    lead, trail = (spread.spread(spread.repeat_statistics(r, q), {"max_N": 0.64}) for q in (0, 1))
    assert trail["contact_loss_pct"]["mean"] > 0
    assert trail["max_N"]["spread"] > 1.0 and trail["max_N"]["decided"] is False
    assert spread.undecided(trail) == ["max_N"]


def test_the_probability_of_non_compliance_has_exact_intervals():
    lo, hi = compliance.interval(0, 16)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 16))  # Clopper-Pearson at k = 0
    lo, hi = compliance.interval(8, 16)
    assert lo < 0.5 < hi and lo == pytest.approx(1 - hi)
    rng = np.random.default_rng(4)
    x = rng.uniform(0, 1, 400)
    fails = x > np.quantile(x, 0.75)  # the top quarter of the draws fails, the rest passes
    d = compliance.drivers(fails, {"x": x, "noise": rng.normal(size=400)})
    assert d[0]["input"] == "x" and d[0]["shares"] == [0.0, 0.0, 0.0, 1.0] and d[0]["p"] < 1e-10
    assert d[1]["p"] > 1e-3 and d[0]["tested"] == 2


def test_run_repeats_itself_on_request(capsys):
    args = ["run", "--preset", "en50318-2002", "--speed", "250", "--elements", "2", "--dt", "5e-4"]
    assert main(args + ["--repeats", "2"]) == 0
    out = capsys.readouterr().out
    assert "2 runs, the speed off by k x 1e-09 relative" in out and "decided by one run" in out
    assert main(args + ["--repeats", "2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)  # one JSON object, the spread inside it
    # the whole reference line decides sigma: its spread is inside its stated uncertainty (0.075 N)
    assert data["repeats"]["runs"] == 2 and data["repeats"]["spread"][0]["std_N"]["decided"] is True
    assert main(args + ["--repeats", "0"]) == 2
    assert "--repeats" in capsys.readouterr().err


def overlap_line():
    """The reference line's 13 spans as two sections of 8 joined by a 3-span overlap over
    300-480 m, the pantograph from 280 m through the crossing (mid-span of 360-420 m) to 440 m;
    the second analysis section over the crossing's span."""
    d = preset("en50318-2002")
    d.catenary.n_spans = 13
    d.catenary.sections = Sections(starts=[0, 5], ends=[8, 13])
    r = d.run
    r.start_position, r.end_position, r.analysis_start, r.analysis_end = 280.0, 440.0, 300.0, 420.0
    r.second_analysis = [360.0, 420.0]
    return d.validate()


def test_assess_judges_the_second_analysis_section_by_the_same_criteria():
    d = overlap_line()
    data = acceptance.assess(
        d, SHIPPED_CRITERIA, "ac", 250.0, [], uplift="design", source="overlap", repeats=2, always_repeat=True
    )
    (case,) = data["cases"]
    run = next(r for r in case["runs"] if r["speed_kmh"] == 250.0)
    (p,) = run["pantographs"]
    assert p["second"]["range_m"] == [360.0, 420.0]
    # the second section's statistics are those of its window of the same run
    again = en.section_statistics(run_batch(d, {"speed_kmh": [250.0]}), 0, 360.0, 420.0)
    assert p["second"]["statistics"]["max_N"] == again["max_N"]
    assert p["second"]["statistics"]["std_N"] != p["statistics"]["std_N"]
    assert [r["id"] for r in p["second"]["criteria"]] == [r["id"] for r in p["criteria"]]
    # the repeats spread both sections; no study states this line's uncertainty, so neither is decided
    rep = case["repeats"]["pantographs"][0]
    assert set(rep["second"]["spread"]) >= {"max_N", "std_N"} and rep["second"]["spread"]["max_N"]["decided"] is None
    text = acceptance.render(data)
    assert "over the second analysis section, 360 – 420 m:" in text
    assert "P1, over the second analysis section:" in text
    # a run passes only where both sections do
    assert data["passed"] == all(
        r["pass"] is not False or not r["binding"] for part in (p, p["second"]) for r in part["criteria"]
    )


def test_a_criterion_failed_over_the_second_analysis_section_fails_the_run():
    row = {"pass": True, "binding": True}
    run = {"ran": True, "pantographs": [{"criteria": [row], "second": {"criteria": [dict(row, **{"pass": False})]}}]}
    assert not acceptance._passed(run)
    run["pantographs"][0]["second"]["criteria"][0]["binding"] = False  # informative: does not fail
    assert acceptance._passed(run)


def test_run_repeats_itself_over_the_second_analysis_section_too(capsys, tmp_path):
    path = tmp_path / "overlap.toml"
    path.write_text(design_to_toml(overlap_line()))
    args = ["run", "--design", str(path), "--elements", "2", "--dt", "5e-4", "--repeats", "2"]
    assert main(args + ["--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    rep = data["second_analysis"]["repeats"]
    assert rep["uncertainty_from"] is None  # no study states this design's
    assert rep["spread"][0]["max_N"]["value"] == data["second_analysis"]["pantographs"][0]["max_N"]
    assert main(args) == 0
    assert "second analysis section 360-420 m:" in capsys.readouterr().out
