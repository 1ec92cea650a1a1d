"""Tension sections and the overlaps that join them (docs/model.md §2.4).

A line of one section is its catenary's layout between two held ends. A line of several
sections repeats that catenary: section s starts `s (n - m)` spans along, n the catenary's
spans and m the overlap's, so neighbouring sections share m spans. Over those spans each
section's contact wire follows the overlap's height profile: the section that leaves the
running line rises by `leaving_lift` at the overlap's masts (the last is its anchor), the one
that enters comes down from `entering_lift` (the first is its anchor). The whole catenary of a
section is raised there: its messenger's support at each overlap mast stands the same lift
above the encumbrance. Between masts the lift is linear in x, on top of the span's pre-sag.

Each section is its own wire pair: its own nodes, its own droppers (section by section in the
line's dropper order), its own steady arms at its interior masts; the sections meet only
through the pantograph.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from warpcat.checks import check_int_range
from warpcat.design.spans import Layout
from warpcat.errors import DesignError

MAX_LIFT = 2.0
"""Largest lift of a contact wire over the working height at an overlap mast [m]."""


@dataclass
class Overlap:
    """Where neighbouring tension sections of a line meet."""

    sections: int = 2
    """Tension sections of the line [-]: each is the catenary's spans."""
    spans: int = 3
    """Spans each overlap shares between the two sections it joins [-], 2 to 5."""
    leaving_lift: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.15, 0.5])
    """Lift of the leaving section's contact wire above the working height at the overlap's
    masts, first to last [m], spans + 1 values; the last is the wire's anchor."""
    entering_lift: list[float] = field(default_factory=lambda: [0.5, 0.15, 0.0, 0.0])
    """Lift of the entering section's contact wire at the same masts [m], spans + 1 values; the
    first is its anchor."""

    def validate(self, path: str, n_spans: int, lengths: np.ndarray) -> None:
        check_int_range(f"{path}.sections", self.sections, 2, 20)
        check_int_range(f"{path}.spans", self.spans, 2, 5)
        m = self.spans
        if self.sections > 2 and n_spans < 2 * m + 1:
            raise DesignError(
                f"{path}.spans",
                m,
                f"leaves a middle section of {n_spans} spans no span of its own (at most {(n_spans - 1) // 2})",
            )
        if n_spans < m + 1:
            raise DesignError(f"{path}.spans", m, f"must be below the section's {n_spans} spans")
        if not np.allclose(lengths[-m:], lengths[:m], rtol=0.0, atol=1e-9):
            raise DesignError(
                f"{path}.spans",
                m,
                "the section's last spans must match its first ones in length, since the two are the same spans of "
                f"the line: {list(lengths[-m:])} against {list(lengths[:m])} m",
            )
        for name in ("leaving_lift", "entering_lift"):
            lift = getattr(self, name)
            if not isinstance(lift, list) or len(lift) != m + 1:
                raise DesignError(f"{path}.{name}", lift, f"needs one lift per overlap mast: {m + 1} values")
            for i, h in enumerate(lift):
                if not (isinstance(h, (int, float)) and 0.0 <= h <= MAX_LIFT):
                    raise DesignError(f"{path}.{name}[{i}]", h, f"must lie in [0, {MAX_LIFT}] m")


@dataclass(frozen=True)
class Section:
    """One tension section of a line."""

    layout: Layout
    """Its spans (its own masts from 0)."""
    x0: float
    """Its first mast's position along the line [m]."""
    lift: np.ndarray
    """Contact-wire lift above the working height at each of its masts [m], shape (n_spans + 1,)."""

    @property
    def masts(self) -> np.ndarray:
        """Its masts' positions along the line [m]."""
        return self.x0 + self.layout.masts

    def cw_targets(self) -> np.ndarray:
        """Target CW height at each of its droppers [m]: the pre-sag parabola plus the lift,
        linear between the masts."""
        lay = self.layout
        return lay.presag_targets() + np.interp(lay.dropper_x, lay.masts, self.lift)


@dataclass(frozen=True)
class Line:
    """The sections of a line, first to last."""

    sections: tuple[Section, ...]
    shared: int = 0
    """Spans neighbouring sections share (0: one section)."""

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
        out, first = [], 0
        for s in self.sections:
            out.append(first + s.layout.dropper_span)
            first += s.layout.n_spans - self.shared
        return np.concatenate(out)

    @property
    def dropper_section(self) -> np.ndarray:
        """Section of each dropper of the line."""
        return np.repeat(np.arange(len(self.sections)), [s.layout.n_droppers for s in self.sections])

    def cw_targets(self) -> np.ndarray:
        """Target CW height at each dropper of the line [m], section by section."""
        return np.concatenate([s.cw_targets() for s in self.sections])


def line(layout: Layout, overlap: Overlap | None) -> Line:
    """The line of `layout` repeated as `overlap` says (one section with no lift where None)."""
    n = layout.n_spans
    if overlap is None:
        return Line((Section(layout=layout, x0=0.0, lift=np.zeros(n + 1)),))
    m, ns = overlap.spans, overlap.sections
    step = float(layout.masts[n - m])
    out = []
    for s in range(ns):
        lift = np.zeros(n + 1)
        if s > 0:
            lift[: m + 1] = overlap.entering_lift
        if s < ns - 1:
            lift[n - m :] = overlap.leaving_lift
        out.append(Section(layout=layout, x0=s * step, lift=lift))
    return Line(tuple(out), shared=m)


def one_section_only(overlap: Overlap | None, what: str) -> None:
    """Refuse a line of several tension sections where `what` takes one section only."""
    if overlap is not None:
        raise DesignError(
            "catenary.overlap",
            f"<{overlap.sections} sections>",
            f"{what} takes a line of one tension section so far; a line of several runs on the float64 "
            "reference (warpcat.reference.scipy_newmark.reference_run)",
        )
