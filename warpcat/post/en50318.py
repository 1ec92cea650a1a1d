"""EN 50318 post-processing (docs/model.md §4) and the 2002 Validation-1 acceptance ranges (docs/model.md §3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from warpcat.post.statistics import EN50318, STATISTICS
from warpcat.publish.tables import markdown_table

QUANTITIES: list[tuple[str, str, str]] = [(k, STATISTICS[k].label, STATISTICS[k].unit) for k in EN50318]
"""Result keys, labels and units in the order of the standard's table (warpcat.post.statistics)."""

RANGES_2002: dict[int, dict[str, tuple[float, float]]] = {
    250: {
        "mean_N": (110, 120),
        "std_N": (26, 31),
        "stat_max_N": (190, 210),
        "stat_min_N": (20, 40),
        "max_N": (175, 210),
        "min_N": (50, 75),
        "uplift_mm": (48, 55),
        "contact_loss_pct": (0, 0),
    },
    300: {
        "mean_N": (110, 120),
        "std_N": (32, 40),
        "stat_max_N": (210, 230),
        "stat_min_N": (-5, 20),
        "max_N": (190, 225),
        "min_N": (30, 55),
        "uplift_mm": (55, 65),
        "contact_loss_pct": (0, 0),
    },
}
"""EN 50318:2002 Validation-1 acceptance ranges by speed [km/h] (docs/model.md §3)."""

SPEEDS: tuple[float, ...] = tuple(float(s) for s in RANGES_2002)
"""The speeds the 2002 standard tabulates [km/h] (the keys of RANGES_2002), in its order."""

PAPER_250: dict[str, float] = {
    "mean_N": 113.18,
    "std_N": 26.54,
    "stat_max_N": 192.8,
    "stat_min_N": 33.57,
    "max_N": 175.9,
    "min_N": 55.24,
    "uplift_mm": 44.71,
    "contact_loss_pct": 0.0,
}
"""The reference paper's Table III at 250 km/h."""


def lowpass(force: np.ndarray, fs: float, cutoff_hz: float, zero_phase: bool = True) -> np.ndarray:
    """6th-order Butterworth low-pass over the whole record: zero phase, forward and back
    (docs/model.md §4), or one forward pass (for comparison only)."""
    sos = signal.butter(6, cutoff_hz, fs=fs, output="sos")
    return signal.sosfiltfilt(sos, force) if zero_phase else signal.sosfilt(sos, force)


def force_statistics(filtered: np.ndarray) -> dict[str, float]:
    """Mean, population standard deviation, Fm +- 3 sigma and the extremes [N]."""
    fm, sd = float(np.mean(filtered)), float(np.std(filtered))
    return {
        "mean_N": fm,
        "std_N": sd,
        "stat_max_N": fm + 3 * sd,
        "stat_min_N": fm - 3 * sd,
        "max_N": float(np.max(filtered)),
        "min_N": float(np.min(filtered)),
    }


def analysis_masts(mesh, design) -> np.ndarray:
    """The masts (indices into mesh.mast_nodes) inside the analysis section, and inside the second
    one where the design has it, where the uplift is taken."""
    run = design.run
    sections = [run.analysis_range(design.catenary)] + ([run.second_analysis] if run.second_analysis else [])
    x = mesh.x[mesh.mast_nodes]
    return np.flatnonzero(np.any([(x >= a0 - 1e-9) & (x <= a1 + 1e-9) for a0, a1 in sections], axis=0))


def _over(result, v: int, start: float, end: float, zero_phase: bool = True) -> tuple[dict[str, float], np.ndarray]:
    """The force statistics of variant v's filtered record over [start, end] [m] and the uplift at
    the recorded masts inside it (NaN where none is), with the window of record samples, up to
    where the answer is complete (warpcat.post.window)."""
    run = result.design.run
    n = result.answer_nrec(v)  # the same window whether the run stopped there or not
    filtered = lowpass(result.fc[v, :n], 1.0 / result.record_dt, run.filter_hz, zero_phase)
    x = result.sample_x(v)[:n]
    window = (x >= start) & (x <= end)
    out = force_statistics(filtered[window])
    xm = result.mesh.x[result.mesh.mast_nodes[result.masts]]
    inside = (xm >= start - 1e-9) & (xm <= end + 1e-9)
    out["uplift_mm"] = 1000.0 * float(np.max(result.mast[v, :n][:, inside])) if inside.any() else float("nan")
    return out, window


def run_statistics(result, v: int, zero_phase: bool = True) -> dict[str, float]:
    """All eight Validation-1 quantities of variant v of a BatchResult (docs/model.md §4), over
    the analysis section of the record up to where its answer is complete
    (warpcat.post.window); zero_phase=False filters in one forward pass instead (for comparison
    only). The contact loss is the kernels' count of steps."""
    d = result.design
    out, _ = _over(result, v, *d.run.analysis_range(d.catenary), zero_phase)
    out["contact_loss_pct"] = 100.0 * float(result.n_loss[v]) / max(1, int(result.n_analysis[v]))
    return out


def section_statistics(result, v: int, start: float, end: float) -> dict[str, float]:
    """The statistics of run_statistics over another section [start, end] [m] of variant v's
    record (a design's run.second_analysis, e.g. over an overlap), the contact loss as the share
    of record intervals inside it whose mean force is zero (the kernels count steps in the
    analysis section alone)."""
    out, window = _over(result, v, start, end)
    n = len(window)
    out["contact_loss_pct"] = 100.0 * float(np.mean(result.fc[v, :n][window] <= 0.0))
    return out


@dataclass
class Check:
    key: str
    value: float
    low: float
    high: float

    @property
    def passed(self) -> bool:
        return self.low - 1e-9 <= self.value <= self.high + 1e-9


def tabulated_speed(speed_kmh: float) -> int | None:
    """The EN 50318:2002 speed [km/h] whose ranges apply at speed_kmh, or None: the standard
    tabulates 250 and 300 km/h only, and a range is never carried over to another speed."""
    return next((s for s in RANGES_2002 if abs(s - speed_kmh) < 1e-9), None)


def check_ranges(stats: dict[str, float], speed_kmh: float) -> list[Check] | None:
    """Compare with the 2002 ranges at speed_kmh; None at a speed the standard does not tabulate."""
    speed = tabulated_speed(speed_kmh)
    if speed is None:
        return None
    return [Check(k, stats[k], *RANGES_2002[speed][k]) for k in EN50318]


def no_range_note(speed_kmh: float) -> str:
    return f"no EN 50318:2002 range at {speed_kmh:g} km/h (ranges exist at 250 and 300 km/h only)"


SHORT_LABELS: dict[str, str] = {k: STATISTICS[k].short_label for k in EN50318}
"""Short names of the quantities, for narrow tables (warpcat.post.statistics)."""


def statistics_table(speed_kmh: float, stats: dict[str, float], paper: dict[str, float] | None = None) -> str:
    """The statistics as a short Markdown table: quantity, EN 50318:2002 range, value, verdict
    and the paper's value when given (the values alone at a speed without ranges)."""
    checks = check_ranges(stats, speed_kmh)
    if checks is None:
        rows = [[SHORT_LABELS[k], STATISTICS[k].format(stats[k])] for k in EN50318]
        title = f"**{speed_kmh:g} km/h**: {no_range_note(speed_kmh)}"
        return "\n".join([title, "", markdown_table(["quantity", "value"], rows, align="lr")])
    rows = []
    for c in checks:
        rng = f"{c.low:g}–{c.high:g}" if c.low != c.high else f"{c.low:g}"
        row = [SHORT_LABELS[c.key], rng, STATISTICS[c.key].format(c.value), "pass" if c.passed else "**FAIL**"]
        rows.append(row + ([STATISTICS[c.key].format(paper[c.key])] if paper else []))
    head = ["quantity", "range", "value", ""] + (["paper"] if paper else [])
    npass = sum(c.passed for c in checks)
    title = f"**EN 50318:2002 Validation 1, {speed_kmh:g} km/h**: {npass} of {len(checks)} inside"
    table = markdown_table(head, rows, align="lrrl" + ("r" if paper else ""), empty=" ")
    return "\n".join([title, "", table])


def values_table(title: str, stats: dict[str, float]) -> str:
    """The statistics alone under `title`: quantity and value (a section the ranges do not
    cover)."""
    lines = [title, f"{'quantity':34s} {'warpcat':>10s}", "-" * 45]
    lines += [f"{STATISTICS[key].titled:34s} {stats[key]:10.2f}" for key in EN50318]
    return "\n".join(lines)


def format_table(speed_kmh: float, stats: dict[str, float], paper: dict[str, float] | None = None) -> str:
    """Validation-1 table: quantity, range, warpcat value, pass/fail (and the paper's value).
    At a speed without ranges: the values alone and a note saying so."""
    checks = check_ranges(stats, speed_kmh)
    if checks is None:
        return values_table(f"EN 50318 statistics, {speed_kmh:g} km/h", stats) + "\n" + no_range_note(speed_kmh)
    head = f"{'quantity':34s} {'range':>14s} {'warpcat':>10s} {'':4s}"
    if paper:
        head += f" {'paper':>8s}"
    lines = [f"EN 50318:2002 Validation 1, {speed_kmh:g} km/h", head, "-" * len(head)]
    for key, c in zip(EN50318, checks):
        rng = f"{c.low:g} - {c.high:g}" if c.low != c.high else f"{c.low:g}"
        line = f"{STATISTICS[key].titled:34s} {rng:>14s} {c.value:10.2f} {'pass' if c.passed else 'FAIL':4s}"
        if paper:
            line += f" {paper[key]:8.2f}"
        lines.append(line)
    npass = sum(c.passed for c in checks)
    lines.append(f"{npass} of {len(checks)} quantities inside the ranges")
    return "\n".join(lines)
