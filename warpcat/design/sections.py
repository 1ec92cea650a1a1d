"""Tension sections and the overlaps that join them (docs/model.md §2.5.1).

A line of one section is its catenary's spans between two held ends. `catenary.sections` cuts the
line's spans (the shorthand's n_spans, or its spans list) into tension sections: each gives its
first and last mast along the line, and neighbouring sections share the spans between the next
one's first mast and this one's last, 2 to 5 of them (an overlap). Over those spans each
section's contact wire follows the overlap's height profile: the section that leaves the running
line rises by `leaving_lift` at the overlap's masts (the last is its anchor), the one that enters
comes down from `entering_lift` (the first is its anchor). The whole catenary of a section is
raised there: its messenger's support at each overlap mast stands the same lift above the
encumbrance. Between masts the lift is linear in x, on top of the span's pre-sag.

Each section is its own wire pair: its own nodes, its own droppers (section by section in the
line's dropper order; an overlap span's droppers once for each section), its own steady arms at
its interior masts; the sections meet only through the pantograph.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from warpcat.design.spans import Layout
from warpcat.errors import DesignError

MAX_LIFT = 2.0
"""Largest lift of a contact wire over the working height at an overlap mast [m]."""
OVERLAP_SPANS = (2, 5)
"""Fewest and most spans an overlap may share."""
MAX_SECTIONS = 20


def default_lift(spans: int) -> list[float]:
    """The leaving wire's lifts over an overlap of `spans` spans when none are given [m]: at working
    height to the overlap's last mast but two, 150 mm up at the next, 500 mm at its anchor."""
    return [0.0] * (spans - 1) + [0.15, 0.5]


@dataclass
class Overlap:
    """The height profiles of the two contact wires over one overlap."""

    leaving_lift: list[float] | None = None
    """The leaving section's contact-wire lift above the working height at the overlap's masts [m],
    one a mast (spans + 1), the last its anchor; None: default_lift."""
    entering_lift: list[float] | None = None
    """The entering section's, the first its anchor; None: leaving_lift reversed."""

    def lifts(self, spans: int) -> tuple[list[float], list[float]]:
        """(leaving, entering) over an overlap of `spans` spans, defaults filled in."""
        leaving = self.leaving_lift if self.leaving_lift is not None else default_lift(spans)
        entering = self.entering_lift if self.entering_lift is not None else list(reversed(leaving))
        return leaving, entering


@dataclass
class WireValues:
    """What one section's wire has of its own (warpcat.design.spec.Wire's fields); a field left
    None is the catenary's."""

    tension: float | None = None
    """Axial tension [N]: the section's own tensioning (balance weights or a fixed anchor's)."""
    linear_density: float | None = None
    """Mass per unit length [kg/m]."""
    bending_stiffness: float | None = None
    """Bending stiffness EI [N m^2]."""
    axial_stiffness: float | None = None
    """Axial stiffness EA [N] (the nonlinear statics only)."""


@dataclass
class SectionWires:
    """One section's own wires; None: the catenary's contact and messenger wires."""

    contact_wire: WireValues | None = None
    messenger_wire: WireValues | None = None


@dataclass
class Sections:
    """The tension sections of a line and the overlaps that join them."""

    starts: list[int]
    """Each section's first mast along the line (masts counted from 0 at the line's start),
    first section first: starts = [0, 17] with ends = [20, 37] is two sections sharing spans 18-20."""
    ends: list[int]
    """Each section's last mast along the line."""
    overlaps: list[Overlap] | None = None
    """The wires' height profiles over each overlap, first first (one fewer than the sections);
    None: the defaults over every overlap."""
    wires: list[SectionWires] | None = None
    """Each section's own wires, one table a section, first first (an empty table: the
    catenary's); None: every section has the catenary's contact and messenger wires."""

    def spans(self) -> list[int]:
        """Spans each overlap shares."""
        return [e - s for e, s in zip(self.ends[:-1], self.starts[1:])]

    def lifts(self) -> tuple[list[list[float]], list[list[float]]]:
        """(leaving, entering) lift profiles of every overlap, defaults filled in."""
        given = self.overlaps if self.overlaps is not None else [Overlap() for _ in self.spans()]
        pairs = [o.lifts(m) for o, m in zip(given, self.spans())]
        return [p[0] for p in pairs], [p[1] for p in pairs]

    def validate(self, path: str, n_spans: int) -> None:
        starts, ends = self.starts, self.ends
        for name, v in (("starts", starts), ("ends", ends)):
            if not (isinstance(v, list) and 2 <= len(v) <= MAX_SECTIONS and all(isinstance(k, int) for k in v)):
                raise DesignError(f"{path}.{name}", v, f"needs 2 to {MAX_SECTIONS} masts, one a section (integers)")
        if len(starts) != len(ends):
            raise DesignError(f"{path}.ends", ends, f"needs one last mast per section: {len(starts)}")
        for i, (a, b) in enumerate(zip(starts, ends)):
            if not 0 <= a < b <= n_spans:
                raise DesignError(f"{path}.ends[{i}]", b, f"must satisfy {a} (its start) < last <= {n_spans}")
        if starts[0] != 0 or ends[-1] != n_spans:
            raise DesignError(
                f"{path}.starts",
                starts,
                f"the sections must cover the line: the first from mast 0, the last to mast {n_spans}",
            )
        lo, hi = OVERLAP_SPANS
        for i in range(1, len(starts)):
            shared = ends[i - 1] - starts[i]
            if not lo <= shared <= hi:
                raise DesignError(
                    f"{path}.starts[{i}]",
                    starts[i],
                    f"must make section {i} share {lo} to {hi} spans with section {i - 1}, "
                    f"which ends at mast {ends[i - 1]}",
                )
            if i > 1 and starts[i] < ends[i - 2]:
                raise DesignError(
                    f"{path}.starts[{i}]",
                    starts[i],
                    f"starts inside the overlap before it (section {i - 2} ends at mast {ends[i - 2]})",
                )
        if self.wires is not None and not (isinstance(self.wires, list) and len(self.wires) == len(starts)):
            raise DesignError(f"{path}.wires", f"<{len(self.wires)}>", f"needs one table per section: {len(starts)}")
        if self.overlaps is None:
            return
        spans = self.spans()
        if not (isinstance(self.overlaps, list) and len(self.overlaps) == len(spans)):
            raise DesignError(
                f"{path}.overlaps", f"<{len(self.overlaps)}>", f"needs one table per overlap: {len(spans)}"
            )
        for k, (o, ms) in enumerate(zip(self.overlaps, spans)):
            for name in ("leaving_lift", "entering_lift"):
                lift = getattr(o, name)
                if lift is None:
                    continue
                where = f"{path}.overlaps[{k}].{name}"
                if not isinstance(lift, list) or len(lift) != ms + 1:
                    raise DesignError(where, lift, f"needs one lift per overlap mast: {ms + 1} values")
                for i, h in enumerate(lift):
                    if not (isinstance(h, (int, float)) and 0.0 <= h <= MAX_LIFT):
                        raise DesignError(f"{where}[{i}]", h, f"must lie in [0, {MAX_LIFT}] m")


@dataclass(frozen=True)
class Section:
    """One tension section of a line."""

    layout: Layout
    """Its spans (its own masts from 0)."""
    first: int
    """The line's mast where it starts (its first span is the line's span `first`)."""
    masts: np.ndarray
    """Its masts' positions along the line [m], shape (n_spans + 1,)."""
    lift: np.ndarray
    """Contact-wire lift above the working height at each of its masts [m], shape (n_spans + 1,)."""

    @property
    def x0(self) -> float:
        """Its first mast's position along the line [m]."""
        return float(self.masts[0])

    def cw_targets(self) -> np.ndarray:
        """Target CW height at each of its droppers [m]: the pre-sag parabola plus the lift,
        linear between the masts."""
        lay = self.layout
        return lay.presag_targets() + np.interp(lay.dropper_x, lay.masts, self.lift)


@dataclass(frozen=True)
class Line:
    """The sections of a line, first to last."""

    sections: tuple[Section, ...]

    @property
    def n_droppers(self) -> int:
        return sum(s.layout.n_droppers for s in self.sections)

    @property
    def length(self) -> float:
        """From the first section's first mast to the last one's last mast [m]."""
        return float(self.sections[-1].masts[-1])

    @property
    def masts(self) -> np.ndarray:
        """The line's mast positions, first to last [m]: a mast two sections share once."""
        x = np.sort(np.concatenate([s.masts for s in self.sections]))
        return x[np.concatenate([[True], np.diff(x) > 1e-9])]

    @property
    def dropper_x(self) -> np.ndarray:
        """Each dropper's position along the line, section by section [m]."""
        return np.concatenate([s.x0 + s.layout.dropper_x for s in self.sections])

    @property
    def dropper_span(self) -> np.ndarray:
        """The line's span (counted along the line, first mast first) of each dropper, section by
        section: the droppers of two sections in an overlap span share its index."""
        return np.concatenate([s.first + s.layout.dropper_span for s in self.sections])

    @property
    def dropper_section(self) -> np.ndarray:
        """Section of each dropper of the line."""
        return np.repeat(np.arange(len(self.sections)), [s.layout.n_droppers for s in self.sections])

    def cw_targets(self) -> np.ndarray:
        """Target CW height at each dropper of the line [m], section by section."""
        return np.concatenate([s.cw_targets() for s in self.sections])


def _part(layout: Layout, a: int, b: int) -> Layout:
    """Spans a .. b - 1 of `layout` as a layout of their own (masts from 0)."""
    return Layout(
        names=layout.names[a:b],
        lengths=layout.lengths[a:b],
        masts=layout.masts[a : b + 1] - layout.masts[a],
        positions=layout.positions[a:b],
        presags=layout.presags[a:b],
    )


def line(layout: Layout, sections: Sections | None) -> Line:
    """The line of `layout` cut into `sections` (one section with no lift where None)."""
    n = layout.n_spans
    if sections is None:
        return Line((Section(layout=layout, first=0, masts=layout.masts, lift=np.zeros(n + 1)),))
    leaving, entering = sections.lifts()
    out = []
    for s, (a, b) in enumerate(zip(sections.starts, sections.ends)):
        lift = np.zeros(b - a + 1)
        if s > 0:
            lift[: len(entering[s - 1])] = entering[s - 1]
        if s < len(sections.starts) - 1:
            lift[len(lift) - len(leaving[s]) :] = leaving[s]
        out.append(Section(layout=_part(layout, a, b), first=a, masts=layout.masts[a : b + 1], lift=lift))
    return Line(tuple(out))


def one_section_only(sections: Sections | None, what: str) -> None:
    """Refuse a line of several tension sections where `what` takes one section only."""
    if sections is not None:
        raise DesignError(
            "catenary.sections",
            f"<{len(sections.starts)} sections>",
            f"{what} takes a line of one tension section so far",
        )
