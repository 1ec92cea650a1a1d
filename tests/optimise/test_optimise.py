"""`warpcat optimise`: the file's checks, the design variables against the statics they stand
for, the gradient against central differences at two step sizes, resume after a kill, and the
optimised design file reproducing the optimiser's figures."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from warpcat.dynamics.batch import run_batch
from warpcat.errors import DesignError
from warpcat.optimise import spec as ospec
from warpcat.optimise.driver import EVALUATIONS, Optimisation, check_gradient, read_lines
from warpcat.optimise.problem import Problem, with_presag
from warpcat.post import en50318 as en

COARSE = {"elements": 2, "dt": 1e-3}
"""A coarse mesh and step: the optimiser's mechanics, not the physics, are under test."""


def small(**over) -> dict:
    data = {
        "optimise": {"name": "t", "design": "en50318-2002", "max_iterations": 2},
        "speeds": {"kmh": [250.0]},
        "variables": {"droppers": "position", "symmetric": True, "presag": True},
        "run": dict(COARSE),
        "robustness": {"samples": 0},
    }
    for k, v in over.items():
        data[k] = {**data.get(k, {}), **v}
    return data


def test_file_errors_name_the_key():
    cases = [
        ({"objective": {"kind": "best"}}, "objective.kind"),
        ({"variables": {"droppers": "each"}}, "variables.droppers"),
        ({"optimise": {"method": "L-BFGS-B"}, "constraints": {"cw_height_mm": 5.0}}, "optimise.method"),
        ({"speeds": {"kmh": [250.0], "weights": [1.0, 2.0]}}, "speeds.weights"),
        ({"bounds": {"presag_mm": [50.0, 10.0]}}, "bounds.presag_mm"),
        ({"variables": {"droppers": "none", "presag": False}}, "variables"),
        ({"gradient": {"stepmm": 1.0}}, "gradient.stepmm"),
    ]
    for over, field in cases:
        with pytest.raises(DesignError) as e:
            ospec.parse(small(**over))
        assert e.value.field == field, (over, e.value.field)


def test_position_variables_cover_each_dropper_once_and_mirror():
    p = Problem(ospec.parse(small()))
    lay = p.layout
    assert p.vars.names[-1] == "pre-sag change"
    P = p.vars.P[:, :-1]
    assert P.shape == (lay.n_droppers, 5)  # 9 positions mirrored: 5
    assert np.all(np.count_nonzero(P, axis=1) == 1)
    per_span = P.reshape(lay.n_spans, 9, 5)
    assert np.array_equal(per_span, per_span[:1].repeat(lay.n_spans, axis=0))  # every span alike
    assert np.array_equal(per_span[0], per_span[0][::-1])  # position k and 8 - k share a variable


def test_presag_variable_is_the_lengths_that_the_statics_give_that_presag():
    """The pre-sag pattern (derivative of the lengths) at another pre-sag change gives the lengths
    the statics compute for that pre-sag, and puts the CW on its target at every dropper."""
    from warpcat.design.variants import make_variants, variant_data
    from warpcat.statics.linear import design_lengths

    p = Problem(ospec.parse(small()))
    x = np.zeros(p.vars.n)
    x[-1] = 37.0  # mm
    vd = variant_data(p.design, make_variants(p.design, p.nd), 0)
    direct = design_lengths(p.mesh, with_presag(p.design, 0.037).catenary, vd)
    assert np.max(np.abs(p.lengths_of(x) - direct)) < 1e-12
    st = p.statics(x)
    assert np.max(np.abs(st["height"] - st["target"])) < 1e-9
    assert np.min(st["target"]) == pytest.approx(-0.037)
    # a dropper change moves the CW: the constraint sees it
    x[0] = 10.0
    c = p.constraints(x)
    assert np.min(c) < 20.0 - 1.0


def test_gradient_against_central_differences_at_two_steps():
    """The optimiser's central-difference gradient (pre-sag, step h = 0.5 mm) against central
    differences at h/2 and 2h on a mesh fine enough for the force to be smooth in the pre-sag
    (8 elements between droppers, 0.25 ms). Measured: 1.5 % and 1.0 % of the gradient. The
    objective is piecewise smooth (droppers slacken, the contact may open), so the differences
    do not fall as h squared; at 2 elements and 1 ms they reach the gradient's own size."""
    spec = ospec.parse(small(variables={"droppers": "none", "presag": True}, run={"elements": 8, "dt": 2.5e-4}))
    out = check_gradient(spec, log=lambda m: None)
    g = np.array(out["optimiser"])
    assert g.shape == (1,) and np.isfinite(g[0]) and g[0] != 0
    assert np.sign(out["central_0.5h"][0]) == np.sign(out["central_2h"][0]) == np.sign(g[0])
    assert out["max_rel_diff_half"] < 0.05
    assert out["max_rel_diff_double"] < 0.05


def test_resume_after_kill_gives_the_uninterrupted_result(tmp_path):
    data = small(optimise={"max_iterations": 3})
    text = "\n".join(
        f"[{t}]\n" + "\n".join(f"{k} = {json.dumps(v)}" for k, v in tab.items()) for t, tab in data.items()
    )
    f = tmp_path / "opt.toml"
    f.write_text(text)
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-m", "warpcat.cli", "optimise", str(f), "--out", str(killed), "--quiet", "--no-rrd"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    t0 = time.time()
    while len(read_lines(killed / EVALUATIONS)) < 2 and time.time() - t0 < 300:
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL  # killed, not finished
    on_file = len(read_lines(killed / EVALUATIONS))
    assert on_file >= 2
    with open(killed / EVALUATIONS, "a") as fh:
        fh.write('{"x": [0.5, ')  # a line cut short, as a kill in the middle of a write leaves it
    spec = ospec.parse(data)
    resumed = Optimisation(spec, killed, log=lambda m: None, progress=False)
    a = resumed.run()
    fresh = Optimisation(spec, tmp_path / "fresh", log=lambda m: None, progress=False)
    b = fresh.run()
    assert a["x"] == b["x"] and a["f"] == b["f"]
    assert a["evaluations"] == b["evaluations"] > on_file
    assert (killed / "iterates.jsonl").read_text() == (tmp_path / "fresh" / "iterates.jsonl").read_text()
    assert len(read_lines(killed / EVALUATIONS)) == len((killed / EVALUATIONS).read_text().splitlines())
    per = 2 * spec_n(spec) + 1
    assert resumed.new_runs == (b["evaluations"] - on_file) * per  # the evaluations on file were not run again


def spec_n(spec) -> int:
    return Problem(spec).vars.n


def test_optimised_design_file_reproduces_the_optimiser(tmp_path):
    from warpcat.design.io import load_design
    from warpcat.optimise.outputs import write_outputs

    spec = ospec.parse(small(optimise={"max_iterations": 1}))
    opt = Optimisation(spec, tmp_path, log=lambda m: None, progress=False)
    summary = write_outputs(opt.problem, opt.run(), tmp_path, log=lambda m: None, rrd=False)
    d = load_design(tmp_path / "optimised.toml")  # its [run] holds the optimisation's mesh and step
    r = run_batch(d, {"speed_kmh": [250.0]})
    st = en.run_statistics(r, 0)
    row = next(c for c in summary["comparison"] if c["speed_kmh"] == 250.0)
    own = opt.cache[json.dumps(summary["x"])]["stats"][0]  # the optimiser's own evaluation of x
    assert st["std_N"] == row["optimised"]["std_N"] == own["std_N"]
    assert st["mean_N"] == row["optimised"]["mean_N"]
    assert row["optimised"]["std_N"] != row["nominal"]["std_N"]
    assert (tmp_path / "report.md").read_text().count("|") > 50
    assert Path(tmp_path / "traces.png").stat().st_size > 10_000


def test_robust_objective_is_the_statistic_over_the_fixed_draws():
    """[robust]: the objective of a point is the mean (or the quantile) of its objective under each
    draw, the draws fixed by the seed and the same for every point."""
    spec = ospec.parse(small(robust={"draws": 3, "std_mm": 5.0, "seed": 7}))
    p = Problem(spec)
    x = np.zeros(p.vars.n)
    x[0] = 2.0
    f, stats, _ = p.run(np.stack([np.zeros(p.vars.n), x]))
    per = np.array([s["std_N"] / s["mean_N"] for s in stats]).reshape(2, 3)
    assert np.array_equal(f, per.mean(axis=1))
    _, st, _ = p.run(x[None, :], extra_offsets=p.draws[1:2], speeds=[250.0])
    assert st[0]["std_N"] / st[0]["mean_N"] == per[1, 1]
    q = ospec.parse(small(robust={"draws": 3, "std_mm": 5.0, "seed": 7, "statistic": "quantile", "quantile": 0.9}))
    fq, _, _ = Problem(q).run(np.stack([np.zeros(p.vars.n), x]))
    assert np.array_equal(fq, np.quantile(per, 0.9, axis=1))


def test_robustness_from_a_campaign_takes_its_draws():
    """[robustness] campaign: the nominal half of the check is the campaign's own first variants
    (the same draws, common random numbers); the optimised half differs by x's changes only."""
    from warpcat.campaigns.files import Chunk, load
    from warpcat.optimise.outputs import robustness

    root = Path(__file__).resolve().parents[2]
    spec = ospec.parse(small(robustness={"samples": 2, "campaign": "sweeps/dropper_tolerance_mc.toml"}), root)
    p = Problem(spec)
    x = np.zeros(p.vars.n)
    x[1] = 3.0
    rob = robustness(p, x, 250.0)
    camp = load(root / "sweeps/dropper_tolerance_mc.toml")
    job = camp.job(Chunk(index=0, variants=np.arange(2)), camp.table())
    r = run_batch(job.design, job.overrides, **COARSE, masts="analysis")
    assert rob["sigma_N"][0] == [en.run_statistics(r, v)["std_N"] for v in range(2)]
    assert rob["sigma_N"][1] != rob["sigma_N"][0]
    assert rob["campaign"] == "dropper_tolerance_mc" and rob["speed_kmh"] == 250.0


def test_every_package_is_declared():
    """pyproject's packages list every folder of warpcat/ and kernels/ (warpcat.kernels) with an
    __init__.py, at any depth (an editable install finds them anyway; a wheel would not)."""
    import tomllib

    root = Path(__file__).resolve().parents[2]
    declared = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = set()
    for top, name in (("warpcat", "warpcat"), ("kernels", "warpcat.kernels")):
        for init in (root / top).rglob("__init__.py"):
            parts = init.parent.relative_to(root / top).parts
            found.add(".".join((name, *parts)))
    assert declared == found


def test_lbfgsb_forward_differences_with_tensions(tmp_path):
    """L-BFGS-B on forward differences over the tensions and the pre-sag: the points of one
    gradient differ in tension (mixed packs), and the optimised design file, with its tensions
    and lengths, reproduces the optimiser's own evaluation of its optimum."""
    from warpcat.design.io import design_to_toml, load_design
    from warpcat.optimise.outputs import optimised_design

    data = small(
        optimise={"method": "L-BFGS-B", "max_iterations": 1},
        variables={"droppers": "none", "presag": True, "tensions": True},
        gradient={"kind": "forward"},
    )
    data.pop("constraints", None)
    spec = ospec.parse(data)
    assert spec.cw_height_mm is None and spec.min_dropper_force is None
    opt = Optimisation(spec, tmp_path, log=lambda m: None, progress=False)
    out = opt.run()
    assert out["evaluations"] >= 2 and opt.new_runs == out["evaluations"] * (spec_n(spec) + 1)
    x = np.array(out["x"])
    assert np.any(x[1:] != 0)  # the tensions moved
    assert opt.problem.packing(opt.problem.overrides(np.stack([x, x + 1.0]))) == {"lanes": 8, "mixed": True}
    d = optimised_design(opt.problem, x)
    (tmp_path / "d.toml").write_text(design_to_toml(d))
    r = run_batch(load_design(tmp_path / "d.toml"), {"speed_kmh": [250.0]})
    assert en.run_statistics(r, 0)["std_N"] == opt.cache[json.dumps(out["x"])]["stats"][0]["std_N"]
