"""How much the assumed inputs and the modelling assumptions move the Validation-1 results
(``warpcat sensitivity``; README table, ``warpcat design show``).

Each case changes one thing against the design and runs both speeds with the Newmark
integrator on its default mesh and step. For orientation only: the validation uses the
design's values. Cases:
- assumed inputs (docs/model.md §3): encumbrance, bending stiffness, span length (dropper layout
  scaled), steady-arm mass;
- modelling assumptions: the pantograph springs' datum, the undamped catenary, the held line
  ends, the steady arm's mass on the contact wire, the zero-phase filter, the 1 ms record.
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Callable
from dataclasses import dataclass

from warpcat.design.spec import Design
from warpcat.design.variants import make_variants
from warpcat.dynamics import prepare as mdl
from warpcat.dynamics.batch import run_batch
from warpcat.dynamics.integrators import DEFAULT_ELEMENTS, NewmarkIntegrator
from warpcat.errors import DesignError
from warpcat.post import en50318 as en
from warpcat.post.en50318 import SPEEDS
from warpcat.publish.results import fmt
from warpcat.publish.tables import markdown_table
from warpcat.statics.own_droppers import with_own_droppers

SHOWN = ("mean_N", "std_N", "min_N", "max_N", "uplift_mm")


@dataclass
class Case:
    name: str
    """Key of the case in the results file."""
    group: str
    """'assumed input', 'modelling' or 'post-processing'."""
    change: str
    """What is changed, as the README states it."""
    edit: Callable[[Design], Design] | None = None
    """Design change (None: the design as it is)."""
    overrides: Callable[[Design], dict] | None = None
    """Per-variant parameters (one value per speed)."""
    zero_phase: bool = True


def _edit(fn):
    """A design change; form-found dropper lengths belong to the old geometry, so the edited
    design gets its lengths from the linear statics again."""

    def apply(d: Design) -> Design:
        d = copy.deepcopy(d)
        d.catenary.droppers.unstressed_lengths = None
        fn(d)
        return d

    return apply


def _scale_span(factor: float):
    def fn(d: Design):
        c, r = d.catenary, d.run
        if c.spans is None:
            c.span_length *= factor
            c.droppers.positions = [p * factor for p in c.droppers.positions]
        else:
            for t in c.span_types:
                t.length *= factor
                t.dropper_positions = [p * factor for p in t.dropper_positions]
        for name in ("start_position", "end_position", "analysis_start", "analysis_end"):
            if getattr(r, name) is not None:
                setattr(r, name, getattr(r, name) * factor)

    return fn


def _held_ends(d: Design):
    """One more span at each end; start, end and analysis section shifted by one span, so only
    their distance to the held line ends changes."""
    c, r = d.catenary, d.run
    L = float(c.layout().lengths[0])
    x0, x1 = r.span_range(c)
    a0, a1 = r.analysis_range(c)
    if c.spans is None:
        c.n_spans += 2
    else:
        c.spans = c.spans[:1] + c.spans + c.spans[-1:]
    r.start_position, r.end_position = x0 + L, x1 + L
    r.analysis_start, r.analysis_end = a0 + L, a1 + L


def _steady_arm(mass: float):
    return lambda d: {"steady_arm_mass": [mass] * len(SPEEDS)}


def working_height_uplift(design: Design, elements: int, iterations: int = 4) -> float:
    """Uplift force [N] that makes the pantograph model with springs unstretched at y = 0
    equal one whose roof spring is unstretched at the working height: F' = F + k_roof y_frame,
    with y_frame the step-2 frame height under F' (a fixed point; k_roof times the catenary's
    compliance is about 0.02, so a few passes settle it)."""
    nd = design.catenary.line().n_droppers
    k_roof = design.pantograph.stages[-1].stiffness
    f = design.pantograph.uplift_force
    design = with_own_droppers(design)
    for _ in range(iterations):
        prep = mdl.prepare(design, make_variants(design, nd, {"uplift_force": [f]}), "newmark", elements)
        if prep.states[0] is None:
            raise DesignError("pantograph.uplift_force", f, prep.errors[0])
        f = design.pantograph.uplift_force + k_roof * float(prep.states[0].y_panto[-1])
    return f


def cases(elements: int) -> list[Case]:
    """The cases of the study."""

    def datum(d: Design) -> dict:
        return {"uplift_force": [working_height_uplift(d, elements)] * len(SPEEDS)}

    def ei(factor):
        def fn(d):
            d.catenary.contact_wire.bending_stiffness *= factor
            d.catenary.messenger_wire.bending_stiffness *= factor

        return fn

    def record_every_step(d):
        d.run.record_dt = d.run.dt or NewmarkIntegrator.default_dt

    return [
        Case("nominal", "design", "none (the design as validated)"),
        Case(
            "encumbrance",
            "assumed input",
            "encumbrance 1.2 → 1.0 m",
            _edit(lambda d: setattr(d.catenary, "encumbrance", 1.0)),
        ),
        Case("ei_half", "assumed input", "CW and MW bending stiffness × 0.5", _edit(ei(0.5))),
        Case("ei_double", "assumed input", "CW and MW bending stiffness × 2", _edit(ei(2.0))),
        Case("span_55", "assumed input", "span 60 → 55 m (dropper layout scaled)", _edit(_scale_span(55 / 60))),
        Case("span_65", "assumed input", "span 60 → 65 m (dropper layout scaled)", _edit(_scale_span(65 / 60))),
        Case(
            "steady_arm_half", "assumed input", "steady-arm length 1 → 0.5 m (mass 0.5 kg)", overrides=_steady_arm(0.5)
        ),
        Case("steady_arm_double", "assumed input", "steady-arm length 1 → 2 m (mass 2 kg)", overrides=_steady_arm(2.0)),
        Case(
            "spring_datum",
            "modelling",
            "pantograph roof spring unstretched at the working height (not at y = 0): Fm = F_up at rest",
            overrides=datum,
        ),
        Case(
            "damping",
            "modelling",
            "catenary damped, Rayleigh β = 1e-4 s (not undamped)",
            _edit(lambda d: setattr(d.catenary.damping, "beta", 1e-4)),
        ),
        Case(
            "line_ends",
            "modelling",
            "one more span at each held line end (12 spans, run and analysis shifted by a span)",
            _edit(_held_ends),
        ),
        Case("steady_arm_none", "modelling", "no steady-arm mass (not m/3 on the CW)", overrides=_steady_arm(0.0)),
        Case(
            "one_pass_filter",
            "post-processing",
            "Butterworth applied in one forward pass (not zero phase)",
            zero_phase=False,
        ),
        Case(
            "record_every_step",
            "post-processing",
            "contact force recorded every step (not its 1 ms mean)",
            _edit(record_every_step),
        ),
    ]


def sensitivity_study(design: Design, elements: int | None = None, progress: bool = True) -> dict:
    """Run every case at both speeds; returns the results-file content."""
    if design.pantographs is not None:
        raise DesignError(
            "pantographs", "<a train>", "the sensitivity study is of one pantograph: give a design with [pantograph]"
        )
    n = elements if elements is not None else DEFAULT_ELEMENTS["newmark"]
    design = copy.deepcopy(design)
    design.run.integrator = "newmark"
    rows, nominal = [], None
    for k, case in enumerate(cases(n)):
        if progress:
            print(f"  sensitivity {k + 1}: {case.change}", file=sys.stderr, flush=True)
        plain = case.edit is None and case.overrides is None  # post-processing of the design's run
        if plain and nominal is not None:
            r = nominal
        else:
            d = case.edit(design) if case.edit else design
            over = {"speed_kmh": list(SPEEDS)} | (case.overrides(d) if case.overrides else {})
            r = run_batch(d, over, elements=n)
            r.require_ok(f"sensitivity case '{case.name}'")
            nominal = r if plain else nominal
        rows.append(
            {
                "name": case.name,
                "group": case.group,
                "change": case.change,
                "stats": [en.run_statistics(r, v, case.zero_phase) for v in range(len(SPEEDS))],
            }
        )
    return {"integrator": "newmark", "elements_between_droppers": n, "speeds": list(SPEEDS), "cases": rows}


def render(data: dict) -> str:
    sp = [f"{s:g}" for s in data["speeds"]]
    names = {"mean_N": "Fm", "std_N": "σ", "min_N": "min", "max_N": "max", "uplift_mm": "uplift"}
    head = ["kind", "change"] + [f"{names[q]} {s}" for s in sp for q in SHOWN]
    rows = []
    nominal = next(c for c in data["cases"] if c["name"] == "nominal")
    for c in data["cases"]:
        cells = [c["group"], c["change"]]
        for k in range(len(sp)):
            for q in SHOWN:
                v, v0 = c["stats"][k][q], nominal["stats"][k][q]
                cells.append(fmt(v) if c is nominal else f"{fmt(v)} ({v - v0:+.2f})".replace("-", "−"))
        rows.append(cells)
    lines = [markdown_table(head, rows)]
    lines += [
        "",
        f"Newmark, {data['elements_between_droppers']} elements between droppers; forces in N, "
        "uplift in mm; in brackets the change from the design.",
    ]
    return "\n".join(lines)
