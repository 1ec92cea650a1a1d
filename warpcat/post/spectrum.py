"""The contact-force spectrum: the power spectral density (Welch, scipy.signal) of the filtered
contact force over the analysis section, with the frequencies at which the pantograph passes a
span and a dropper. The record's mean is removed once; then segments of half the record,
overlapping by half (three segments, no further detrending), so that the span-passing
frequency is resolved and the slow part of the force stays in the spectrum.

The window is rectangular. The analysis section is two spans long and its force is not
stationary over it, so a tapering window weights its parts unevenly. With a Hann window the
PSD's integral was 0.857, 0.859 and 1.008 of the variance at 200, 250 and 300 km/h; with the
rectangular one it was 0.993, 1.001 and 0.983. The price is more leakage (sidelobes at −13 dB).
The integral is checked against the record's variance in the tests (within 5 %)."""

from __future__ import annotations

import numpy as np
from scipy import signal

from warpcat.post import en50318 as en


def psd(force: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies [Hz], one-sided PSD [N^2/Hz]) of a force record sampled at fs [Hz]."""
    x = np.asarray(force, dtype=np.float64)
    x = x - np.mean(x)  # the record's mean, once: each segment keeps its slow part
    nperseg = max(8, len(x) // 2)
    return signal.welch(x, fs=fs, window="boxcar", nperseg=nperseg, noverlap=nperseg // 2, detrend=False)


def passing_frequencies(speed_kmh: float, catenary, section: tuple[float, float]) -> tuple[float, float]:
    """(span-passing, dropper-passing) frequencies [Hz] over the spans of the section [m] (all
    spans where none lies wholly inside): the speed over their mean length and over their mean
    dropper spacing (their length over their number of droppers)."""
    lay = catenary.layout()
    k = lay.spans_within(*section)
    n = len(k)
    span = float(np.sum(lay.lengths[k])) / n
    droppers = sum(len(lay.positions[i]) for i in k) / n
    v = speed_kmh / 3.6
    return v / span, v * droppers / span


GRID_HZ = np.arange(0.0, 25.0 + 1e-9, 0.25)
"""The frequencies [Hz] a campaign report draws its spectra at (on_grid): to the filter's 20 Hz and past it."""


def on_grid(frequency_hz, psd) -> np.ndarray:
    """A PSD [N^2/Hz] at its frequencies interpolated (linearly) at GRID_HZ, for a plot."""
    return np.interp(GRID_HZ, frequency_hz, psd)


def run_spectrum(result, v: int) -> dict:
    """The spectrum of variant v of a BatchResult: the filtered force over the analysis
    section (as the EN 50318 statistics take it), its PSD, the passing frequencies, and the
    PSD's integral beside the record's variance."""
    design = result.design
    run = design.run
    n = result.answer_nrec(v)  # the window of the statistics (warpcat.post.window)
    a0, a1 = run.analysis_range(design.catenary)
    filtered = en.lowpass(result.fc[v, :n], 1.0 / result.record_dt, run.filter_hz)
    x = result.sample_x(v)[:n]
    section = filtered[(x >= a0) & (x <= a1)]
    f, p = psd(section, 1.0 / result.record_dt)
    span_hz, dropper_hz = passing_frequencies(float(result.speed_kmh[v]), design.catenary, (a0, a1))
    return {
        "frequency_hz": f.tolist(),
        "psd_N2_per_hz": p.tolist(),
        "span_passing_hz": span_hz,
        "dropper_passing_hz": dropper_hz,
        "integral_N2": float(np.sum(p) * (f[1] - f[0])),
        "variance_N2": float(np.var(section)),
        "method": "Welch, rectangular window, the record's mean removed, segments of half the record "
        "overlapping by half",
    }


def plot(result, v: int, path, title: str = "") -> None:
    """The filtered force over the run (analysis section shaded) and its spectrum, as a PNG."""
    import matplotlib  # lazy: matplotlib only where a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy, as above

    design = result.design
    run = design.run
    n = result.nrec(v)
    a0, a1 = run.analysis_range(design.catenary)
    x = result.sample_x(v)
    filtered = en.lowpass(result.fc[v, :n], 1.0 / result.record_dt, run.filter_hz)
    s = run_spectrum(result, v)
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(9, 6.5), constrained_layout=True)
    ax0.plot(x, result.fc[v, :n], color="0.7", lw=0.6, label="raw")
    ax0.plot(x, filtered, color="tab:orange", lw=1.2, label=f"filtered {run.filter_hz:g} Hz")
    ax0.axvspan(a0, a1, color="tab:green", alpha=0.12, label=f"analysis section {a0:g}–{a1:g} m")
    ax0.set_xlabel("pantograph position [m]")
    ax0.set_ylabel("contact force [N]")
    top = float(np.max(result.fc[v, :n]))
    ax0.set_ylim(min(0.0, float(np.min(result.fc[v, :n]))), 1.3 * top)  # room for the legend above the data
    ax0.legend(loc="upper right", fontsize=8, ncol=3)
    ax0.set_title(title or f"contact force at {float(result.speed_kmh[v]):g} km/h")
    f, p = np.array(s["frequency_hz"]), np.array(s["psd_N2_per_hz"])
    keep = f <= 2 * run.filter_hz
    ax1.semilogy(f[keep], np.maximum(p[keep], 1e-12), color="tab:blue")
    ax1.axvline(
        s["span_passing_hz"], color="tab:green", ls="--", lw=1.0, label=f"span passing {s['span_passing_hz']:.2f} Hz"
    )
    hz = s["dropper_passing_hz"]
    for k in range(1, 4):
        if k * hz <= 2 * run.filter_hz:
            label = f"dropper passing {hz:.2f} Hz and its harmonics" if k == 1 else None
            ax1.axvline(k * hz, color="tab:red", ls=":", lw=1.2, label=label)
    ax1.set_xlabel("frequency [Hz]")
    ax1.set_ylabel("PSD [N²/Hz]")
    ax1.legend(loc="upper right", fontsize=8)
    ax1.set_title(
        f"spectrum over the analysis section: integral {s['integral_N2']:.0f} N², variance {s['variance_N2']:.0f} N²"
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
