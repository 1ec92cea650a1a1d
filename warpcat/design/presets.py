"""Preset designs. Values from docs/model.md §3; every assumed value is marked and listed in ASSUMED."""

from __future__ import annotations

import copy

from warpcat.design import pantographs
from warpcat.design.sections import Overlap, Sections
from warpcat.design.spec import Catenary, Damping, Design, Droppers, Run, SteadyArm, Wire
from warpcat.errors import DesignError

ASSUMED: dict[str, str] = {
    "catenary.span_length": "assumed (docs/model.md §3): the paper's Fig. 1 is not available",
    "catenary.encumbrance": "assumed (docs/model.md §3)",
    "catenary.droppers.positions": "assumed (docs/model.md §3): 60 m layout of published reproductions",
    "catenary.contact_wire.bending_stiffness": "assumed (docs/model.md §3): 2015 benchmark value",
    "catenary.messenger_wire.bending_stiffness": "assumed (docs/model.md §3): 2015 benchmark value",
    "catenary.contact_wire.axial_stiffness": "assumed (docs/model.md §3): CuMg, E = 1.2e11 Pa, A = 120 mm^2",
    "catenary.messenger_wire.axial_stiffness": "assumed (docs/model.md §3): CuMg, E = 1.2e11 Pa, A = 65 mm^2",
    "catenary.steady_arm.length": "assumed (docs/model.md §3)",
}
"""Dotted field paths of the en50318-2002 preset whose values are assumed, with the reason."""


def en50318_2002() -> Design:
    """EN 50318:2002 Validation-1 reference model (docs/model.md §3; the paper's Tables I and II)."""
    catenary = Catenary(
        n_spans=10,
        span_length=60.0,  # assumed (docs/model.md §3)
        encumbrance=1.2,  # assumed (docs/model.md §3)
        presag=0.0,
        contact_wire=Wire(
            tension=20000.0,
            linear_density=1.35,
            bending_stiffness=195.0,  # assumed (docs/model.md §3)
            axial_stiffness=1.44e7,
        ),  # assumed (docs/model.md §3)
        messenger_wire=Wire(
            tension=16000.0,
            linear_density=1.07,
            bending_stiffness=131.7,  # assumed (docs/model.md §3)
            axial_stiffness=7.8e6,
        ),  # assumed (docs/model.md §3)
        droppers=Droppers(
            positions=[5.0, 10.5, 17.0, 23.5, 30.0, 36.5, 43.0, 49.5, 55.0],  # assumed (docs/model.md §3)
            stiffness=1.0e5,
            mass=0.0,
            clamp_mass_contact=0.0,
            clamp_mass_messenger=0.0,
        ),
        steady_arm=SteadyArm(linear_density=1.0, length=1.0),  # length assumed (docs/model.md §3)
        damping=Damping(alpha=0.0, beta=0.0),
    )
    pantograph = pantographs.pantograph("two-stage-en50318", contact_stiffness=5.0e4)
    return Design(catenary=catenary, pantograph=pantograph, run=Run(speed_kmh=250.0))


LINE_55M_SOURCE = (
    "assumed: published reproductions of the 2015 pantograph-catenary benchmark (Bruni et al., Vehicle System "
    "Dynamics 53(3)), not checked against the benchmark paper"
)
DROPPER_EA = 200.0e3
"""Axial stiffness EA of the line-55m droppers [N] (assumed, LINE_55M_SOURCE)."""
DROPPER_LINEAR_DENSITY = 0.117
"""Mass per length of the line-55m droppers [kg/m] (assumed, LINE_55M_SOURCE)."""
LINE_55M_MEAN_DROPPER_M = 0.8585
"""Mean dropper length of the line-55m step-1 state [m], y_MW - y_CW at the droppers at 30
elements, when every dropper took the stiffness EA / 0.8585 m and the mass 0.117 kg/m x 0.8585 m
(the line's single values until each dropper took its own, warpcat.statics.own_droppers)."""

ASSUMED_55M: dict[str, str] = {
    "catenary.span_length": LINE_55M_SOURCE,
    "catenary.n_spans": "assumed: enough spans that both pantographs of line-55m-double cross a two-span "
    "analysis section away from the line ends",
    "catenary.droppers.positions": LINE_55M_SOURCE,
    "catenary.presag": LINE_55M_SOURCE,
    "catenary.encumbrance": LINE_55M_SOURCE,
    "catenary.contact_wire.tension": LINE_55M_SOURCE,
    "catenary.contact_wire.linear_density": LINE_55M_SOURCE,
    "catenary.contact_wire.bending_stiffness": LINE_55M_SOURCE,
    "catenary.contact_wire.axial_stiffness": "assumed: as en50318-2002 (CuMg, 120 mm^2); not given",
    "catenary.messenger_wire.tension": LINE_55M_SOURCE,
    "catenary.messenger_wire.linear_density": LINE_55M_SOURCE,
    "catenary.messenger_wire.bending_stiffness": LINE_55M_SOURCE,
    "catenary.messenger_wire.axial_stiffness": "assumed: as en50318-2002 (CuMg, 65 mm^2); not given",
    "catenary.messenger_support": LINE_55M_SOURCE,
    "catenary.droppers.stiffness": "not used: each dropper's own EA / length (axial_stiffness, assumed) replaces it",
    "catenary.droppers.mass": "not used: each dropper's own 0.117 kg/m x length (linear_density, assumed) replaces it",
    "catenary.droppers.axial_stiffness": "assumed: EA 200 kN (" + LINE_55M_SOURCE.split(": ", 1)[1] + "); each "
    "dropper's stiffness is EA over its own length in the static state",
    "catenary.droppers.linear_density": "assumed: 0.117 kg/m (" + LINE_55M_SOURCE.split(": ", 1)[1] + "); each "
    "dropper's mass is this times its own length",
    "catenary.droppers.clamp_mass_contact": LINE_55M_SOURCE,
    "catenary.droppers.clamp_mass_messenger": LINE_55M_SOURCE,
    "catenary.steady_arm.stiffness": "contact-wire registration spring; " + LINE_55M_SOURCE,
    "catenary.steady_arm.linear_density": "assumed: as en50318-2002; not given",
    "catenary.steady_arm.length": "assumed: as en50318-2002; not given",
    "catenary.damping.alpha": "assumed: undamped; not given",
    "catenary.damping.beta": "assumed: undamped; not given",
    "pantograph.contact_stiffness": "assumed: as en50318-2002; not given",
    "run.analysis_start": "assumed: spans 11 and 12, away from both line ends",
}
"""Dotted field paths of the line-55m presets with the source or reason of each value."""


def line_55m() -> Design:
    """A second reference line, 20 spans of 55 m under the three-stage pantograph; every value
    assumed (ASSUMED_55M)."""
    catenary = Catenary(
        n_spans=20,
        span_length=55.0,
        encumbrance=1.2,
        messenger_support=5.0e5,
        presag=0.055,
        contact_wire=Wire(tension=22000.0, linear_density=1.35, bending_stiffness=195.0, axial_stiffness=1.44e7),
        messenger_wire=Wire(tension=16000.0, linear_density=1.08, bending_stiffness=131.7, axial_stiffness=7.8e6),
        droppers=Droppers(
            positions=[4.5 + 5.75 * k for k in range(9)],
            axial_stiffness=DROPPER_EA,
            linear_density=DROPPER_LINEAR_DENSITY,
            clamp_mass_contact=0.165,
            clamp_mass_messenger=0.195,
        ),
        steady_arm=SteadyArm(linear_density=1.0, length=1.0, stiffness=2673.58),
        damping=Damping(alpha=0.0, beta=0.0),
    )
    pantograph = pantographs.pantograph("three-stage-benchmark", contact_stiffness=5.0e4)
    run = Run(speed_kmh=300.0, analysis_start=550.0, analysis_end=660.0)
    return Design(catenary=catenary, pantograph=pantograph, run=run)


LINE_55M_SPACING = 200.0
"""Distance between the two pantographs of line-55m-double [m]."""


def line_55m_double() -> Design:
    """line-55m under two three-stage pantographs LINE_55M_SPACING apart."""
    d = line_55m()
    second = copy.deepcopy(d.pantograph)
    second.offset = LINE_55M_SPACING
    d.pantographs, d.pantograph = [d.pantograph, second], None
    return d


SECTION_55M_OVERLAP = (935.0, 1100.0)
"""The overlap of section-55m: masts 17 to 20 of its first tension section [m]."""


def section_55m() -> Design:
    """line-55m's spans as two tension sections of 20 spans each joined by a three-span overlap,
    37 spans in all: the analysis section of line-55m, and a second one over the overlap."""
    d = line_55m()
    d.catenary.n_spans = 37
    d.catenary.sections = Sections(
        starts=[0, 17],
        ends=[20, 37],
        overlaps=[Overlap(leaving_lift=[0.0, 0.0, 0.15, 0.5], entering_lift=[0.5, 0.15, 0.0, 0.0])],
    )
    d.run.second_analysis = list(SECTION_55M_OVERLAP)
    return d


PRESETS = {
    "en50318-2002": en50318_2002,
    "line-55m": line_55m,
    "line-55m-double": line_55m_double,
    "section-55m": section_55m,
}
ASSUMED_DOUBLE = (
    {k: v for k, v in ASSUMED_55M.items() if not k.startswith("pantograph.")}
    | {
        f"pantographs[{q}].{k.split('.', 1)[1]}": v
        for q in range(2)
        for k, v in ASSUMED_55M.items()
        if k.startswith("pantograph.")
    }
    | {"pantographs[1].offset": "assumed: a double-traction spacing"}
)
ASSUMED_SECTION = ASSUMED_55M | {
    "catenary.n_spans": "assumed: two sections of line-55m's 20 spans sharing three",
    **{
        f"catenary.sections.{k}": "assumed: two sections of 20 spans (1100 m, short of the 1.2-1.5 km of a real "
        "section), a three-span overlap, the usual form on lines for 200-300 km/h"
        for k in ("starts", "ends")
    },
    "catenary.sections.overlaps[0].leaving_lift": "assumed: at working height to the overlap's second mast, 150 mm "
    "up at the third, 500 mm at the anchor; the two wires cross 75 mm up at mid-span of the middle span",
    "catenary.sections.overlaps[0].entering_lift": "assumed: the mirror of leaving_lift",
    "run.second_analysis": "assumed: the three overlap spans, from mast 17 to mast 20 of the first section",
}
ASSUMED_BY = {
    "en50318-2002": ASSUMED,
    "line-55m": ASSUMED_55M,
    "line-55m-double": ASSUMED_DOUBLE,
    "section-55m": ASSUMED_SECTION,
}
"""Each preset's assumed values (dotted path -> reason)."""


def preset(name: str) -> Design:
    """A fresh copy of the named preset design."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise DesignError("preset", name, f"must be one of {sorted(PRESETS)}") from None
