"""Preset designs. Values from docs/model.md §3; every assumed value is marked and listed in ASSUMED."""

from __future__ import annotations

from warpcat.design import pantographs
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


PRESETS = {"en50318-2002": en50318_2002}


def preset(name: str) -> Design:
    """A fresh copy of the named preset design."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise DesignError("preset", name, f"must be one of {sorted(PRESETS)}") from None
