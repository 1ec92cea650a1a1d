"""Spans of a line: each span names a span type (its length, dropper positions and pre-sag).

A design gives either the uniform shorthand (``n_spans`` spans of ``span_length`` with
``droppers.positions`` and ``presag``) or a list: ``spans = ["a", "a", "b", ...]`` naming the
``[[catenary.span_types]]`` tables. Both become one Layout, and everything downstream (mesh,
statics, form-finding, the run and analysis ranges, the spectrum, the drawing) reads the
layout only, so the shorthand and its list give the same figures bitwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from warpcat.checks import check_positive
from warpcat.errors import DesignError


@dataclass
class SpanType:
    """One kind of span: its length, where its droppers hang, and its contact-wire pre-sag."""

    name: str
    """Name the `spans` list refers to."""
    length: float
    """Span length [m], mast to mast."""
    dropper_positions: list[float]
    """Dropper positions from the span's first mast [m], increasing, inside the span."""
    presag: float = 0.0
    """Contact-wire pre-sag at mid-span [m] (positive down)."""

    def validate(self, path: str, encumbrance: float) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise DesignError(f"{path}.name", self.name, "must be a non-empty string")
        check_positive(f"{path}.length", self.length, "m")
        check_positions(f"{path}.dropper_positions", self.dropper_positions, self.length)
        check_presag(f"{path}.presag", self.presag, encumbrance)


def check_positions(path: str, positions, span_length: float) -> None:
    """Refuse dropper positions that are missing, outside (0, span_length) or not increasing."""
    if not positions:
        raise DesignError(path, positions, "needs at least one dropper")
    last = 0.0
    for i, p in enumerate(positions):
        if not (isinstance(p, (int, float)) and 0.0 < p < span_length):
            raise DesignError(f"{path}[{i}]", p, f"must lie strictly inside the span, 0 < x < {span_length} m")
        if p <= last and i > 0:
            raise DesignError(f"{path}[{i}]", p, f"must be larger than the previous position {last} m")
        last = p


def check_presag(path: str, presag, encumbrance: float) -> None:
    if not (isinstance(presag, (int, float)) and 0.0 <= presag < encumbrance):
        raise DesignError(path, presag, f"must be >= 0 m and below the encumbrance {encumbrance} m")


@dataclass(frozen=True)
class Layout:
    """The line span by span, as the model uses it."""

    names: tuple[str, ...]
    """Span type of each span."""
    lengths: np.ndarray
    """Span lengths [m], shape (n_spans,)."""
    masts: np.ndarray
    """Mast positions [m], shape (n_spans + 1,); masts[0] = 0."""
    positions: tuple[np.ndarray, ...]
    """Dropper positions of each span from its first mast [m]."""
    presags: np.ndarray
    """Pre-sag of each span [m], shape (n_spans,)."""

    @property
    def n_spans(self) -> int:
        return len(self.lengths)

    @property
    def length(self) -> float:
        """Line length [m]."""
        return float(self.masts[-1])

    @property
    def n_droppers(self) -> int:
        return int(sum(len(p) for p in self.positions))

    @property
    def dropper_span(self) -> np.ndarray:
        """Span index of each dropper of the line, span by span, shape (n_droppers,)."""
        return np.repeat(np.arange(self.n_spans), [len(p) for p in self.positions])

    @property
    def dropper_x(self) -> np.ndarray:
        """Each dropper's position along the line [m], shape (n_droppers,)."""
        return np.concatenate([m + p for m, p in zip(self.masts[:-1], self.positions)])

    def presag_targets(self) -> np.ndarray:
        """Target CW height at each dropper [m]: -presag on a parabola through zero at the
        first and last dropper of its span (docs/model.md §5)."""
        out = []
        for p, c in zip(self.positions, self.presags):
            s = (p - p[0]) / max(p[-1] - p[0], 1e-12)
            out.append(-c * 4.0 * s * (1.0 - s))
        return np.concatenate(out)

    def spans_within(self, a: float, b: float) -> np.ndarray:
        """Indices of the spans lying wholly inside [a, b] [m] (all spans where none does)."""
        k = np.nonzero((self.masts[:-1] >= a) & (self.masts[1:] <= b))[0]
        return k if len(k) else np.arange(self.n_spans)


def layout(n_spans, span_length, positions, presag, span_types=None, spans=None) -> Layout:
    """The layout of the shorthand (n_spans identical spans) or of the `spans` list."""
    if spans is None:
        names = ("uniform",) * n_spans
        lengths = np.full(n_spans, float(span_length))
        pos = (np.asarray(positions, dtype=float),) * n_spans
        presags = np.full(n_spans, float(presag))
    else:
        by_name = {t.name: t for t in span_types}
        kinds = [by_name[s] for s in spans]
        names = tuple(spans)
        lengths = np.array([float(t.length) for t in kinds])
        pos = tuple(np.asarray(t.dropper_positions, dtype=float) for t in kinds)
        presags = np.array([float(t.presag) for t in kinds])
    masts = np.concatenate([[0.0], np.cumsum(lengths)])
    return Layout(names=names, lengths=lengths, masts=masts, positions=pos, presags=presags)


def check_spans(path: str, span_types, spans, encumbrance: float) -> None:
    """Refuse a spans list naming unknown types, an empty list, or repeated type names."""
    if not span_types:
        raise DesignError(f"{path}.span_types", span_types, "the spans list needs at least one [[catenary.span_types]]")
    seen = set()
    for i, t in enumerate(span_types):
        t.validate(f"{path}.span_types[{i}]", encumbrance)
        if t.name in seen:
            raise DesignError(f"{path}.span_types[{i}].name", t.name, "is used by an earlier span type")
        seen.add(t.name)
    if not isinstance(spans, list) or not (1 <= len(spans) <= 1000):
        raise DesignError(f"{path}.spans", spans, "must be a list of 1 to 1000 span type names")
    for i, s in enumerate(spans):
        if s not in seen:
            raise DesignError(f"{path}.spans[{i}]", s, f"names no span type; the span types are {sorted(seen)}")


LIST_PATHS = {
    "catenary.span_length": "catenary.span_types[0].length",
    "catenary.droppers.positions": "catenary.span_types[0].dropper_positions",
    "catenary.presag": "catenary.span_types[0].presag",
}
"""Where a shorthand field goes in the list form of the same line (as_list)."""


def as_list(catenary, name: str = "standard") -> None:
    """Rewrite a shorthand catenary in place as the list of its spans, one span type `name`
    (a catenary that lists its spans already is left as it is)."""
    if catenary.spans is not None:
        return
    catenary.span_types = [
        SpanType(
            name=name,
            length=catenary.span_length,
            dropper_positions=list(catenary.droppers.positions),
            presag=catenary.presag,
        )
    ]
    catenary.spans = [name] * catenary.n_spans
    catenary.n_spans = catenary.span_length = catenary.presag = catenary.droppers.positions = None
