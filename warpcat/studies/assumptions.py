"""The modelling assumptions that move a result, each with the sensitivity case that measures
its effect (``warpcat sensitivity``), for ``warpcat design show`` and the README."""

from __future__ import annotations

from warpcat.errors import DesignError
from warpcat.publish.results import RESULTS_DIR, load
from warpcat.publish.tables import markdown_table

MODELLING: list[tuple[str, tuple[str, ...]]] = [
    (
        "pantograph springs unstretched with every stage at y = 0 (docs/model.md §2), so at rest "
        "Fm = F_up - k_roof * <y_frame>",
        ("spring_datum",),
    ),
    ("catenary undamped (the EN 50318:2002 case)", ("damping",)),
    ("CW and MW held vertically at both line ends", ("line_ends",)),
    (
        "steady arm a rigid bar pinned at the mast: m/3 on the CW node for inertia, half its weight, "
        "no vertical stiffness",
        ("steady_arm_none",),
    ),
    ("6th-order Butterworth at 20 Hz applied zero-phase (forward and back)", ("one_pass_filter",)),
    ("contact force recorded as its mean over each 1 ms", ("record_every_step",)),
]
"""(assumption, sensitivity cases measuring it)."""

INPUTS: dict[str, tuple[str, ...]] = {
    "catenary.span_length": ("span_55", "span_65"),
    "catenary.droppers.positions": ("span_55", "span_65"),
    "catenary.encumbrance": ("encumbrance",),
    "catenary.contact_wire.bending_stiffness": ("ei_half", "ei_double"),
    "catenary.messenger_wire.bending_stiffness": ("ei_half", "ei_double"),
    "catenary.steady_arm.length": ("steady_arm_half", "steady_arm_double"),
}
"""Assumed input (dotted field of warpcat.design.presets.ASSUMED) -> sensitivity cases."""


def _sensitivity():
    try:
        return load("sensitivity")
    except DesignError:  # not written in this tree
        return None


def _effects(data, names) -> list[tuple[str, str]]:
    """(change, its measured effect) of each sensitivity case in `names`."""
    if data is None:
        return [("effect not measured here", "run warpcat sensitivity --results results")]
    case = {c["name"]: c for c in data["cases"]}
    return [(case[n]["change"], effect(data, n)) for n in names if n in case]


def design_comments(data=None) -> list[str]:
    """Comment lines for `warpcat design show`: every modelling assumption and its measured effect."""
    data = data if data is not None else _sensitivity()
    where = (
        ""
        if data is None
        else (
            f" (measured by warpcat sensitivity, Newmark, "
            f"{data['elements_between_droppers']} elements; {RESULTS_DIR.name}/sensitivity.json)"
        )
    )
    lines = [f"# modelling assumptions that move a result{where}:"]
    for text, names in MODELLING:
        lines.append(f"# - {text}")
        lines += [f"#     {c}: {e}" for c, e in _effects(data, names)]
    lines.append("# assumed inputs are marked 'assumed' below; their measured effect:")
    for field, names in INPUTS.items():
        lines.append(f"# - {field}")
        lines += [f"#     {c}: {e}" for c, e in _effects(data, names)]
    return lines


def effect(data: dict, name: str) -> str:
    """A case's effect on Fm, σ and the actual minimum at each speed, as text."""
    nominal = next(c for c in data["cases"] if c["name"] == "nominal")
    case = next(c for c in data["cases"] if c["name"] == name)
    parts = []
    for k, s in enumerate(data["speeds"]):
        d = {q: case["stats"][k][q] - nominal["stats"][k][q] for q in ("mean_N", "std_N", "min_N")}
        parts.append(f"{s:g} km/h: Fm {d['mean_N']:+.2f}, σ {d['std_N']:+.2f}, min {d['min_N']:+.2f} N")
    return "; ".join(parts)


def render(data: dict) -> str:
    rows = [
        [text if k == 0 else "", change, eff]
        for text, names in MODELLING
        for k, (change, eff) in enumerate(_effects(data, names))
    ]
    return markdown_table(["modelling assumption", "measured by", "effect"], rows)
