"""A run stops once its answer is complete (warpcat.post.window): its statistics are those of
the same run taken to the line's end, bitwise, and within round-off of filtering the whole
record."""

import numpy as np
import pytest

from warpcat.design.presets import preset
from warpcat.dynamics.batch import run_batch
from warpcat.post import en50318 as en
from warpcat.post.window import SETTLE, answer_steps, margin, settle_time
from warpcat.reference.scipy_newmark import reference_run


def whole_record_statistics(result, v: int) -> dict:
    """The force statistics with the filter over the whole record (the definition before runs
    stopped early)."""
    d = result.design
    n = result.nrec(v)
    a0, a1 = d.run.analysis_range(d.catenary)
    x = result.sample_x(v)
    f = en.lowpass(result.fc[v, :n], 1.0 / result.record_dt, d.run.filter_hz)
    return en.force_statistics(f[(x >= a0) & (x <= a1)])


def test_settle_time_is_where_the_impulse_response_falls_to_round_off():
    # 6th-order Butterworth at 20 Hz: slowest pole decays at 2 pi 20 sin(15 deg) = 32.5 /s,
    # so ln(1e15) / 32.5 = 1.06 s, plus the response's rise and the polynomial of its poles
    t = settle_time(20.0, 1e-3)
    assert 1.0 < t < 1.2
    assert settle_time(40.0, 1e-3) < 0.6 * t  # twice the cut-off: half the time
    assert SETTLE == 1e-15


@pytest.mark.parametrize(
    ("name", "integrator", "elements", "speeds"),
    [
        ("en50318-2002", "newmark", 10, [220.0, 320.0]),
        ("en50318-2002", "explicit", 15, [250.0]),
        ("line-55m-double", "newmark", 8, [300.0]),
    ],
)
def test_stopping_early_keeps_every_statistic_bitwise(name, integrator, elements, speeds):
    d = preset(name)
    ov = {"speed_kmh": speeds}
    short = run_batch(d, ov, integrator=integrator, elements=elements, masts="analysis")
    whole = run_batch(d, ov, integrator=integrator, elements=elements, masts="analysis", whole=True)
    assert np.all(short.nsteps < whole.nsteps)
    assert np.array_equal(whole.nsteps, whole.line_steps)
    assert np.array_equal(short.nsteps, answer_steps(d.run, d.catenary, d.behind, np.array(speeds), short.dt))
    for v in range(len(speeds)):
        for q in range(len(d.train)):
            a, b = en.run_statistics(short.pantograph(q), v), en.run_statistics(whole.pantograph(q), v)
            assert a == b  # bitwise: the same steps and the same window
            old = whole_record_statistics(whole.pantograph(q), v)
            for k in old:
                assert old[k] == pytest.approx(a[k], rel=1e-12, abs=1e-12)


def test_the_stop_leaves_the_margin_behind_the_last_pantograph():
    d = preset("line-55m-double")
    dt = 1.25e-4
    n = int(answer_steps(d.run, d.catenary, d.behind, 250.0, dt))
    x0, x1 = d.span_range()
    a1 = d.run.analysis_range(d.catenary)[1]
    last = x0 + 250.0 / 3.6 * dt * n - d.train[-1].offset
    m = margin(d.run, d.catenary, 250.0)
    assert m >= 250.0 / 3.6 * settle_time(20.0, 1e-3)
    assert a1 + m <= last < a1 + m + 250.0 / 3.6 * dt
    fast = 3.6e3  # [km/h]: its margin reaches past the line, so the run goes to the end
    assert answer_steps(d.run, d.catenary, d.behind, fast, dt) == d.run.steps(d.catenary, fast, dt, d.train[-1].offset)


def test_the_reference_stops_where_the_batch_does():
    d = preset("en50318-2002")
    r = reference_run(d, speed_kmh=300.0, elements=4, dt=1e-3)
    w = run_batch(d, {"speed_kmh": [300.0]}, elements=4, dt=1e-3)
    assert r.nsteps[0] == w.nsteps[0] == answer_steps(d.run, d.catenary, d.behind, 300.0, 1e-3)
