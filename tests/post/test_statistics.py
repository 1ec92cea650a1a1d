"""The statistics registry (warpcat.post.statistics): every statistic of a row and of the campaign
results has one entry and every entry is in them; the criteria decide at their limits as the docs
say; the labels of the validation tables, the row's documentation, the campaign report and the
campaign scatter plots are the registry's."""

import ast
import json
import math
from pathlib import Path

import numpy as np
import pytest

from warpcat.campaigns import report as rp
from warpcat.design.presets import preset
from warpcat.dynamics.batch import run_batch
from warpcat.post import en50318 as en
from warpcat.post import row as rw
from warpcat.post import statistics as st
from warpcat.publish import tables
from warpcat.publish.results import RESULTS_DIR

ROOT = Path(__file__).parents[2]
STAT = st.STATISTICS


@pytest.fixture(scope="module")
def result():
    """One run at 250 km/h on a 3-span line, 2 elements between droppers, 0.5 ms steps."""
    d = preset("en50318-2002")
    d.catenary.n_spans = 3
    r = d.run
    r.start_position, r.end_position, r.analysis_start, r.analysis_end = 30.0, 150.0, 60.0, 120.0
    return run_batch(d, {"speed_kmh": [250.0]}, elements=2, dt=5e-4)


def test_every_statistic_of_a_row_has_an_entry_and_every_entry_is_in_the_row(result):
    stats = en.run_statistics(result, 0)
    assert list(stats) == list(st.EN50318) == [k for k, s in STAT.items() if s.en50318]
    assert list(rw.statistics(stats)) == list(STAT) == list(rw.STATISTICS)
    assert list(rw.statistics(None)) == list(STAT)
    row = rw.row(result, 0, stats)
    assert [k for k in row if k in STAT] == list(STAT)
    assert all(isinstance(row[k], float) for k in STAT)
    assert row["sigma_over_fm"] == row["std_N"] / row["mean_N"]
    # the row's documentation: the statistics are its number-or-null fields, with the registry's unit
    nullable = [k for k, (t, _, _) in rw.FIELDS.items() if t == "number|null"]
    assert nullable == list(STAT)
    assert all(rw.FIELDS[k][1:] == (s.unit, s.meaning) for k, s in STAT.items())
    assert list(rw.ranges(stats, 250.0)) == list(st.EN50318)
    assert rw.train_columns(preset("line-55m-double")) == [f"pantograph_2_{k}" for k in rw.TRAIN_STATISTICS]
    # a second analysis section adds each pantograph's statistics there
    assert rw.train_columns(preset("section-55m")) == [f"second_{k}" for k in rw.STATISTICS]
    assert rw.TRAIN_STATISTICS[1:] == tuple(STAT)


@pytest.mark.parametrize("path", sorted(RESULTS_DIR.glob("campaign-*.json")), ids=lambda p: p.stem)
def test_every_statistic_of_a_campaign_results_file_has_an_entry(path):
    data = json.loads(path.read_text())
    assert list(data["quantiles"]) == list(STAT)
    assert [w for w, _ in data["criteria"][:-1]] in ([STAT[k].criterion.wording for k in st.CRITERIA], WRITTEN_BEFORE)
    for ranges in data["en50318"].values():
        assert list(ranges["inside"]) == list(st.EN50318) + ["all"]
    assert [m["key"] for m in data["maps"]] in ([], list(st.ONE_SIDED))
    for key in data["spearman"]:
        assert key in STAT


WRITTEN_BEFORE = ["sigma / Fm < 0.3", "Fm - 3 sigma > 0 N", "no contact loss"]
"""The criteria of a campaign results file written before the criteria table (sigma / Fm < 0.3
then; the Energy TSI's sigma_max = 0.3 Fm now)."""


def test_the_criteria_decide_at_their_limits_as_documented():
    sof, smin, loss = STAT["sigma_over_fm"], STAT["stat_min_N"], STAT["contact_loss_pct"]
    # sigma / Fm <= 0.3: 0.3 itself passes (sigma_max = 0.3 Fm)
    assert sof.passes(0.3) and not sof.passes(math.nextafter(0.3, 1.0)) and not sof.passes(0.31)
    # Fm - 3 sigma > 0: 0 itself fails
    assert not smin.passes(0.0) and smin.passes(math.nextafter(0.0, 1.0)) and not smin.passes(-1.0)
    # contact loss = 0: any loss fails
    assert loss.passes(0.0) and not loss.passes(math.nextafter(0.0, 1.0))
    for s in (sof, smin, loss):
        assert not s.passes(math.nan)
    assert sof.passes(np.array([0.29, 0.31, math.nan])).tolist() == [True, False, False]
    assert smin.passes(np.array([1.0, 0.0, -0.5])).tolist() == [True, False, False]
    assert [k for k, s in STAT.items() if s.criterion] == sorted(st.CRITERIA, key=list(STAT).index)
    assert st.ONE_SIDED == ("sigma_over_fm", "stat_min_N")
    assert sof.criterion.upper and not smin.criterion.upper
    with pytest.raises(ValueError, match="no criterion"):
        STAT["std_N"].passes(1.0)
    model = (ROOT / "docs" / "model.md").read_text()
    assert f"σ/Fm ≤ {sof.criterion.limit:g} and Fm − 3σ > {smin.criterion.limit:g}" in model
    assert f"{sof.criterion.limit:g}" in sof.criterion.wording and f"{smin.criterion.limit:g}" in smin.criterion.wording


def test_the_tables_report_and_scatter_plots_take_their_labels_from_the_registry():
    assert en.QUANTITIES == [(k, STAT[k].label, STAT[k].unit) for k in st.EN50318]
    assert en.SHORT_LABELS == {k: STAT[k].short_label for k in st.EN50318}
    assert rp.LABELS == {k: s.titled for k, s in STAT.items()}
    assert rp.LABELS["sigma_over_fm"] == "sigma / Fm [-]" and rp.LABELS["mean_N"] == "Mean contact force Fm [N]"
    data = json.loads((RESULTS_DIR / "campaign-speed_tension.json").read_text())
    md = rp.render(data)
    for s in STAT.values():
        assert f"| {s.titled} | {data['with_statistics']} | " in md
    for k in st.ONE_SIDED:
        assert f"**{STAT[k].titled}** over the grid" in md
    train = rp.render(json.loads((RESULTS_DIR / "campaign-line_55m_train.json").read_text()))
    assert f"| P2 {STAT['std_N'].column} |" in train and f"| {STAT['uplift_mm'].column} |" in train
    table = en.statistics_table(250.0, en.PAPER_250)
    assert all(f"| {STAT[k].short_label} |" in table for k in st.EN50318)
    pytest.importorskip("rerun")
    from warpcat.viz.campaign import SCATTER_STATS

    assert SCATTER_STATS == {k: STAT[k].short_label for k in SCATTER_STATS}
    assert SCATTER_STATS["sigma_over_fm"] == "σ / Fm" and SCATTER_STATS["std_N"] == "σ [N]"


USERS = ("warpcat/post/en50318.py", "warpcat/post/row.py", "warpcat/campaigns/report.py", "warpcat/viz/campaign.py")
"""The modules that used to type the statistics' labels and limits themselves."""


def test_no_user_types_a_label_or_a_criterion_again():
    words = {s.label for s in STAT.values() if len(s.label) > 8} | {s.meaning for s in STAT.values()}
    words |= {s.short_label for s in STAT.values() if len(s.short_label) > 8}
    words |= {s.criterion.wording for s in STAT.values() if s.criterion}
    for path in USERS:
        tree = ast.parse((ROOT / path).read_text())
        docs = {id(n.value) for n in ast.walk(tree) if isinstance(n, ast.Expr)}  # docstrings may name them
        strings = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and id(n) not in docs]
        typed = [w for w in words if any(isinstance(x, str) and w in x for x in strings)]
        assert not typed, (path, typed)


def test_the_statistics_table_is_the_general_writer_s():
    """en50318.statistics_table: a title, a blank line, then publish.tables.markdown_table's lines."""
    stats = dict(en.PAPER_250, std_N=40.0)
    table = en.statistics_table(250.0, stats, en.PAPER_250).splitlines()
    assert table[0] == "**EN 50318:2002 Validation 1, 250 km/h**: 6 of 8 inside" and table[1] == ""
    assert table[2:4] == ["| quantity | range | value | | paper |", "|---|---:|---:|---|---:|"]
    assert table[4] == "| mean Fm [N] | 110–120 | 113.18 | pass | 113.18 |"
    assert table[5] == "| σ [N] | 26–31 | 40.00 | **FAIL** | 26.54 |"
    assert table[-1] == "| contact loss [%] | 0 | 0.00 | pass | 0.00 |"
    plain = en.statistics_table(200.0, stats).splitlines()
    assert plain[2:5] == ["| quantity | value |", "|---|---:|", "| mean Fm [N] | 113.18 |"]
    assert en.markdown_table is tables.markdown_table  # the one writer, imported
