"""EN 50318 filter and statistics on synthetic signals with known answers."""

import numpy as np
import pytest

from warpcat import en50318 as en


def test_lowpass_passes_slow_and_removes_fast_content():
    fs = 1000.0
    t = np.arange(0, 8, 1 / fs)
    slow = 30.0 * np.sin(2 * np.pi * 2.0 * t)
    fast = 50.0 * np.sin(2 * np.pi * 80.0 * t)
    y = en.lowpass(120.0 + slow + fast, fs, 20.0)
    mid = slice(1000, -1000)
    assert np.max(np.abs(y[mid] - 120.0 - slow[mid])) < 0.05
    # zero phase: the filtered 2 Hz sine is not shifted
    assert np.argmax(y[2000:2500]) == np.argmax(slow[2000:2500])
    # at the cut-off a 6th-order Butterworth applied forward and back halves the amplitude (-6 dB)
    at_cut = en.lowpass(np.sin(2 * np.pi * 20.0 * t), fs, 20.0)
    assert np.max(np.abs(at_cut[mid])) == pytest.approx(0.5, abs=0.01)


def test_statistics_of_a_sine():
    t = np.linspace(0, 10, 100001)[:-1]
    f = 115.0 + 30.0 * np.sin(2 * np.pi * 1.0 * t)
    s = en.force_statistics(f)
    assert s["mean_N"] == pytest.approx(115.0, abs=1e-9)
    assert s["std_N"] == pytest.approx(30.0 / np.sqrt(2), rel=1e-6)
    assert s["stat_max_N"] == pytest.approx(115.0 + 3 * 30.0 / np.sqrt(2), rel=1e-6)
    assert s["stat_min_N"] == pytest.approx(115.0 - 3 * 30.0 / np.sqrt(2), rel=1e-6)
    assert s["max_N"] == pytest.approx(145.0, abs=1e-6) and s["min_N"] == pytest.approx(85.0, abs=1e-6)


def test_range_checks_and_table():
    stats = dict(en.PAPER_250)
    checks = en.check_ranges(stats, 250)
    assert [c.passed for c in checks] == [True] * 6 + [False, True]  # the paper's uplift misses
    table = en.format_table(250, stats, en.PAPER_250)
    assert "7 of 8" in table and "FAIL" in table
    assert en.check_ranges(stats, 300)[1].passed is False  # sigma 26.5 is below the 300 km/h range
