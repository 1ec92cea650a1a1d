"""Model description: catenary, pantograph and run, with validation.

Every field carries its unit and meaning in the docstring next to it. The
coordinates follow docs/model.md §2: x along the track [m], y vertical up [m], y = 0 the
design contact-wire height at the masts.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from warpcat.checks import check_count, check_int_range
from warpcat.checks import check_nonnegative as _nonnegative
from warpcat.checks import check_positive as _positive
from warpcat.design.irregularity import Irregularity
from warpcat.design.sections import Line, Sections, SectionWires
from warpcat.design.sections import line as sections_line
from warpcat.design.spans import Layout, SpanType, check_positions, check_presag, check_spans
from warpcat.design.spans import layout as spans_layout
from warpcat.errors import DesignError

GRAVITY = 9.81
"""Gravitational acceleration [m/s^2] (docs/model.md §3)."""

MAX_ELEMENTS = 200
"""Most elements between droppers a mesh may have [-]."""


def check_elements(field: str, n) -> None:
    """Refuse an element count outside 1..MAX_ELEMENTS (None: the default) under `field`."""
    if n is not None:
        check_int_range(field, n, 1, MAX_ELEMENTS)


@dataclass
class Wire:
    """A tensioned wire (contact or messenger) modelled as an Euler-Bernoulli beam."""

    tension: float
    """Axial tension applied at the line ends [N]."""
    linear_density: float
    """Mass per unit length rho*A [kg/m]."""
    bending_stiffness: float
    """Bending stiffness EI [N m^2]."""
    axial_stiffness: float
    """Axial stiffness EA [N]; used by the nonlinear statics only."""

    def validate(self, path: str) -> None:
        _positive(f"{path}.tension", self.tension, "N")
        _positive(f"{path}.linear_density", self.linear_density, "kg/m")
        _nonnegative(f"{path}.bending_stiffness", self.bending_stiffness, "N m^2")
        _positive(f"{path}.axial_stiffness", self.axial_stiffness, "N")

    @property
    def wave_speed(self) -> float:
        """Transverse wave speed sqrt(T / rho A) [m/s]."""
        return math.sqrt(self.tension / self.linear_density)


@dataclass
class Droppers:
    """Vertical tension-only droppers joining the contact and messenger wires."""

    positions: list[float] | None = None
    """Dropper positions measured from the span's first mast [m], the same in every span (the
    uniform shorthand); None with `catenary.spans`, whose span types give their own."""
    stiffness: float = 1.0e5
    """Stiffness in tension [N/m], the same for every dropper; zero in compression
    (tension-only). Unused where `axial_stiffness` or `stiffness_each` is given."""
    mass: float = 0.0
    """Mass of one dropper [kg], shared half and half by its two clamps' nodes, the same for
    every dropper. Unused where `linear_density` or `mass_each` is given."""
    axial_stiffness: float | None = None
    """EA of a dropper [N]: each dropper's stiffness is EA over its own length (its length in
    the static state, warpcat.statics.own_droppers); None: `stiffness`."""
    linear_density: float | None = None
    """Mass per length of a dropper [kg/m]: each dropper's mass is this times its own length;
    None: `mass`."""
    stiffness_each: list[float] | None = None
    """Each dropper's stiffness [N/m], one per dropper of the line (span by span); filled from
    `axial_stiffness` when that is given; None: `stiffness` for every dropper."""
    mass_each: list[float] | None = None
    """Each dropper's mass [kg], one per dropper of the line; filled from `linear_density`
    when that is given; None: `mass` for every dropper."""
    clamp_mass_contact: float = 0.0
    """Mass of the clamp on the contact wire [kg]."""
    clamp_mass_messenger: float = 0.0
    """Mass of the clamp on the messenger wire [kg]."""
    unstressed_lengths: list[float] | None = None
    """Unstressed dropper lengths [m], one per dropper of the whole line (span by span),
    from form-finding; None: chosen by the linear statics so the contact wire meets
    the pre-sag targets."""

    def stiffnesses(self, n: int) -> np.ndarray:
        """Each of the line's n droppers' stiffness [N/m], shape (n,)."""
        if self.axial_stiffness is not None and self.stiffness_each is None:
            raise ValueError("dropper stiffness from EA: fill stiffness_each first (warpcat.statics.own_droppers)")
        each = self.stiffness_each
        return np.full(n, float(self.stiffness)) if each is None else np.asarray(each, dtype=np.float64)

    def masses(self, n: int) -> np.ndarray:
        """Each of the line's n droppers' mass [kg], shape (n,)."""
        if self.linear_density is not None and self.mass_each is None:
            raise ValueError("dropper mass from a density: fill mass_each first (warpcat.statics.own_droppers)")
        each = self.mass_each
        return np.full(n, float(self.mass)) if each is None else np.asarray(each, dtype=np.float64)

    def validate(self, path: str, n_droppers: int) -> None:
        _positive(f"{path}.stiffness", self.stiffness, "N/m")
        _nonnegative(f"{path}.mass", self.mass, "kg")
        if self.axial_stiffness is not None:
            _positive(f"{path}.axial_stiffness", self.axial_stiffness, "N")
        if self.linear_density is not None:
            _nonnegative(f"{path}.linear_density", self.linear_density, "kg/m")
        for given, each in (("axial_stiffness", "stiffness_each"), ("linear_density", "mass_each")):
            if getattr(self, given) is not None and getattr(self, each) is not None:
                raise DesignError(f"{path}.{each}", "<given>", f"give {given} or {each}, not both")
        for name, check, unit in (("stiffness_each", _positive, "N/m"), ("mass_each", _nonnegative, "kg")):
            each = getattr(self, name)
            if each is None:
                continue
            if len(each) != n_droppers:
                raise DesignError(
                    f"{path}.{name}", f"<{len(each)} values>", f"needs one value per dropper of the line: {n_droppers}"
                )
            for i, x in enumerate(each):
                check(f"{path}.{name}[{i}]", x, unit)
        _nonnegative(f"{path}.clamp_mass_contact", self.clamp_mass_contact, "kg")
        _nonnegative(f"{path}.clamp_mass_messenger", self.clamp_mass_messenger, "kg")
        if self.unstressed_lengths is not None:
            if len(self.unstressed_lengths) != n_droppers:
                raise DesignError(
                    f"{path}.unstressed_lengths",
                    f"<{len(self.unstressed_lengths)} values>",
                    f"needs one length per dropper of the line: {n_droppers} values",
                )
            for i, ell in enumerate(self.unstressed_lengths):
                _positive(f"{path}.unstressed_lengths[{i}]", ell, "m")


@dataclass
class SteadyArm:
    """Steady arm at every interior mast: a pinned rigid bar holding the contact wire."""

    linear_density: float = 1.0
    """Mass per unit length [kg/m]."""
    length: float = 1.0
    """Length [m]."""
    stiffness: float = 0.0
    """Vertical stiffness at the contact wire [N/m]; 0 = no vertical restraint."""
    uplift_space: float | None = None
    """Free vertical space the design leaves for the steady arm to rise [m] (the acceptance
    criterion: at least 2 S0, S0 the simulated uplift at a steady arm; docs/acceptance.md);
    None: not given, the criterion is not assessed."""

    @property
    def mass(self) -> float:
        """Bar mass m_sa = rho_sa * L_sa [kg]."""
        return self.linear_density * self.length

    def validate(self, path: str) -> None:
        _nonnegative(f"{path}.linear_density", self.linear_density, "kg/m")
        _positive(f"{path}.length", self.length, "m")
        _nonnegative(f"{path}.stiffness", self.stiffness, "N/m")
        if self.uplift_space is not None:
            _positive(f"{path}.uplift_space", self.uplift_space, "m")


@dataclass
class Damping:
    """Rayleigh damping of the catenary, C = alpha M + beta K."""

    alpha: float = 0.0
    """Mass-proportional coefficient [1/s]."""
    beta: float = 0.0
    """Stiffness-proportional coefficient [s]."""

    def validate(self, path: str) -> None:
        _nonnegative(f"{path}.alpha", self.alpha, "1/s")
        _nonnegative(f"{path}.beta", self.beta, "s")


@dataclass(kw_only=True)
class Catenary:
    """A simple catenary (docs/model.md §2): `n_spans` identical spans (the shorthand), or the
    span types named by `spans`, one by one (warpcat.design.spans)."""

    n_spans: int | None = None
    """Number of spans [-] (shorthand)."""
    span_length: float | None = None
    """Span length L [m]; masts at x = k L (shorthand)."""
    encumbrance: float
    """System height at the masts [m]: the messenger wire's support height above y = 0."""
    messenger_support: float | None = None
    """Vertical stiffness of the messenger wire's support at each interior mast [N/m], the
    spring unstretched at the encumbrance; None: held there rigidly. The line ends stay held."""
    presag: float | None = None
    """Contact-wire pre-sag at mid-span [m] (positive down); 0 = level contact wire (shorthand)."""
    contact_wire: Wire
    """Contact wire (CW)."""
    messenger_wire: Wire
    """Messenger wire (MW)."""
    droppers: Droppers
    """Droppers: their stiffness and masses everywhere; their positions in every span (shorthand)."""
    steady_arm: SteadyArm = field(default_factory=SteadyArm)
    """Steady arm at each interior mast."""
    damping: Damping = field(default_factory=Damping)
    """Catenary Rayleigh damping."""
    irregularity: Irregularity | None = None
    """Vertical deviation of the installed contact wire, a random profile (warpcat.design.irregularity);
    None: the wire as designed."""
    spans: list[str] | None = None
    """The line span by span: the name of each span's type, first mast first; None: the
    shorthand (n_spans, span_length, presag, droppers.positions)."""
    span_types: list[SpanType] | None = None
    """The span types `spans` names: each with its length, dropper positions and pre-sag."""
    sections: Sections | None = None
    """The line's spans cut into tension sections joined by overlaps (warpcat.design.sections);
    None: one section between two held ends."""

    SHORTHAND = ("n_spans", "span_length", "presag")

    def validate(self, path: str = "catenary") -> None:
        _positive(f"{path}.encumbrance", self.encumbrance, "m")
        if self.messenger_support is not None:
            _positive(f"{path}.messenger_support", self.messenger_support, "N/m")
        if self.spans is None:
            for name in self.SHORTHAND:
                if getattr(self, name) is None:
                    raise DesignError(f"{path}.{name}", None, "is required (or list the spans: catenary.spans)")
            if self.span_types is not None:
                raise DesignError(f"{path}.span_types", "...", "span types need a spans list (catenary.spans)")
            check_int_range(f"{path}.n_spans", self.n_spans, 1, 1000)
            _positive(f"{path}.span_length", self.span_length, "m")
            check_presag(f"{path}.presag", self.presag, self.encumbrance)
            check_positions(f"{path}.droppers.positions", self.droppers.positions, self.span_length)
        else:
            given = [n for n in self.SHORTHAND if getattr(self, n) is not None]
            if self.droppers.positions is not None:
                given.append("droppers.positions")
            if given:
                raise DesignError(
                    f"{path}.{given[0]}",
                    getattr(self, given[0], self.droppers.positions),
                    "give either the spans list (catenary.spans with its span types) or the uniform "
                    "shorthand (n_spans, span_length, presag, droppers.positions), not both",
                )
            check_spans(path, self.span_types, self.spans, self.encumbrance)
        self.contact_wire.validate(f"{path}.contact_wire")
        self.messenger_wire.validate(f"{path}.messenger_wire")
        if self.sections is not None:
            self.sections.validate(f"{path}.sections", self.layout().n_spans)
            for i, wires in enumerate(self.section_wires()):
                for name, wire in zip(("contact_wire", "messenger_wire"), wires):
                    wire.validate(f"{path}.sections.wires[{i}].{name}")
        self.droppers.validate(f"{path}.droppers", self.line().n_droppers)
        self.steady_arm.validate(f"{path}.steady_arm")
        self.damping.validate(f"{path}.damping")
        if self.irregularity is not None:
            self.irregularity.validate(f"{path}.irregularity")

    def layout(self) -> Layout:
        """The line span by span: lengths, masts, dropper positions and pre-sags."""
        return spans_layout(
            self.n_spans, self.span_length, self.droppers.positions, self.presag, self.span_types, self.spans
        )

    def line(self) -> Line:
        """The line's tension sections: one, or the spans cut as `sections` says."""
        return sections_line(self.layout(), self.sections)

    def section_wires(self) -> list[tuple[Wire, Wire]]:
        """(contact wire, messenger wire) of each tension section, first first: the catenary's,
        with what a section has of its own (Sections.wires) in place of its values."""
        n = 1 if self.sections is None else len(self.sections.starts)
        own = (self.sections.wires if self.sections is not None else None) or [SectionWires()] * n
        out = []
        for s in own:
            pair = []
            for base, mine in ((self.contact_wire, s.contact_wire), (self.messenger_wire, s.messenger_wire)):
                given = {} if mine is None else {k: v for k, v in dataclasses.asdict(mine).items() if v is not None}
                pair.append(dataclasses.replace(base, **given))
            out.append((pair[0], pair[1]))
        return out

    def set_presag(self, presag: float) -> None:
        """The same pre-sag [m] in every span."""
        if self.spans is None:
            self.presag = presag
        else:
            for t in self.span_types:
                t.presag = presag

    @property
    def length(self) -> float:
        """Line length [m]."""
        return self.line().length


@dataclass
class PantographStage:
    """One lumped stage of the pantograph: a mass with the spring and damper below it."""

    mass: float
    """Lumped mass [kg]."""
    stiffness: float
    """Spring to the next stage below (to the roof for the last stage) [N/m]."""
    damping: float
    """Damper to the next stage below (to the roof for the last stage) [N s/m]."""

    def validate(self, path: str) -> None:
        _positive(f"{path}.mass", self.mass, "kg")
        _nonnegative(f"{path}.stiffness", self.stiffness, "N/m")
        _nonnegative(f"{path}.damping", self.damping, "N s/m")


@dataclass
class Pantograph:
    """Lumped-mass pantograph: stages from the contact strip (first) down to the frame (last)."""

    stages: list[PantographStage]
    """Stages, head first; the static uplift acts on the last one."""
    uplift_force: float
    """Uplift force on the lowest stage at standstill, F0 [N]; at speed v the force is
    F0 + uplift_speed_coefficient v^2 (docs/model.md §2.6)."""
    contact_stiffness: float
    """Penalty contact stiffness k_c [N/m]."""
    offset: float = 0.0
    """Distance behind the train's first pantograph [m] (0 for the first)."""
    uplift_speed_coefficient: float = 0.0
    """c of the uplift F0 + c v^2 [N/(km/h)^2], v the speed in km/h: the aerodynamic uplift, or
    a control that follows a mean-force curve; 0: the same force at every speed."""

    def uplift_at(self, speed_kmh):
        """The uplift force at `speed_kmh` (a number or an array) [N]."""
        return self.uplift_force + self.uplift_speed_coefficient * speed_kmh**2

    def validate(self, path: str = "pantograph", lowered: bool = False) -> None:
        """`lowered`: a trailing pantograph, which may be lowered (uplift and contact stiffness 0)."""
        if not self.stages:
            raise DesignError(f"{path}.stages", self.stages, "needs at least one stage")
        for i, s in enumerate(self.stages):
            s.validate(f"{path}.stages[{i}]")
        check = _nonnegative if lowered else _positive
        check(f"{path}.uplift_force", self.uplift_force, "N")
        check(f"{path}.contact_stiffness", self.contact_stiffness, "N/m")
        _nonnegative(f"{path}.offset", self.offset, "m")
        _nonnegative(f"{path}.uplift_speed_coefficient", self.uplift_speed_coefficient, "N/(km/h)^2")
        if self.uplift_force == 0.0 and self.uplift_speed_coefficient != 0.0:
            raise DesignError(
                f"{path}.uplift_speed_coefficient",
                self.uplift_speed_coefficient,
                "must be 0 for a lowered pantograph (uplift_force 0)",
            )


@dataclass
class Run:
    """One transient run (step 3) and its post-processing settings."""

    speed_kmh: float = 250.0
    """Pantograph speed [km/h]."""
    integrator: str = "newmark"
    """Time integrator: 'newmark' (average acceleration, consistent mass) or 'explicit'
    (central difference, lumped HRZ mass)."""
    dt: float | None = None
    """Time step [s]; None: the integrator's default (explicit: the stable step times
    `safety_factor`)."""
    elements_between_droppers: int | None = None
    """Elements in the longest dropper interval [-]; None: the integrator's default
    from the mesh-convergence study."""
    start_position: float | None = None
    """Pantograph start x0 [m]; None: the middle of the first span."""
    end_position: float | None = None
    """Pantograph end x [m]; None: the middle of the last span."""
    analysis_start: float | None = None
    """Start of the analysis section [m]; None: mast 4 (spans 5 and 6 of 10)."""
    analysis_end: float | None = None
    """End of the analysis section [m]; None: mast 6."""
    second_analysis: list[float] | None = None
    """[start, end] of a second analysis section [m], e.g. over an overlap: the run also reports
    the statistics there (warpcat.post.en50318.section_statistics); None: none."""
    record_dt: float = 1.0e-3
    """Interval of the recorded traces [s]; the contact force is averaged over it."""
    filter_hz: float = 20.0
    """Cut-off of the 6th-order zero-phase Butterworth low-pass [Hz]."""
    safety_factor: float = 0.8
    """Explicit integrator: dt = safety_factor * stable step [-]."""
    displacement_tolerance: float = 1.0e-10
    """Newmark: a sweep over the step's dropper and contact unknowns is accepted when no
    displacement it moves at their own dofs changed by more than this [m] ..."""
    force_tolerance: float = 1.0e-4
    """... and no dropper correction or contact force changed by more than this [N]."""
    max_iterations: int = 50
    """Newmark: sweeps allowed per step (the reference: active-set passes); a step that needs
    more keeps its last iterate and the variant is flagged as not converged [-]."""

    def validate(self, catenary: Catenary, path: str = "run", behind: float = 0.0) -> None:
        """`behind`: the distance from the train's first pantograph to its last [m]."""
        _positive(f"{path}.speed_kmh", self.speed_kmh, "km/h")
        c = min(cw.wave_speed for cw, _ in catenary.section_wires())
        if self.speed_kmh / 3.6 >= c:
            raise DesignError(
                f"{path}.speed_kmh", self.speed_kmh, f"must be below the contact-wire wave speed {c * 3.6:.1f} km/h"
            )
        if not isinstance(self.integrator, str) or not self.integrator:
            # the names are those of warpcat.dynamics.integrators.SCHEMES, checked where the run starts
            raise DesignError(f"{path}.integrator", self.integrator, "must be the name of an integrator")
        if self.dt is not None:
            _positive(f"{path}.dt", self.dt, "s")
        check_elements(f"{path}.elements_between_droppers", self.elements_between_droppers)
        x0, x1 = self.span_range(catenary, behind)
        n_spans = catenary.layout().n_spans
        where = "catenary.n_spans" if catenary.spans is None else "catenary.spans"
        if self.start_position is None and self.end_position is None and n_spans < 2:
            raise DesignError(
                where,
                n_spans,
                "the default run (from the middle of the first span to the middle of the last) needs "
                "2 spans or more; "
                "or set run.start_position and run.end_position",
            )
        if not (0.0 < x0 - behind and x0 < x1 < catenary.length):
            raise DesignError(
                f"{path}.start_position",
                self.start_position,
                f"start and end must satisfy 0 < start < end < {catenary.length} m"
                + (
                    f", with the last pantograph {behind} m behind the first on the line at the start" if behind else ""
                ),
            )
        line = catenary.line()
        if len(line.sections) > 1 and not x0 < line.sections[1].x0:
            raise DesignError(
                f"{path}.start_position",
                self.start_position,
                "the train must start on the first tension section alone, before the overlap at "
                f"{line.sections[1].x0} m",
            )
        a0, a1 = self.analysis_range(catenary)
        if self.analysis_start is None and self.analysis_end is None and self.end_position is None and n_spans < 7:
            raise DesignError(
                where,
                n_spans,
                "the default analysis section, spans 5 and 6 (from mast 4 to mast 6), needs "
                "7 spans or more; or set run.analysis_start and run.analysis_end [m]",
            )
        if not (x0 <= a0 < a1 <= x1 - behind):
            raise DesignError(
                f"{path}.analysis_start",
                self.analysis_start,
                f"the analysis section must lie inside the run [{x0}, {x1 - behind}] m"
                + (" of every pantograph of the train" if behind else ""),
            )
        if self.second_analysis is not None:
            b = self.second_analysis
            if not (isinstance(b, list) and len(b) == 2 and x0 <= b[0] < b[1] <= x1 - behind):
                raise DesignError(
                    f"{path}.second_analysis",
                    b,
                    f"must be [start, end] with {x0} <= start < end <= {x1 - behind} m, inside the run"
                    + (" of every pantograph of the train" if behind else ""),
                )
        _positive(f"{path}.record_dt", self.record_dt, "s")
        if not (0 < self.filter_hz < 0.5 / self.record_dt):
            raise DesignError(
                f"{path}.filter_hz",
                self.filter_hz,
                f"must be > 0 and below the Nyquist frequency {0.5 / self.record_dt} Hz",
            )
        if not (0 < self.safety_factor <= 1):
            raise DesignError(f"{path}.safety_factor", self.safety_factor, "must be in (0, 1]")
        _positive(f"{path}.displacement_tolerance", self.displacement_tolerance, "m")
        _positive(f"{path}.force_tolerance", self.force_tolerance, "N")
        check_count(f"{path}.max_iterations", self.max_iterations)

    def span_range(self, catenary: Catenary, behind: float = 0.0) -> tuple[float, float]:
        """Start and end x of the (first) pantograph [m]; by default from the middle of the first
        span plus `behind` (the train's length from its first pantograph to its last [m], so the
        last starts there) to the middle of the last span."""
        lay = catenary.layout()
        x0 = float(lay.lengths[0] / 2 + behind) if self.start_position is None else self.start_position
        x1 = float(catenary.length - lay.lengths[-1] / 2) if self.end_position is None else self.end_position
        return x0, x1

    def steps(self, catenary: Catenary, speed_kmh, dt: float, behind: float = 0.0):
        """Time steps of dt [s] the pantograph takes over span_range at speed_kmh (a number or
        an array)."""
        x0, x1 = self.span_range(catenary, behind)
        return np.ceil((x1 - x0) / (np.asarray(speed_kmh, dtype=float) / 3.6 * dt))

    def last_analysis_end(self, catenary: Catenary) -> float:
        """Where the last analysis section ends [m] (the second one's end where it lies beyond)."""
        a1 = self.analysis_range(catenary)[1]
        return a1 if self.second_analysis is None else max(a1, float(self.second_analysis[1]))

    def analysis_range(self, catenary: Catenary) -> tuple[float, float]:
        """Analysis section [m]: by default spans 5 and 6, from mast 4 to mast 6."""
        masts = catenary.layout().masts
        a0 = float(masts[min(4, len(masts) - 1)]) if self.analysis_start is None else self.analysis_start
        a1 = float(masts[min(6, len(masts) - 1)]) if self.analysis_end is None else self.analysis_end
        return a0, a1


@dataclass
class Design:
    """A full case: catenary, the train's pantographs and run."""

    catenary: Catenary
    pantograph: Pantograph | None = None
    """The pantograph of a one-pantograph train."""
    run: Run = field(default_factory=Run)
    pantographs: list[Pantograph] | None = None
    """A train of several pantographs, first (offset 0) to last, each with its offset behind the
    first; instead of `pantograph`."""

    @property
    def train(self) -> list[Pantograph]:
        """The pantographs, first to last."""
        return [self.pantograph] if self.pantographs is None else self.pantographs

    @property
    def behind(self) -> float:
        """Distance from the first pantograph to the last [m]."""
        return float(self.train[-1].offset)

    def span_range(self) -> tuple[float, float]:
        """Start and end x of the first pantograph [m]; pantograph q runs offset_q behind it."""
        return self.run.span_range(self.catenary, self.behind)

    def validate(self) -> Design:
        self.catenary.validate("catenary")
        if (self.pantograph is None) == (self.pantographs is None):
            raise DesignError(
                "pantographs" if self.pantograph is not None else "pantograph",
                None if self.pantograph is None else "...",
                "give either [pantograph] (one) or [[pantographs]] (a train), not both"
                if self.pantograph is not None
                else "is required: [pantograph], or [[pantographs]] for a train",
            )
        if self.pantographs is None:
            self.pantograph.validate("pantograph")
            if self.pantograph.offset != 0.0:
                raise DesignError("pantograph.offset", self.pantograph.offset, "must be 0 for a single pantograph")
        else:
            if not self.pantographs:
                raise DesignError("pantographs", [], "needs at least one pantograph")
            last = 0.0
            for q, pan in enumerate(self.pantographs):
                pan.validate(f"pantographs[{q}]", lowered=q > 0)
                if q == 0 and pan.offset != 0.0:
                    raise DesignError("pantographs[0].offset", pan.offset, "must be 0: offsets are behind the first")
                if q > 0 and not pan.offset > last:
                    raise DesignError(
                        f"pantographs[{q}].offset",
                        pan.offset,
                        f"must be larger than the offset of the pantograph before it, {last} m",
                    )
                last = pan.offset
        self.run.validate(self.catenary, "run", self.behind)
        return self
