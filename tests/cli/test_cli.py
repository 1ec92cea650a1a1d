"""The commands, on a coarse mesh so they run in seconds."""

import json

import pytest

from warpcat.cli import blocks
from warpcat.cli.main import main

FAST = ["--elements", "4", "--dt", "1e-3"]


def test_run_json_has_the_results_and_settings(capsys, tmp_path):
    trace = tmp_path / "t.csv"
    assert main(["run", "--preset", "en50318-2002", "--speed", "250", "--json", "--trace", str(trace)] + FAST) == 0
    out = json.loads(capsys.readouterr().out)
    for key in [
        "mean_N",
        "std_N",
        "stat_max_N",
        "stat_min_N",
        "max_N",
        "min_N",
        "uplift_mm",
        "contact_loss_pct",
        "speed_kmh",
        "integrator",
        "dt_s",
        "elements_between_droppers",
    ]:
        assert key in out
    assert out["speed_kmh"] == 250 and out["dt_s"] == 1e-3 and out["elements_between_droppers"] == 4
    assert 100 < out["mean_N"] < 130
    lines = trace.read_text().splitlines()
    assert lines[0].startswith("t_s,x_m,contact_force_N,contact_force_filtered_N")
    assert len(lines) > 5000


def test_validate_prints_both_tables_and_strict_fails_outside_ranges(capsys):
    assert main(["validate"] + FAST) == 0
    out = capsys.readouterr().out
    assert "Validation 1, 250 km/h" in out and "Validation 1, 300 km/h" in out
    assert "paper" in out
    # at 4 elements sigma is outside its range at 250 km/h: --strict reports it in the exit status
    assert main(["validate", "--strict"] + FAST) == 1


def test_design_file_runs_through_validate(tmp_path, capsys):
    f = tmp_path / "mine.toml"
    assert main(["design", "show", "en50318-2002"]) == 0
    f.write_text(capsys.readouterr().out.replace("uplift_force = 120.0", "uplift_force = 110.0"))
    assert main(["run", "--design", str(f), "--json"] + FAST) == 0
    assert json.loads(capsys.readouterr().out)["mean_N"] < 112


def test_rerun_recording_is_written(tmp_path):
    pytest.importorskip("rerun")
    rrd = tmp_path / "v.rrd"
    assert main(["run", "--speed", "250", "--rrd", str(rrd)] + FAST) == 0
    assert rrd.stat().st_size > 10_000


def test_missing_device_is_a_clear_error(capsys):
    assert main(["run", "--device", "cuda:7"] + FAST) == 2
    assert "--device = 'cuda:7': not available here" in capsys.readouterr().err


def test_speed_without_a_tabulated_range_prints_no_pass_fail(capsys):
    assert main(["run", "--speed", "200"] + FAST) == 0
    out = capsys.readouterr().out
    assert "no EN 50318:2002 range at 200 km/h" in out
    assert "pass" not in out and "FAIL" not in out
    assert main(["run", "--speed", "200", "--json"] + FAST) == 0
    assert json.loads(capsys.readouterr().out)["ranges"] is None


def test_non_converged_run_warns_and_strict_fails(tmp_path, capsys):
    f = tmp_path / "one_iteration.toml"
    assert main(["design", "show", "en50318-2002"]) == 0
    f.write_text(capsys.readouterr().out.replace("max_iterations = 50", "max_iterations = 1"))
    assert main(["run", "--design", str(f), "--speed", "200"] + FAST) == 0
    captured = capsys.readouterr()
    assert "warning: 200 km/h: Newmark iteration not converged at step 0" in captured.err
    assert "Mean contact force" in captured.out  # the statistics are still shown, with the warning
    assert main(["run", "--design", str(f), "--speed", "200", "--strict"] + FAST) == 1
    capsys.readouterr()
    assert main(["validate", "--design", str(f), "--json"] + FAST) == 0
    captured = capsys.readouterr()
    assert "warning: 250 km/h" in captured.err and "warning: 300 km/h" in captured.err
    assert all(row["status"] == "not_converged" and row["message"] for row in json.loads(captured.out))


@pytest.mark.parametrize(
    "argv, words",
    [
        (["run", "--elements", "0"], "--elements = 0: must be an integer 1..200"),
        (["run", "--elements", "500"], "--elements = 500: must be an integer 1..200"),
        (["run", "--dt", "0"], "--dt = 0.0: must be a finite number > 0 s"),
        (["run", "--dt", "nan"], "--dt = nan: must be a finite number > 0 s"),
        (["run", "--speed", "-5"], "--speed = -5.0: must be a finite number > 0 km/h"),
        (["run", "--speed", "500"], "--speed = 500.0: must be below the contact-wire wave speed"),
        (["validate", "--elements", "-1"], "--elements = -1"),
        (["bench", "--steps", "0"], "--steps = 0: must be an integer >= 1"),
        (["bench", "--batches", "0"], "--batches = 0: each must be an integer >= 1"),
        (["convergence", "--meshes", "0", "30", "60"], "--meshes = 0: must be an integer 1..200"),
        (["convergence", "--meshes", "30", "120"], "must include the explicit default, 60 elements"),
        (["convergence", "--dts", "1e-3", "0"], "--dts = 0.0: each must be > 0 s"),
        (["formfind", "--elements", "0"], "--elements = 0: must be an integer 1..200"),
        (["formfind", "--presag", "-0.1"], "--presag = -0.1: must be >= 0 m"),
        (["sensitivity", "--elements", "0"], "--elements = 0: must be an integer 1..200"),
    ],
)
def test_bad_options_name_the_option_value_and_range(argv, words, capsys):
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_one_span_design_is_refused_by_its_span_count(tmp_path, capsys):
    f = tmp_path / "one_span.toml"
    assert main(["design", "show", "en50318-2002"]) == 0
    f.write_text(capsys.readouterr().out.replace("n_spans = 10", "n_spans = 1"))
    assert main(["run", "--design", str(f)] + FAST) == 2
    err = capsys.readouterr().err
    assert (
        "catenary.n_spans = 1: the default run (from the middle of the first span to the middle of the last) "
        "needs 2 spans or more" in err
    )
    f.write_text(f.read_text().replace("n_spans = 1", "n_spans = 5"))
    assert main(["run", "--design", str(f)] + FAST) == 2
    assert "catenary.n_spans = 5: the default analysis section, spans 5 and 6" in capsys.readouterr().err


def test_readme_tables_match_their_results_files(capsys):
    """Every generated table of README.md and docs/ is what its results file renders (warpcat
    docs --check); `warpcat docs` rewrites them after a study has written new results."""
    names = [n for page in blocks.pages() for n in blocks.block_names(page.read_text())]
    assert {
        "validation-newmark",
        "validation-explicit",
        "convergence-mesh",
        "convergence-dt",
        "convergence-uncertainty",
        "convergence-gap",
        "sensitivity",
        "assumptions",
        "bench",
        "formfind-runs",
        "formfind-gradient",
        "formfind-linear",
    } <= set(names)
    assert main(["docs", "--check"]) == 0, capsys.readouterr().err


def test_convergence_rederive_reproduces_the_stored_uncertainty(tmp_path, capsys):
    """The uncertainty and the integrator gap are derived from the stored runs: deriving them
    again from results/convergence.json gives the same figures."""
    from warpcat.publish import results

    assert (
        main(["convergence", "--rederive", str(results.RESULTS_DIR / "convergence.json"), "--results", str(tmp_path)])
        == 0
    )
    new, old = results.load("convergence", tmp_path), results.load("convergence")
    assert new["uncertainty"] == old["uncertainty"] and new["gap"] == old["gap"]
    assert "Actual minimum at 300 km/h" in capsys.readouterr().out
