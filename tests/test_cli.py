"""The commands, on a coarse mesh so they run in seconds."""

import json

import pytest

from warpcat.cli import main

FAST = ["--elements", "4", "--dt", "1e-3"]


def test_run_json_has_the_results_and_settings(capsys, tmp_path):
    trace = tmp_path / "t.csv"
    assert main(["run", "--preset", "en50318-2002", "--speed", "250", "--json", "--trace", str(trace)] + FAST) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ["mean_N", "std_N", "stat_max_N", "stat_min_N", "max_N", "min_N", "uplift_mm",
                "contact_loss_pct", "speed_kmh", "integrator", "dt_s", "elements_between_droppers"]:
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
