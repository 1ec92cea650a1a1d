"""What protects a campaign directory and its user: one runner per directory, the plan before
the work (and --yes for a plan beyond 24 h), and failed writes told in words with the finished
chunks kept."""

import errno
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from test_sweep import log_entries, start_sweep, table, write

from warpcat.campaigns import files as cp_files
from warpcat.campaigns import runner as sw
from warpcat.campaigns.files import parse
from warpcat.campaigns.lock import HOLDER
from warpcat.campaigns.plan import CampaignPlan
from warpcat.campaigns.plan import variant_steps as plan_steps
from warpcat.cli.main import main
from warpcat.errors import DesignError, OutputError
from warpcat.post.window import answer_steps

BIG = """
[campaign]
name = "big"
design = "en50318-2002"

[[grid]]
path = "catenary.contact_wire.tension"
start = 15000.0
stop = 27000.0
num = 200

[[grid]]
path = "catenary.messenger_wire.tension"
start = 12000.0
stop = 20000.0
num = 200

[[grid]]
path = "run.speed_kmh"
start = 150.0
stop = 320.0
num = 100
"""


def test_a_second_runner_on_a_held_directory_exits_at_once_naming_the_holder(tmp_path):
    path = write(tmp_path, 1)
    path.write_text(path.read_text().replace("samples = 3", "samples = 25"))  # 100 chunks
    out = tmp_path / "out"
    first = start_sweep(path, out)  # returns once its first chunk is written
    second = subprocess.run(
        [sys.executable, "-m", "warpcat.cli", "sweep", str(path), "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert first.poll() is None, "the first runner finished before the second started"
    holder = json.loads((out / HOLDER).read_text())
    assert second.returncode == 2
    assert f"pid {first.pid}" in second.stderr and holder["host"] in second.stderr and "resume" in second.stderr
    # warpcat report reads the held directory
    assert main(["report", str(out)]) == 0
    first.communicate(timeout=600)
    assert first.returncode == 0
    done = [e["chunk"] for e in log_entries(out) if e["status"] == "done"]
    assert sorted(done) == list(range(100))  # every chunk computed exactly once
    s = sw.sweep(path, out, progress=False)  # the lock went with its holder
    assert s.complete and s.computed == 0


def test_the_plan_is_shown_first_and_plan_only_runs_nothing(tmp_path, capsys):
    path = write(tmp_path, 5)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--plan"]) == 0
    text = capsys.readouterr().out
    assert "12 variants = 4 grid points x 3 samples; 3 chunks of up to 5 variants" in text
    assert "0 chunk(s) already finished" in text and "estimated wall time" in text and "measured now" in text
    assert not out.exists()
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert text.index("plan of small") < text.index("3 chunks (3 run now")
    assert main(["sweep", str(path), "--out", str(out), "--plan"]) == 0
    assert "3 chunk(s) already finished" in capsys.readouterr().out


def test_a_plan_beyond_a_day_needs_yes(tmp_path, capsys):
    path = tmp_path / "big.toml"
    path.write_text(BIG)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--plan"]) == 0
    text = capsys.readouterr().out
    assert "4 000 000 variants = 4 000 000 grid points x 1 samples; 62 500 chunks" in text
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--yes" in err and "beyond 24 h" in err and not out.exists()


@pytest.mark.parametrize("code,words", [(errno.ENOSPC, "no space left"), (errno.EROFS, "read-only")])
def test_a_failed_chunk_write_is_told_in_words_and_a_rerun_resumes(tmp_path, monkeypatch, code, words):
    path = write(tmp_path, 5)
    out = tmp_path / "out"
    real = sw.write_chunk
    calls = []

    def full_disk(o, camp, index, cols):
        calls.append(index)
        if len(calls) == 2:
            raise OSError(code, "simulated", str(sw.chunk_path(o, index)))
        real(o, camp, index, cols)

    monkeypatch.setattr(sw, "write_chunk", full_disk)
    with pytest.raises(OutputError) as e:
        sw.sweep(path, out, progress=False)
    msg = str(e.value)
    assert words in msg and str(sw.chunk_path(out, calls[1])) in msg and "1 finished chunk(s) are kept" in msg
    entries = log_entries(out)
    assert [x["status"] for x in entries] == ["done", "write_failed"]
    monkeypatch.setattr(sw, "write_chunk", real)
    s = sw.sweep(path, out, progress=False)
    assert s.complete and s.skipped == 1 and s.computed == 2
    ref = tmp_path / "ref"
    sw.sweep(write(tmp_path, 5, name="r.toml"), ref, progress=False)
    assert table(out).equals(table(ref))


def test_the_cli_exits_1_with_the_words_when_the_table_cannot_be_written(tmp_path, monkeypatch, capsys):
    path = write(tmp_path, 5)
    out = tmp_path / "out"

    def no_space(p, write):
        if Path(p).name == sw.TABLE:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(p, write)

    real = sw._atomic_write
    monkeypatch.setattr(sw, "_atomic_write", no_space)
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("warpcat: error: writing") and "no space left on the device" in err
    assert "all 3 chunks are finished and kept" in err and "Traceback" not in err
    assert log_entries(out)[-1]["status"] == "write_failed"


def test_chunks_written_with_the_old_column_names_still_read(tmp_path):
    import pyarrow.parquet as pq

    path = write(tmp_path, 5)
    out = tmp_path / "out"
    sw.sweep(path, out, progress=False)
    new = sw.read_table(out, chunks_only=True)
    first = sw.chunk_path(out, 0)
    t = pq.read_table(first).drop(["record_dt_s", "status_bits", "speed_kmh"])
    t = t.rename_columns([{v: k for k, v in sw.RENAMED.items()}.get(c, c) for c in t.column_names])
    pq.write_table(t, first)
    mixed = sw.read_table(out, chunks_only=True)
    assert mixed.column_names == new.column_names
    rows = {r["variant"]: r for r in mixed.to_pylist()}
    old_ids = set(pq.read_table(first, columns=["variant"]).column("variant").to_pylist())
    for v, r in rows.items():
        ref = new.to_pylist()[v]
        assert r["elements_between_droppers"] == ref["elements_between_droppers"] and r["std_N"] == ref["std_N"]
        assert (r["status_bits"] is None) == (v in old_ids)


def test_a_refused_directory_gets_no_lock_files(tmp_path):
    from warpcat.errors import DesignError

    path = write(tmp_path, 5)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("a user's file")
    with pytest.raises(DesignError, match="holds no manifest.json"):
        sw.sweep(path, out, progress=False)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_a_bad_combination_of_mesh_changing_inputs_is_refused_before_any_work(tmp_path):
    from warpcat.campaigns import files as cp
    from warpcat.errors import DesignError

    f = tmp_path / "combo.toml"
    f.write_text(
        '[campaign]\nname = "combo"\ndesign = "en50318-2002"\n'
        '[[grid]]\npath = "catenary.encumbrance"\nvalues = [1.2, 0.3]\n'
        '[[grid]]\npath = "catenary.presag"\nvalues = [0.0, 0.5]\n'
    )
    with pytest.raises(DesignError, match=r"catenary.presag = 0.5: .*encumbrance 0.3 m \(variant 3, from grid\[1\]\)"):
        cp.load(f)


@pytest.mark.parametrize(
    "extra, field, words",
    [
        ('[run]\nspeed_kmh = "20"\n', "run.speed_kmh", '"20" is a string; must be a number'),
        ("[run]\nspeed_kmh = true\n", "run.speed_kmh", "true is a boolean; must be a number"),
        ('[set]\n"catenary.contact_wire.tension" = "20"\n', "set.catenary.contact_wire.tension", "is a string"),
        ('[set]\n"catenary.n_spans" = true\n', "set.catenary.n_spans", "true is a boolean; must be an integer"),
        (
            '[[grid]]\npath = "run.speed_kmh"\nvalues = ["20"]\n',
            "grid[0].values[0]",
            '"20" is a string; must be a number: run.speed_kmh is a number field',
        ),
        ('[[grid]]\npath = "run.speed_kmh"\nstart = 20.0\nstop = 30.0\nstep = "5"\n', "grid[0].step", "is a string"),
        ('[[grid]]\npath = "run.speed_kmh"\nstart = 20.0\nstop = 30.0\nnum = true\n', "grid[0].num", "a boolean"),
        ("[run]\nspeed_kmhh = 200.0\n", "run.speed_kmhh", "did you mean 'speed_kmh'?"),
        ('[acceptance]\nsystem = "dc"\n', "acceptance.system", "one of"),
        ("[acceptance]\nline_speed_kmh = -1.0\n", "acceptance.line_speed_kmh", "> 0"),
        ('[acceptance]\nsystm = "ac"\n', "acceptance.systm", "did you mean 'system'?"),
        ('[acceptance]\ncriteria = "none.toml"\n', "acceptance.criteria", "not found"),
        (
            'samples = 2\nseed = 1\n[[vary]]\npath = "run.speed_kmh"\n'
            'distribution = "uniform"\nlow = "200"\nhigh = 300.0\n',
            "vary[0].low",
            '"200" is a string; must be a number',
        ),
    ],
)
def test_campaign_values_are_refused_by_type_before_range(tmp_path, extra, field, words):
    """A string or a boolean where a number belongs is told as such, not as a number out of range."""
    from warpcat.campaigns import files as cp
    from warpcat.errors import DesignError

    f = tmp_path / "c.toml"
    f.write_text('[campaign]\nname = "c"\ndesign = "en50318-2002"\n' + extra)
    with pytest.raises(DesignError) as e:
        cp.load(f)
    assert e.value.field == field and words in e.value.allowed, str(e.value)


def test_campaign_header_values_are_typed(tmp_path):
    from warpcat.campaigns import files as cp
    from warpcat.errors import DesignError

    for head, field, words in (
        ("samples = true", "campaign.samples", "true is a boolean; must be an integer"),
        ("chunk = true", "campaign.chunk", "true is a boolean; must be an integer"),
        ('nominal = "yes"', "campaign.nominal", '"yes" is a string; must be true or false'),
        ("chunck = 3", "campaign.chunck", "did you mean 'chunk'?"),
    ):
        with pytest.raises(DesignError) as e:
            cp.parse(tomllib.loads(f'[campaign]\nname = "c"\ndesign = "en50318-2002"\n{head}\n'))
        assert e.value.field == field and words in e.value.allowed, str(e.value)


def test_a_campaign_with_an_unknown_integrator_is_refused_at_parse_time(tmp_path):
    data = tomllib.loads(BIG)
    data["run"] = {"integrator": "rk4"}
    with pytest.raises(DesignError) as e:
        parse(data, tmp_path)
    assert e.value.field == "run.integrator" and "one of ('newmark', 'explicit')" in str(e.value)


def test_the_plan_counts_the_steps_to_each_answer():
    """A campaign's variants stop where their answers are complete: the plan counts those
    steps (as run_batch takes them) and, beside them, the steps to the line's end."""
    camp = cp_files.load(Path(__file__).parents[2] / "sweeps" / "dropper_tolerance_mc.toml")
    values = camp.table()
    ids = np.arange(4)
    d, dt = camp.design, 1.25e-4
    steps = plan_steps(camp, values, ids, dt)
    line = plan_steps(camp, values, ids, dt, whole=True)
    assert np.array_equal(steps, answer_steps(d.run, d.catenary, d.behind, np.full(4, 250.0), dt))
    assert np.all(steps == 46688) and np.all(line == 62208)  # 250 km/h, reference line
    p = CampaignPlan(1, 1, 1, 1, 1, 1, 0, 4, float(steps.sum()), 1e-5, 0.0, "test", line_steps=float(line.sum()))
    assert "25 % fewer than to the line's end" in p.describe("x")


def test_the_plan_warms_the_kernels_up_on_the_variants_it_times(tmp_path, monkeypatch):
    """The kernel that runs depends on the packs the variants make: a warm-up on other variants
    can leave a compile inside the timed run (a train campaign was estimated 28x too slow)."""
    from warpcat.campaigns import plan as pl

    camp = cp_files.load(write(tmp_path, chunk=12))
    tab = camp.table()
    chunk = camp.chunks(tab)[0]
    calls = []
    real = pl.run_batch

    def spy(design, overrides, **kw):
        calls.append((design, {k: np.asarray(v).copy() for k, v in overrides.items()}, kw.get("max_steps")))
        return real(design, overrides, **kw)

    monkeypatch.setattr(pl, "run_batch", spy)
    step_s, _, _ = pl.calibrate(camp, tab, chunk)
    (warm_d, warm, warm_steps), (timed_d, timed, timed_steps) = calls
    assert warm_steps < timed_steps and warm_d == timed_d
    assert warm.keys() == timed.keys() and all(np.array_equal(warm[k], timed[k]) for k in warm)
    assert len(timed["dropper_offset"]) == min(len(chunk.variants), pl.CALIBRATION_VARIANTS) and step_s > 0
