"""The record window the statistics take (docs/model.md §4.1): a run's answer is complete once
its last pantograph has passed the analysis section's end by the margin the statistics need,
so a batch stops its variants there (warpcat.dynamics.plan) and every statistic filters the
record up to that point, whether the run went on or not.

The margin holds two needs:

- the zero-phase filter: its backward pass starts at the record's end, and what that start
  leaves behind decays with the filter's impulse response. `settle_time` is how long the
  response takes to fall below SETTLE of its peak; a record that ends that long after the
  section gives the same filtered force in the section as a longer one, to round-off;
- the uplift at the section's last mast: it peaks as the pantograph passes the mast, and the
  statistic is its largest value over the window. The window reaches one span past that mast
  at least.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy import signal

SETTLE = 1e-15
"""Relative size of the filter's impulse response below which its tail is round-off."""


@functools.cache
def settle_time(filter_hz: float, record_dt: float, order: int = 6) -> float:
    """Time after which the impulse response of the `order`-th order Butterworth low-pass at
    `filter_hz`, sampled every `record_dt` [s], stays below SETTLE of its peak [s]."""
    sos = signal.butter(order, filter_hz, fs=1.0 / record_dt, output="sos")
    # the slowest pole decays at 2 pi f sin(pi / (2 order)); a generous horizon past SETTLE
    rate = 2 * math.pi * filter_hz * math.sin(math.pi / (2 * order))
    n = int(math.ceil(2.0 * math.log(1.0 / SETTLE) / rate / record_dt)) + 1
    h = np.abs(signal.sosfilt(sos, np.r_[1.0, np.zeros(n - 1)]))
    above = np.flatnonzero(h > SETTLE * h.max())
    return float((above[-1] + 1) * record_dt)


def margin(run, catenary, speed_kmh):
    """Distance the last pantograph runs past the analysis section's end before the answer is
    complete [m] (`run`, `catenary`: a design's; speed_kmh: a number or an array): the filter's
    settle time at the speed, and at least the span after the section's last mast."""
    a1 = run.last_analysis_end(catenary)
    masts = catenary.line().masts
    span = next((float(b - a) for a, b in zip(masts[:-1], masts[1:]) if a >= a1 - 1e-9), 0.0)
    return np.maximum(np.asarray(speed_kmh, dtype=float) / 3.6 * settle_time(run.filter_hz, run.record_dt), span)


def answer_steps(run, catenary, behind: float, speed_kmh, dt: float) -> np.ndarray:
    """Steps of dt [s] after which each run's answer is complete, at most the whole line's
    (`run`, `catenary`: a design's; `behind`: the train's length from its first pantograph to
    its last [m]; speed_kmh: a number or an array)."""
    x0, x1 = run.span_range(catenary, behind)
    a1 = run.last_analysis_end(catenary)
    speeds = np.atleast_1d(np.asarray(speed_kmh, dtype=float))
    end = np.minimum(x1, a1 + behind + margin(run, catenary, speeds))
    line = run.steps(catenary, speeds, dt, behind)
    return np.minimum(line, np.ceil((end - x0) / (speeds / 3.6 * dt))).astype(np.int64).reshape(np.shape(speed_kmh))
