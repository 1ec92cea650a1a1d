"""The wires on the rerun timeline: a snapshot sink (warpcat.dynamics.snapshots) that turns each chunk
of frames into 2D geometry and sends it with send_columns, so memory stays one chunk deep.

Per logged variant, under LABEL/wires: the contact and messenger wires (line strips), the
droppers (segments, grey when taut, red when slack), the pantograph (head bar and frame), the
contact point, the masts and a scale (metres along the line, millimetres of height); under
LABEL/droppers: the force of each dropper while the pantograph is within `dropper_reach_m` of
it, named by span and position.

Heights are drawn upward: rerun's 2D views have y pointing down, so a height h [m] is logged
as y = -vscale * h (`drawn_y`), x in metres. With a window, x is measured from the
pantograph, so the view follows it; without one (window 0), x is the position along the line.
The vertical exaggeration `vscale` is chosen, unless given, so that the drawing has the shape
of its panel (WIRE_ASPECT), and is written in the view's name and beside the height scale.

The position timeline begins at the analysis section's start, so that the viewer opens there:
the rows of the run-in before it are logged on the `time` timeline alone (`send_rows`), and the
run-in's last frame is logged at the section's start too, so that every run, whatever its speed,
has its wires drawn at that first instant (as the viewer draws, at any instant, the latest
frame). GeometrySettings.run_in keeps the run-in on both timelines."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from warpcat.dynamics.snapshots import DropperSamples, Frames, SnapshotSink, VariantStatics
from warpcat.errors import DesignError

TAUT = (150, 150, 160)
SLACK = (230, 40, 40)
CW_COLOR = (240, 180, 40)
CW_AWAY_COLOR = (200, 190, 160)
"""A tension section's contact wire while no pantograph touches it (several sections)."""
CONTACT_GAP_M = 1.0e-3
"""A section's contact wire is drawn as touched where a head is within this of it [m] (the drawing
interpolates the nodes linearly; the forces themselves are in the force plots)."""
MW_COLOR = (90, 160, 230)
PANTOGRAPH_COLORS = ((213, 94, 0), (0, 114, 178), (204, 121, 167), (0, 158, 115))
"""Each pantograph's colour in every view, first first (Okabe and Ito's colour-blind-safe
vermillion, blue, reddish purple, bluish green)."""
DROPPER_COLORS = ((230, 159, 0), (86, 180, 233), (0, 158, 115), (204, 121, 167), (0, 114, 178), (213, 94, 0))
"""The dropper forces' colours, dropper by dropper along the line (Okabe and Ito's set without
its yellow and black): the droppers within reach of the pantograph all differ."""
MAST_COLOR = (120, 120, 120)
SCALE_COLOR = (70, 70, 70)
HEAD_HALF_WIDTH_M = 1.0
"""Half the drawn head width along the track [m] (drawing only)."""
FRAME_DROP_M = (0.15, 0.35)
"""Drawn height of the frame's knee and of the roof below the head [m], before the vertical
scale (drawing only; the masses' motion is drawn on top of these offsets)."""
WIRE_ASPECT = 5.0
"""Width over height of the wire drawing with the automatic vertical scale: the shape of the
wire panel of the run layout (warpcat.viz.recording) on a 1600 x 1000 screen."""
ABOVE_M, BELOW_M = 0.25, 0.6
"""Drawn margins above the messenger's height at the masts and below the contact wire's
design level (room for the pantograph frame and the length scale) [m]."""
HEIGHT_TICK_MM = 200
"""Spacing of the height scale's ticks [mm]."""
NICE = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)


POSITION = "position_mm"
"""The timeline of positions along the line, in millimetres (the unit is in its name)."""


def time_columns(t: np.ndarray, x: np.ndarray) -> list:
    """The two timelines of every logged row: `time` [s] and `position_mm`, the pantograph's
    position x [m] in whole millimetres."""
    import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

    return [
        rr.TimeColumn("time", duration=t),
        rr.TimeColumn(POSITION, sequence=np.rint(x * 1000.0).astype(np.int64)),
    ]


def opening_mm(x0: float, speed_ms: float, dt: float, frame_every: int, a0: float) -> int:
    """The position [mm] of a run's last geometry frame at or before a0 [m] (a frame every
    frame_every steps of dt [s], from x0 [m] at speed_ms), computed as WireSink.frames computes
    a frame's position, so that the two agree to the millimetre."""
    k = max(0, int(np.floor((a0 - x0) / (speed_ms * dt * frame_every) + 1e-9)))
    t = np.array([k * frame_every]) * dt
    return int(np.rint((x0 + speed_ms * t) * 1000.0)[0])


def send_rows(rec, path: str, t: np.ndarray, x: np.ndarray, columns, start_mm: int | None) -> None:
    """Send rows at times t [s] and positions x [m] (increasing), `columns(rows)` building the
    columns of a slice of them: the rows before start_mm on the `time` timeline alone (the
    run-in), the others on both timelines; start_mm None: every row on both."""
    import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

    k = 0 if start_mm is None else int(np.searchsorted(np.rint(x * 1000.0), start_mm))
    if k > 0:
        rr.send_columns(
            path, indexes=[rr.TimeColumn("time", duration=t[:k])], columns=columns(slice(0, k)), recording=rec
        )
    if k < len(t):
        rr.send_columns(path, indexes=time_columns(t[k:], x[k:]), columns=columns(slice(k, None)), recording=rec)


@dataclass
class GeometrySettings:
    fps: float = 25.0
    """Frames per simulated second."""
    window_m: float = 150.0
    """Width of the view around the pantograph [m]; 0: the whole line."""
    vscale: float | None = None
    """Vertical exaggeration of the drawn geometry; None: chosen so the drawing fills its panel."""
    dropper_reach_m: float = 10.0
    """Dropper forces are logged while the pantograph is within this distance [m]."""
    run_in: bool = False
    """Keep the run-in before the analysis section on the position timeline (the viewer then
    opens at the run's start); by default it is on the `time` timeline only."""

    def check(self) -> None:
        for name, value, low, what in (
            ("rrd_fps", self.fps, 0.0, "frames per simulated second"),
            ("rrd_vscale", 1.0 if self.vscale is None else self.vscale, 0.0, "(vertical exaggeration)"),
        ):
            if not (np.isfinite(value) and value > low):
                raise DesignError(name, value, f"must be a number > {low:g} {what}")
        if not (np.isfinite(self.window_m) and self.window_m >= 0):
            raise DesignError("rrd_window", self.window_m, "must be >= 0 m (0: the whole line)")


@dataclass
class WireFrame:
    """Where and how big the wires are drawn: the exaggeration and the view's bounds."""

    vscale: float
    x_range: tuple[float, float]
    """Drawn x range [m] (relative to the pantograph with a window)."""
    heights: tuple[float, float]
    """Lowest and highest drawn height [m] (the y range is -vscale times these, reversed)."""
    window_m: float
    line_m: float
    """Length of the line [m]."""
    behind: float = 0.0
    """A train's length from its first pantograph to its last [m]: the window reaches that far
    further back."""

    @property
    def y_range(self) -> tuple[float, float]:
        return (drawn_y(self.vscale, self.heights[1]), drawn_y(self.vscale, self.heights[0]))

    def title(self) -> str:
        half = self.window_m / 2
        if self.window_m <= 0:
            where = "whole line"
        elif self.behind > 0:
            where = f"{self.window_m + self.behind:g} m, {half:g} m ahead of P1 to {half:g} m behind the last"
        else:
            where = f"{self.window_m:g} m around the pantograph"
        return f"wires, heights ×{self.vscale:g} ({where})"


def pantograph_name(q: int, offset: float) -> str:
    """Pantograph q's name in a train: P1, then P2 (-200 m), ... (its offset behind the first)."""
    return "P1" if q == 0 else f"P{q + 1} (−{offset:g} m)"


def drawn_y(vscale: float, height):
    """The y a height [m] is logged at: rerun's 2D y points down."""
    return -vscale * np.asarray(height, dtype=np.float64) if np.ndim(height) else -vscale * float(height)


def nice_below(value: float) -> float:
    """The largest of NICE times a power of ten that is <= value."""
    p = 10.0 ** np.floor(np.log10(value))
    return max(n * p for n in NICE if n * p <= value * (1 + 1e-12))


def wire_frame(settings: GeometrySettings, encumbrance: float, line_m: float, behind: float = 0.0) -> WireFrame:
    """The drawing's frame for a line of `line_m` metres whose messenger is `encumbrance` above
    the contact wire at the masts, under a train whose last pantograph is `behind` metres
    behind its first (x relative to the first pantograph with a window)."""
    if settings.window_m > 0:
        half = settings.window_m / 2
        w = settings.window_m + behind
        x_range = (-half - behind - 0.06 * w, half + 0.01 * w)
    else:
        x_range = (-0.06 * line_m, 1.01 * line_m)
    heights = (-BELOW_M, encumbrance + ABOVE_M)
    width = x_range[1] - x_range[0]
    if settings.vscale is None:
        vscale = nice_below(width / (WIRE_ASPECT * (heights[1] - heights[0])))
    else:
        vscale = float(settings.vscale)
    return WireFrame(vscale, x_range, heights, settings.window_m, line_m, behind)


def dropper_names(mesh) -> list[str]:
    """'span S dropper D' of every dropper (both counted from 1 along the line), with its
    position [m]; on a line of several sections 'section C span S dropper D', D counted within
    the section's span."""
    xd = mesh.x[mesh.dropper_nodes]
    c = mesh.chain_starts
    chain = np.searchsorted(c, mesh.dropper_nodes, side="right") - 1
    mast_x = np.unique(np.round(mesh.x[mesh.mast_nodes], 9))  # the line's masts, shared ones once
    span = np.searchsorted(mast_x, xd, side="right")  # 1 in the first span
    names = []
    for j, (s, x) in enumerate(zip(span, xd)):
        k = int(np.sum((span[:j] == s) & (chain[:j] == chain[j]))) + 1
        section = f"section {chain[j] + 1} " if mesh.nchain > 1 else ""
        names.append(f"{section}span {s} dropper {k} ({x:.1f} m)")
    return names


def dropper_path(name: str) -> str:
    """Entity path part of a dropper name: span_SS/dropper_D."""
    s, d = name.split()[1], name.split()[3]
    return f"span_{int(s):02d}/dropper_{int(d)}"


def _part(f: Frames, rows: slice) -> Frames:
    return Frames(f.variant, f.step[rows], f.cw[rows], f.mw[rows], f.stages[rows])


class WireSink(SnapshotSink):
    """Logs the snapshots of a run to a rerun RecordingStream; `labels` maps a batch variant
    to its entity path prefix. `dropper_max` holds the largest logged dropper force of each
    variant (for the plot's range); `start_mm` is where the position timeline begins (the analysis
    section's start `opens_at` [m], in mm; None: at the run's start) and `opening_mm` each
    variant's last frame at or before it, also logged at start_mm."""

    def __init__(
        self,
        rec,
        labels: dict[int, str],
        x0: float,
        settings: GeometrySettings,
        frame: WireFrame,
        opens_at: float | None = None,
    ):
        self.rec, self.labels, self.x0, self.settings, self.frame = rec, labels, x0, settings, frame
        self.opens_at = None if settings.run_in else opens_at
        self.frames_logged = 0
        self.pending: dict[tuple[int, int], list] = {}
        self.dropper_max: dict[int, float] = {}
        self.start_mm: int | None = None
        self.opening_mm: dict[int, int] = {}

    def start(self, mesh, dt, record_dt, statics: list[VariantStatics], frame_every: int = 1) -> None:
        import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

        self.mesh, self.dt, self.record_dt = mesh, dt, record_dt
        self.statics = {s.variant: s for s in statics}
        if self.opens_at is not None:
            self.start_mm = int(np.rint(self.opens_at * 1000.0))
            self.opening_mm = {
                s.variant: opening_mm(self.x0, s.speed_ms, dt, frame_every, self.opens_at) for s in statics
            }
        self.x = mesh.x
        c = mesh.chain_starts
        self.chains = list(zip(c[:-1], c[1:]))
        self.mast_x = mesh.x[mesh.mast_nodes]
        self.dropper_x = mesh.x[mesh.dropper_nodes]
        self.dropper_names = dropper_names(mesh)
        for s in statics:
            name = self.labels[s.variant]
            fr = self.frame  # the settings go with the geometry (warpcat view)
            self.rec.log(
                f"{name}/wires",
                rr.AnyValues(fps=self.settings.fps, window_m=fr.window_m, vscale=fr.vscale, line_m=fr.line_m),
                static=True,
            )
            self._log_scale(name)
            # the state at time 0 (step 2), so the view has a picture from the first instant
            self.frames(
                Frames(
                    variant=s.variant,
                    step=np.array([-1]),
                    cw=s.u2[0::4][None, :],
                    mw=s.u2[2::4][None, :],
                    stages=s.y_panto[None, :],
                )
            )

    def _log_scale(self, name: str) -> None:
        """A length scale along the bottom and a height scale on the left, both static."""
        import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

        fr, sc = self.frame, self.frame.vscale
        y_ruler = drawn_y(sc, -0.45)
        x_lo, x_hi = (-fr.window_m / 2 - fr.behind, fr.window_m / 2) if fr.window_m > 0 else (0.0, fr.line_m)
        step = nice_below((x_hi - x_lo) / (5 if fr.behind == 0 else 7))
        ticks = np.arange(np.ceil(x_lo / step) * step, x_hi + 1e-9, step)
        strips = [[[x_lo, y_ruler], [x_hi, y_ruler]]] + [[[t, y_ruler], [t, y_ruler + 0.6]] for t in ticks]
        if fr.window_m > 0:
            zero = "0 (P1)" if fr.behind > 0 else "0 (pantograph)"
            labels = [f"{t:+g} m" if t else zero for t in ticks]
        else:
            labels = [f"{t:g} m" for t in ticks]
        x_bar = fr.x_range[0] + 0.005 * (fr.x_range[1] - fr.x_range[0])
        x_text = x_bar + 0.03 * (fr.x_range[1] - fr.x_range[0])
        top_mm = int(np.floor((fr.heights[1] - ABOVE_M) * 1000 / HEIGHT_TICK_MM) * HEIGHT_TICK_MM)
        hticks = np.arange(0, top_mm + 1, HEIGHT_TICK_MM)
        strips.append([[x_bar, drawn_y(sc, 0.0)], [x_bar, drawn_y(sc, top_mm / 1000)]])
        strips += [[[x_bar, drawn_y(sc, h / 1000)], [x_bar + 1.0, drawn_y(sc, h / 1000)]] for h in hticks]
        self.rec.log(
            f"{name}/wires/scale/lines",
            rr.LineStrips2D(strips, colors=[SCALE_COLOR], radii=rr.Radius.ui_points(0.75)),
            static=True,
        )
        pos = [[t, y_ruler - 0.8] for t in ticks] + [[x_text, drawn_y(sc, h / 1000)] for h in hticks]
        text = labels + [f"{h} mm" for h in hticks]
        pos.append([x_text + 0.1 * (fr.x_range[1] - fr.x_range[0]), drawn_y(sc, top_mm / 1000 + 0.12)])
        text.append(f"heights above the CW design level, ×{sc:g}")
        self.rec.log(
            f"{name}/wires/scale/labels",
            rr.Points2D(pos, labels=text, colors=[SCALE_COLOR], radii=rr.Radius.ui_points(0.1), show_labels=True),
            static=True,
        )

    def frames(self, f: Frames) -> None:
        """Log a chunk of frames: those of the run-in (before start_mm) on the time timeline
        alone, the others on both; the run-in's last frame also at start_mm on the position
        timeline, where the viewer opens."""
        import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

        st = self.statics[f.variant]
        t = (f.step + 1) * self.dt
        xp = self.x0 + st.speed_ms * t
        start = self.start_mm
        if start is None:
            self._log_frames(f, xp, time_columns(t, xp))
            return
        mm = np.rint(xp * 1000.0)
        k = int(np.searchsorted(mm, start))
        if k > 0:
            self._log_frames(_part(f, slice(0, k)), xp[:k], [rr.TimeColumn("time", duration=t[:k])])
            last = np.flatnonzero(mm[:k] == self.opening_mm[f.variant])
            if len(last):  # what the wire view shows at start_mm: the latest frame before it
                j = slice(int(last[0]), int(last[0]) + 1)
                self._log_frames(_part(f, j), xp[j], [rr.TimeColumn(POSITION, sequence=[start])], copy=True)
        if k < len(t):
            self._log_frames(_part(f, slice(k, None)), xp[k:], time_columns(t[k:], xp[k:]))

    def _log_frames(self, f: Frames, xp: np.ndarray, idx: list, copy: bool = False) -> None:
        """Send frames f, the pantograph at xp [m], at the time-line indexes idx (`copy`: frames
        sent already, not counted again in frames_logged)."""
        import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

        st = self.statics[f.variant]
        name = self.labels[f.variant]
        sc = self.frame.vscale
        cw = st.y1[0::4][None, :] + f.cw
        mw = st.y1[2::4][None, :] + f.mw
        nodes = self.mesh.dropper_nodes
        nd = len(nodes)
        cw_strips, mw_strips, cw_colors, drops, drop_colors, drop_n = [], [], [], [], [], []
        panto, contact, masts, mast_n, panto_n, panto_colors, contact_colors, names = [], [], [], [], [], [], [], []
        train = len(st.offsets) > 1
        half = self.settings.window_m / 2
        roof = drawn_y(sc, -FRAME_DROP_M[1])
        mast_top = drawn_y(sc, self.frame.heights[1] - 0.1)
        for k in range(len(xp)):
            ref = xp[k] if half > 0 else 0.0
            back = self.frame.behind
            inside = (
                (self.x >= xp[k] - half - back) & (self.x <= xp[k] + half) if half > 0 else np.ones(len(self.x), bool)
            )
            heads = [(xp[k] - off, f.stages[k, hs][0]) for off, hs in zip(st.offsets, st.heads(f.stages.shape[1]))]
            for a, b in self.chains:  # a strip per wire of each tension section
                on = inside.copy()
                on[:a] = on[b:] = False
                xs = self.x[on] - ref
                cw_strips.append(np.column_stack([xs, drawn_y(sc, cw[k, on])]))
                mw_strips.append(np.column_stack([xs, drawn_y(sc, mw[k, on])]))
                if len(self.chains) > 1:
                    xc, yc = self.x[a:b], cw[k, a:b]
                    touched = any(
                        xc[0] <= xq <= xc[-1] and y >= np.interp(xq, xc, yc) - CONTACT_GAP_M for xq, y in heads
                    )
                    cw_colors.append(CW_COLOR if touched else CW_AWAY_COLOR)
            s = f.mw[k, nodes] - f.cw[k, nodes]
            near = (
                (self.dropper_x >= xp[k] - half - back) & (self.dropper_x <= xp[k] + half)
                if half > 0
                else np.ones(nd, bool)
            )
            for j in np.flatnonzero(near):
                xj = self.dropper_x[j] - ref
                drops.append([[xj, drawn_y(sc, cw[k, nodes[j]])], [xj, drawn_y(sc, mw[k, nodes[j]])]])
                drop_colors.append(TAUT if st.e0[j] + s[j] > 0 else SLACK)
            drop_n.append(int(near.sum()))
            shown = 0
            for q, (off, stages) in enumerate(zip(st.offsets, st.heads(f.stages.shape[1]))):
                xq = xp[k] - off
                y = f.stages[k, stages]
                hx, hy = xq - ref, drawn_y(sc, y[0])
                knee = drawn_y(sc, y[1 if len(y) > 1 else 0] - FRAME_DROP_M[0])
                panto.append([[hx - HEAD_HALF_WIDTH_M, hy], [hx + HEAD_HALF_WIDTH_M, hy]])
                panto.append([[hx, hy], [hx - 1.5, knee], [hx, roof]])
                color = PANTOGRAPH_COLORS[q % len(PANTOGRAPH_COLORS)]
                panto_colors += [color, color]
                contact.append([hx, hy])
                contact_colors.append(color)
                names.append(pantograph_name(q, off) if train else "")
                shown += 1
            panto_n.append(shown)
            mk = (
                (self.mast_x >= xp[k] - half - back) & (self.mast_x <= xp[k] + half)
                if half > 0
                else np.ones(len(self.mast_x), bool)
            )
            for xm in self.mast_x[mk]:
                masts.append([[xm - ref, roof], [xm - ref, mast_top]])
            mast_n.append(int(mk.sum()))
        n = len(xp)
        send = rr.send_columns
        nc = len(self.chains)
        if nc == 1:
            cw_cols = rr.LineStrips2D.columns(strips=cw_strips, colors=[CW_COLOR] * n)
            mw_cols = rr.LineStrips2D.columns(strips=mw_strips, colors=[MW_COLOR] * n)
        else:  # each section's wires, the contact wire the head touches in full colour
            cw_cols = rr.LineStrips2D.columns(strips=cw_strips, colors=cw_colors).partition([nc] * n)
            mw_cols = rr.LineStrips2D.columns(strips=mw_strips, colors=[MW_COLOR] * (nc * n)).partition([nc] * n)
        send(f"{name}/wires/contact_wire", indexes=idx, columns=cw_cols, recording=self.rec)
        send(f"{name}/wires/messenger_wire", indexes=idx, columns=mw_cols, recording=self.rec)
        send(
            f"{name}/wires/droppers",
            indexes=idx,
            columns=rr.LineStrips2D.columns(strips=drops, colors=drop_colors).partition(drop_n),
            recording=self.rec,
        )
        send(
            f"{name}/wires/pantograph",
            indexes=idx,
            columns=rr.LineStrips2D.columns(strips=panto, colors=panto_colors).partition([2 * c for c in panto_n]),
            recording=self.rec,
        )
        send(
            f"{name}/wires/contact_point",
            indexes=idx,
            columns=rr.Points2D.columns(
                positions=contact,
                radii=[rr.Radius.ui_points(4.0)] * len(contact),
                colors=contact_colors,
                **({"labels": names, "show_labels": [True] * len(names)} if train else {}),
            ).partition(panto_n),
            recording=self.rec,
        )
        send(
            f"{name}/wires/masts",
            indexes=idx,
            columns=rr.LineStrips2D.columns(strips=masts, colors=[MAST_COLOR] * len(masts)).partition(mast_n),
            recording=self.rec,
        )
        self.frames_logged += 0 if copy else n

    def droppers(self, d: DropperSamples) -> None:
        """Dropper forces while the pantograph is near, held per dropper until it has passed
        (then sent as one column): memory is bounded by the droppers within reach."""
        st = self.statics[d.variant]
        t = (d.sample + 1.0) * self.record_dt  # the state at the interval's end
        xp = self.x0 + st.speed_ms * t
        force = st.k_d * np.maximum(st.e0[None, :] + d.s, 0.0)
        reach = self.settings.dropper_reach_m
        for j in range(force.shape[1]):
            near = np.abs(xp - self.dropper_x[j]) <= reach
            key = (d.variant, j)
            if near.any():
                self.pending.setdefault(key, []).append((t[near], force[near, j]))
                top = float(np.max(force[near, j]))
                self.dropper_max[d.variant] = max(self.dropper_max.get(d.variant, 0.0), top)
            elif key in self.pending:
                self._send_dropper(*key)

    def _send_dropper(self, v: int, j: int) -> None:
        import rerun as rr  # lazy: rerun only for a recording (warpcat report imports this module)

        parts = self.pending.pop((v, j))
        t = np.concatenate([p[0] for p in parts])
        force = np.concatenate([p[1] for p in parts])
        path = f"{self.labels[v]}/droppers/{dropper_path(self.dropper_names[j])}"
        color = DROPPER_COLORS[j % len(DROPPER_COLORS)]  # neighbours apart: the plot shows a few at a time
        self.rec.log(path, rr.SeriesLines(names=self.dropper_names[j], colors=[color]), static=True)
        xp = self.x0 + self.statics[v].speed_ms * t
        send_rows(self.rec, path, t, xp, lambda r: rr.Scalars.columns(scalars=force[r]), self.start_mm)

    def finish(self) -> None:
        for key in list(self.pending):
            self._send_dropper(*key)
