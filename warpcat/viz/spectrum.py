"""The contact-force spectrum in rerun: the PSD over the analysis section (warpcat.post.spectrum)
drawn as a line in a framed 2D plot, frequency along x up to twice the filter's cut-off, the
PSD on a log scale upward, with the span- and dropper-passing frequencies marked. Static: the
spectrum is one per run, not a function of time."""

from __future__ import annotations

import numpy as np

W, H = 100.0, 60.0
"""The plot's box in drawn units (rerun's 2D views keep one aspect ratio)."""
FRAME, LINE, SPAN, DROPPER = (120, 120, 120), (70, 130, 200), (60, 190, 90), (220, 50, 50)


def log_spectrum(rec, name: str, spectrum: dict, f_max: float) -> None:
    """Under name/spectrum: the PSD line, the frame with ticks and labels, the passing lines."""
    import rerun as rr

    f = np.asarray(spectrum["frequency_hz"])
    p = np.asarray(spectrum["psd_N2_per_hz"])
    keep = (f <= f_max) & (p > 0)
    f, lp = f[keep], np.log10(p[keep])
    lo, hi = np.floor(lp.min()), np.ceil(lp.max())
    hi = hi if hi > lo else lo + 1

    def px(hz):
        return np.asarray(hz) / f_max * W

    def py(log_p):  # rerun's 2D y points down: larger PSD drawn higher
        return -(np.asarray(log_p) - lo) / (hi - lo) * H

    rec.log(
        f"{name}/spectrum/psd",
        rr.LineStrips2D([np.column_stack([px(f), py(lp)])], colors=[LINE], radii=rr.Radius.ui_points(1.5)),
        static=True,
    )
    xticks = np.arange(0.0, f_max + 1e-9, 10.0 if f_max > 20 else 5.0)
    yticks = np.arange(lo, hi + 1e-9)
    frame = [[[0, 0], [W, 0], [W, -H], [0, -H], [0, 0]]]
    frame += [[[px(t), 0], [px(t), 1.5]] for t in xticks] + [[[0, py(t)], [-1.5, py(t)]] for t in yticks]
    rec.log(
        f"{name}/spectrum/frame", rr.LineStrips2D(frame, colors=[FRAME], radii=rr.Radius.ui_points(1.0)), static=True
    )
    marks, colors, texts, at = [], [], [], []
    for hz, color, what in (
        (spectrum["span_passing_hz"], SPAN, "span passing"),
        (spectrum["dropper_passing_hz"], DROPPER, "dropper passing"),
    ):
        if hz <= f_max:
            marks.append([[px(hz), 0], [px(hz), -H]])
            colors.append(color)
            texts.append(f"{what} {hz:.2f} Hz")
            at.append([W * 0.7, -H - 4.0 - 5.0 * len(at)])
    if marks:
        rec.log(
            f"{name}/spectrum/passing",
            rr.LineStrips2D(marks, colors=colors, radii=rr.Radius.ui_points(1.0), labels=texts, show_labels=False),
            static=True,
        )
    pos = [[px(t), 5.0] for t in xticks] + [[-9.0, py(t)] for t in yticks] + at
    text = [f"{t:g}" for t in xticks] + [f"1e{int(t)}" for t in yticks] + texts
    pos += [[W / 2, 11.0], [W * 0.1, -H - 4.0]]
    text += ["frequency [Hz]", "PSD [N²/Hz]"]
    rec.log(
        f"{name}/spectrum/labels",
        rr.Points2D(pos, labels=text, radii=rr.Radius.ui_points(0.1), colors=[(200, 200, 200)], show_labels=True),
        static=True,
    )
