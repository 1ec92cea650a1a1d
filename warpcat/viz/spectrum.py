"""The contact-force spectrum in rerun: the PSD over the analysis section (warpcat.post.spectrum)
drawn as a line in a framed 2D plot, frequency along x up to twice the filter's cut-off, the
PSD on a log scale upward, with the span- and dropper-passing frequencies marked. Static: the
spectrum is one per run, not a function of time."""

from __future__ import annotations

import numpy as np

from warpcat.viz.frame import log_frame, scale

W, H = 100.0, 60.0
"""The plot's box in drawn units (rerun's 2D views keep one aspect ratio)."""
LINE, SPAN, DROPPER = (70, 130, 200), (60, 190, 90), (220, 50, 50)


def log_spectrum(rec, name: str, spectrum: dict, f_max: float) -> None:
    """Under name/spectrum: the PSD line, the frame with ticks and labels, the passing lines."""
    import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

    f = np.asarray(spectrum["frequency_hz"])
    p = np.asarray(spectrum["psd_N2_per_hz"])
    keep = (f <= f_max) & (p > 0)
    f, lp = f[keep], np.log10(p[keep])
    lo, hi = np.floor(lp.min()), np.ceil(lp.max())
    hi = hi if hi > lo else lo + 1
    px, py = scale(0.0, f_max, W), scale(lo, hi, H, up=True)
    rec.log(
        f"{name}/spectrum/psd",
        rr.LineStrips2D([np.column_stack([px(f), py(lp)])], colors=[LINE], radii=rr.Radius.ui_points(1.5)),
        static=True,
    )
    xticks = [(float(px(t)), f"{t:g}") for t in np.arange(0.0, f_max + 1e-9, 10.0 if f_max > 20 else 5.0)]
    yticks = [(float(py(t)), f"1e{int(t)}") for t in np.arange(lo, hi + 1e-9)]
    log_frame(rec, f"{name}/spectrum", W, H, xticks, yticks, "frequency [Hz]", "PSD [N²/Hz]")
    marks, colors, texts, at = [], [], [], []
    for hz, color, what in (
        (spectrum["span_passing_hz"], SPAN, "span passing"),
        (spectrum["dropper_passing_hz"], DROPPER, "dropper passing"),
    ):
        if hz <= f_max:
            marks.append([[float(px(hz)), 0], [float(px(hz)), -H]])
            colors.append(color)
            texts.append(f"{what} {hz:.2f} Hz")
            at.append([W * 0.7, -H - 4.0 - 5.0 * len(at)])
    if marks:
        rec.log(
            f"{name}/spectrum/passing",
            rr.LineStrips2D(marks, colors=colors, radii=rr.Radius.ui_points(1.0), labels=texts, show_labels=False),
            static=True,
        )
        rec.log(
            f"{name}/spectrum/passing_labels",
            rr.Points2D(at, labels=texts, radii=rr.Radius.ui_points(0.1), colors=colors, show_labels=True),
            static=True,
        )
