"""One set of names for a run's results: run --json, validate --json and a campaign row give the
fields of warpcat.post.row with the same values for the same run, and the docs say what the
code says."""

import json
from pathlib import Path

import pyarrow.parquet as pq

from warpcat.cli.main import main
from warpcat.post import row as rw

DOCS = Path(__file__).parents[2] / "docs"
FAST = ["--elements", "4", "--dt", "1e-3"]
TYPES = {"number": (int, float), "integer": (int,), "string": (str,), "boolean": (bool,), "null": (type(None),)}


def typed(value, spec: str) -> bool:
    allowed = tuple(t for k in spec.split("|") for t in TYPES[k])
    return isinstance(value, allowed) and not (isinstance(value, bool) and bool not in allowed)


def test_the_docs_and_the_json_schema_are_the_code_s():
    assert rw.markdown() in (DOCS / "results.md").read_text()
    assert json.loads((DOCS / "run-row.schema.json").read_text()) == rw.schema()


def test_run_validate_and_a_campaign_row_agree(tmp_path, capsys):
    assert main(["run", "--speed", "250", "--json"] + FAST) == 0
    run = json.loads(capsys.readouterr().out)
    assert main(["validate", "--json"] + FAST) == 0
    val = json.loads(capsys.readouterr().out)[0]
    camp = tmp_path / "c.toml"
    camp.write_text(
        '[campaign]\nname = "one"\ndesign = "en50318-2002"\nsamples = 1\nseed = 1\nnominal = true\n'
        "[run]\nelements_between_droppers = 4\ndt = 1e-3\n"
        '[[grid]]\npath = "run.speed_kmh"\nvalues = [250.0, 300.0]\n'
        '[[vary]]\npath = "catenary.droppers.length_error"\nper = "dropper"\ndistribution = "normal"\nstd = 0.005\n'
    )
    assert main(["sweep", str(camp), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    rows = pq.read_table(tmp_path / "out" / "table.parquet").to_pylist()
    nominal = next(r for r in rows if r["sample"] == 0 and r["run.speed_kmh"] == 250.0)
    for name, (spec, _, _) in rw.FIELDS.items():
        for where, r in (("run", run), ("validate", val), ("campaign", nominal)):
            assert name in r, (where, name)
            assert typed(r[name], spec), (where, name, r[name])
        assert run[name] == val[name] == nominal[name], name
    assert run["status"] == "ok" and run["ranges"]["mean_N"][:2] == [110, 120]
    assert set(run) - set(rw.FIELDS) == {"ranges", "first_unconverged_step", "design", "spectrum", "pantographs"}
    assert set(val) - set(rw.FIELDS) == {"ranges", "first_unconverged_step"}
