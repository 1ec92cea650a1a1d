"""[repeats] in a campaign: the variants that lose contact (or all) are run again under speed
perturbations of k x 1e-9, their rows say which statistics one run does not decide, and the
report counts the verdicts the repeats leave open."""

import json
import tomllib

import numpy as np
import pytest

from warpcat.campaigns import compliance
from warpcat.campaigns import files as cp
from warpcat.campaigns import repeats as rp
from warpcat.campaigns import runner as sw
from warpcat.campaigns.report import summarize
from warpcat.cli.main import main
from warpcat.dynamics.batch import run_batch
from warpcat.errors import DesignError
from warpcat.post import spread

# a 3-span line, 2 elements between droppers, 0.5 ms: 20 N of uplift loses contact, 120 N does not
CAMPAIGN = """
[campaign]
name = "rep"
design = "en50318-2002"
{extra}

[run]
elements_between_droppers = 2
dt = 5e-4
speed_kmh = 250.0
start_position = 30.0
end_position = 150.0
analysis_start = 60.0
analysis_end = 120.0

[set]
"catenary.n_spans" = 3

[[grid]]
path = "pantograph.uplift_force"
values = [20.0, 120.0]

[repeats]
runs = 3
{where}

[acceptance]
system = "ac"
line_speed_kmh = 250.0
"""


def campaign(tmp_path, where: str = "", extra: str = ""):
    p = tmp_path / "rep.toml"
    p.write_text(CAMPAIGN.format(where=where, extra=extra))
    return p


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rep")
    path = campaign(tmp, extra="")
    sw.sweep(path, tmp / "out", progress=False)
    return cp.load(path), sw.read_table(tmp / "out").to_pydict(), tmp / "out"


def test_only_the_variant_that_loses_contact_is_repeated_and_its_ranges_are_the_perturbed_runs(swept):
    camp, t, _ = swept
    lost = [x > 0 for x in t["contact_loss_pct"]]
    assert lost == [True, False]
    assert t["repeat_runs"] == [3, 0] and t["repeat_ranges"][1] is None and t["undecided"][1] is None
    ranges = json.loads(t["repeat_ranges"][0])["1"]
    # the same variant run alone at the three speeds: its statistics' smallest and largest
    d = cp.fl.with_values(camp.design, {"pantograph.uplift_force": 20.0}).validate()
    r = run_batch(d, {"speed_kmh": spread.speeds(250.0, 3)}, masts="analysis")
    stats = spread.repeat_statistics(r, 0)
    for key in ("std_N", "min_N", "max_N", "contact_loss_pct"):
        xs = [s[key] for s in stats]
        assert ranges[key][:2] == [min(xs), max(xs)], key
        assert t[key][0] == xs[0]  # the chunk's own run is the unperturbed one
    tol = spread.uncertainty("en50318-2002", r.integrator, 250.0)[0]
    expected = [k for k in ranges if ranges[k][2] is not None and ranges[k][1] - ranges[k][0] > tol[k]]
    assert sorted(filter(None, t["undecided"][0].split(","))) == sorted(expected)


def test_where_all_repeats_every_variant_and_a_smooth_run_is_decided(tmp_path):
    out = tmp_path / "out"
    sw.sweep(campaign(tmp_path, 'where = "all"'), out, progress=False)
    t = sw.read_table(out).to_pydict()
    assert t["repeat_runs"] == [3, 3]
    ranges = json.loads(t["repeat_ranges"][1])["1"]
    assert ranges["std_N"][1] - ranges["std_N"][0] < 1e-3  # 120 N, contact held: round-off only
    assert t["undecided"][1] == ""


def test_the_report_says_what_one_run_decides(swept):
    _, _, out = swept
    data = summarize(out)[0]
    s = data["repeats"]
    assert s["repeated"] == 1 and s["runs"] == 3 and s["variants"] == 2
    assert main(["report", str(out)]) == 0
    text = (out / "report.md").read_text()
    assert "What one run decides" in text and "1 of 2 variants run 3 times" in text


def test_a_verdict_is_open_where_the_repeats_straddle_the_limit():
    ranges = [{"1": {"std_N": [29.0, 31.0, 0.1]}}, {"1": {"std_N": [31.0, 32.0, 0.1]}}, None]
    opened = rp.open_verdicts(lambda x: np.asarray(x) <= 30.0, "std_N", ranges)
    assert opened.tolist() == [True, False, False]


@pytest.mark.parametrize(
    "table, field, words",
    [
        ("runs = 1", "repeats.runs", "2"),
        ("runs = 100", "repeats.runs", "64"),
        ('where = "contact"', "repeats.where", "one of"),
        ("rnus = 3", "repeats.rnus", "did you mean 'runs'?"),
    ],
)
def test_a_bad_repeats_table_names_the_field(table, field, words):
    with pytest.raises(DesignError) as e:
        rp.parse(tomllib.loads(table))
    assert field in str(e.value) and words in str(e.value)


def test_compliance_counts_the_verdicts_the_repeats_leave_open(swept):
    _, t, out = swept
    acc = summarize(out)[0]["acceptance"]
    assert acc["repeated"] == 1
    ranges = [None if r is None else json.loads(r) for r in t["repeat_ranges"]]
    table = compliance.load_criteria(None, "acceptance.criteria")
    design = cp.load(out.parent / "rep.toml").design
    for row, res in zip(
        [r for r in acc["criteria"] if "failing" in r],
        [x for x in table.resolve("ac", 250.0, "single", design) if x.criterion is not None],
    ):
        expected = rp.open_verdicts(res.criterion.passes, res.rule.statistic, ranges)
        assert row["open"] == int(expected.sum()), row["id"]
    assert 0 <= acc["any"]["open"] <= 1


def test_a_train_campaign_marks_the_trailing_pantograph_not_decided(tmp_path):
    # line-55m-double at 300 km/h (coarse): the trailing pantograph loses contact, its maximum scatters
    p = tmp_path / "train.toml"
    p.write_text(
        '[campaign]\nname = "train"\ndesign = "line-55m-double"\n\n'
        "[run]\nspeed_kmh = 300.0\nelements_between_droppers = 4\ndt = 5e-4\n\n[repeats]\nruns = 8\n"
    )
    sw.sweep(p, tmp_path / "out", progress=False)
    t = sw.read_table(tmp_path / "out").to_pydict()
    assert t["pantograph_2_contact_loss_pct"][0] > 0 and t["repeat_runs"] == [8]
    ranges = json.loads(t["repeat_ranges"][0])
    lo, hi, tol = ranges["2"]["max_N"]
    assert hi - lo > 1.0 and hi - lo > tol
    undecided = t["undecided"][0].split(",")
    assert "pantograph_2_max_N" in undecided
    # each pantograph's statistics marked by their own spread: on this coarse mesh the leading one
    # loses contact too (0.4 % of the section, the trailing one 13 %), and its spread is smaller
    for q, stats in ranges.items():
        for name, (lo, hi, tol) in stats.items():
            if tol is not None:
                assert ((name if q == "1" else f"pantograph_{q}_{name}") in undecided) == (hi - lo > tol), (q, name)
    # a spread over a few runs is itself a draw: over 32 runs (the speed off by k 1e-9, k = 0..31)
    # sigma scatters by 0.099 N (standard deviation) for the leading pantograph and 1.18 N for the
    # trailing one, 12 times; the ranges of the four disjoint sets of 8 runs differ 9.3-17.9 times
    # (of sets of 4, 7.7-20; one set of 4 gave 2.95 when other round-off drew other runs)
    width = {q: ranges[q]["std_N"][1] - ranges[q]["std_N"][0] for q in ("1", "2")}
    assert width["1"] < width["2"] / 4
