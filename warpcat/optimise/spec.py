"""The optimisation file (`warpcat optimise FILE.toml`): what is optimised, over which speeds, for
which objective, within which bounds and constraints. Every refusal names the key, the value
and what is allowed (DesignError)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from warpcat.campaigns.files import Campaign
from warpcat.campaigns.files import load as load_campaign
from warpcat.checks import check_choice
from warpcat.design import toml_table as tt
from warpcat.design.io import base_design, design_to_toml, read_toml
from warpcat.design.spec import Design
from warpcat.dynamics.integrators import NAMES, scheme
from warpcat.errors import DesignError

OBJECTIVES = {
    "sigma_over_fm": "σ / Fm (minimised)",
    "sigma": "σ [N] (minimised)",
    "stat_min": "−(Fm − 3σ) [N] (Fm − 3σ maximised)",
    "min_force": "−(actual minimum) [N] (the actual minimum maximised)",
}
"""Objective names and what is minimised, per speed; the speeds' values are weighted."""

DROPPER_MODES = ("none", "dropper", "position")
"""Dropper-length variables: none; one per dropper of the line; one per position of a span type
(the same change in every span of that type)."""

METHODS = ("L-BFGS-B", "SLSQP")
GRADIENTS = ("central", "forward")
STATISTICS = ("mean", "quantile")

TOP_KEYS = (
    "optimise",
    "speeds",
    "objective",
    "variables",
    "bounds",
    "constraints",
    "gradient",
    "robust",
    "run",
    "robustness",
)


@dataclass
class Robust:
    """Optimise a statistic of the objective over a fixed set of dropper-length draws
    (N(0, std_mm) per dropper, seeded) instead of its nominal value."""

    draws: int = 0
    std_mm: float = 5.0
    seed: int = 1
    statistic: str = "mean"
    quantile: float = 0.9


@dataclass
class Robustness:
    """The Monte Carlo check after the optimisation: nominal and optimised designs under the same
    dropper-length draws (common random numbers), at the first speed."""

    samples: int = 64
    std_mm: float = 5.0
    seed: int = 50318
    campaign: str | None = None
    """A Monte Carlo campaign file (relative to the optimisation file): its first `samples` draws
    of every input, at its speed, instead of N(0, std_mm) dropper-length errors."""


@dataclass
class OptimiseSpec:
    name: str
    design: Design
    design_source: str
    speeds: list[float]
    weights: list[float]
    objective: str = "sigma_over_fm"
    droppers: str = "position"
    symmetric: bool = True
    presag: bool = True
    tensions: bool = False
    dropper_mm: float = 20.0
    """Bound on each dropper-length change [mm], ±."""
    presag_mm: tuple[float, float] = (0.0, 150.0)
    """Bounds on the pre-sag itself [mm]."""
    tension_pct: float = 10.0
    """Bound on each tension's change [% of nominal], ±."""
    cw_height_mm: float | None = 20.0
    """Static CW height within ± this of the pre-sag target at every dropper [mm] (None: free)."""
    min_dropper_force: float | None = 10.0
    """Every dropper taut at rest with at least this force [N] (None: free)."""
    method: str = "SLSQP"
    max_iterations: int = 15
    tolerance: float = 1e-4
    """Stopping tolerance on the scaled objective (driver: its first step's units)."""
    first_step: float = 2.0
    """Length of the optimiser's first step along the steepest variable [its units]."""
    gradient: str = "central"
    step_mm: float = 0.5
    step_pct: float = 0.1
    robust: Robust = field(default_factory=Robust)
    robustness: Robustness = field(default_factory=Robustness)
    integrator: str = "newmark"
    elements: int | None = None
    dt: float | None = None
    lanes: int = 8

    def digest(self) -> str:
        """Identifies everything that decides the iterates (resume refuses another file's directory)."""
        d = asdict(self)
        d.pop("design")
        d.pop("name")
        d.pop("robustness")
        for k in ("max_iterations", "tolerance", "lanes"):  # the stop and the packing: not the points asked for
            d.pop(k)
        d["design_toml"] = design_to_toml(self.design)
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


OPTIMISE_KEYS = ("name", "design", "method", "max_iterations", "tolerance", "first_step")


def parse(data: dict, folder: Path | str = ".") -> OptimiseSpec:
    """Check an optimisation file read from TOML, with the design and the robustness campaign it
    names (`folder`: the file's folder, where the names they are given by start)."""
    folder = Path(folder)
    top = tt.Table(data, "", TOP_KEYS)
    head = top.table("optimise", OPTIMISE_KEYS)
    if "design" not in head:
        raise DesignError("optimise.design", None, "is required: a preset name or a design file")
    design, source = base_design(head.get("design"), "optimise.design", folder)
    scheme(design.run.integrator, "optimise.design: run.integrator")
    name = head.string("name", "optimise")
    if not name:
        raise DesignError("optimise.name", name, "must be a non-empty string")

    sp = top.table("speeds", ("kmh", "weights"))
    if "kmh" not in sp:
        raise DesignError("speeds.kmh", None, "is required: one speed or a list [km/h]")
    kmh = sp.get("kmh") if isinstance(sp.get("kmh"), list) else [sp.get("kmh")]
    kmh = [tt.number(f"speeds.kmh[{i}]", s, "km/h", above=0, at_most=500) for i, s in enumerate(kmh)]
    weights = sp.get("weights", [1.0] * len(kmh))
    if not (isinstance(weights, list) and len(weights) == len(kmh)):
        raise DesignError("speeds.weights", weights, f"must be a list of {len(kmh)} weights, one per speed")
    weights = [tt.number(f"speeds.weights[{i}]", w, at_least=0) for i, w in enumerate(weights)]
    if sum(weights) <= 0:
        raise DesignError("speeds.weights", weights, "must not all be 0")

    objective = top.table("objective", ("kind",)).string("kind", "sigma_over_fm", tuple(OBJECTIVES))

    va = top.table("variables", ("droppers", "symmetric", "presag", "tensions"))
    droppers = va.string("droppers", "position", DROPPER_MODES)
    symmetric = va.boolean("symmetric", True)
    presag = va.boolean("presag", True)
    tensions = va.boolean("tensions", False)
    if droppers == "none" and not presag and not tensions:
        raise DesignError("variables", va.data, "must name at least one design variable (droppers, presag, tensions)")

    bo = top.table("bounds", ("dropper_mm", "presag_mm", "tension_pct"))
    dropper_mm = bo.number("dropper_mm", 20.0, "mm", above=0, at_most=200)
    presag_mm = _presag_bounds(bo.get("presag_mm", [0.0, 150.0]))
    tension_pct = bo.number("tension_pct", 10.0, "%", above=0, at_most=50)

    co = top.table("constraints", ("cw_height_mm", "min_dropper_force"))
    cw_height = co.number("cw_height_mm", 20.0, "mm", above=0)
    min_force = co.number("min_dropper_force", 10.0, "N", at_least=0)

    method = head.string("method", "SLSQP", METHODS)
    if method == "L-BFGS-B" and co:
        raise DesignError(
            "optimise.method", method, "L-BFGS-B takes bounds only; the [constraints] need SLSQP (or remove them)"
        )
    if method == "L-BFGS-B":
        cw_height = min_force = None
    max_it = head.integer("max_iterations", 15, 1, 1000)
    tol = head.number("tolerance", 1e-4, above=0, below=1)
    first = head.number("first_step", 2.0, "mm or %", above=0, at_most=50)

    gr = top.table("gradient", ("kind", "step_mm", "step_pct"))
    gradient = gr.string("kind", "central", GRADIENTS)
    step_mm = gr.number("step_mm", 0.5, "mm", above=0, at_most=10)
    step_pct = gr.number("step_pct", 0.1, "%", above=0, at_most=5)

    rb = top.table("robust", ("draws", "std_mm", "seed", "statistic", "quantile"))
    robust = Robust(
        draws=rb.integer("draws", 0, 0, 4096),
        std_mm=rb.number("std_mm", 5.0, "mm", above=0),
        seed=rb.integer("seed", 1, 0),
        statistic=rb.string("statistic", "mean", STATISTICS),
        quantile=rb.number("quantile", 0.9, above=0, below=1),
    )
    rs = top.table("robustness", ("samples", "std_mm", "seed", "campaign"))
    robustness = Robustness(
        samples=rs.integer("samples", 64, 0, 4096),
        std_mm=rs.number("std_mm", 5.0, "mm", above=0),
        seed=rs.integer("seed", 50318, 0),
        campaign=_campaign_path(rs, folder),
    )
    ru = top.table("run", ("integrator", "elements", "dt", "lanes"))
    integrator = ru.string("integrator", design.run.integrator, NAMES)
    elements = ru.integer("elements", None, 1, 200)
    dt = ru.number("dt", None, "s", above=0, at_most=1e-2)
    lanes = ru.integer("lanes", 8)
    if "lanes" in ru:
        check_choice("run.lanes", lanes, (1, 2, 4, 8, 16))
    if presag and design.catenary.droppers.unstressed_lengths is not None:
        raise DesignError(
            "variables.presag",
            True,
            "the design gives its dropper lengths (catenary.droppers.unstressed_lengths): "
            "pre-sag no longer sets them; optimise the dropper lengths instead",
        )
    if presag:
        check_presag_bounds(design, presag_mm)
    if robustness.campaign is not None:
        robustness_campaign(robustness.campaign, design, rs.get("campaign"))
    return OptimiseSpec(
        name=name,
        design=design,
        design_source=source,
        speeds=kmh,
        weights=weights,
        objective=objective,
        droppers=droppers,
        symmetric=symmetric,
        presag=presag,
        tensions=tensions,
        dropper_mm=dropper_mm,
        presag_mm=presag_mm,
        tension_pct=tension_pct,
        cw_height_mm=cw_height,
        min_dropper_force=min_force,
        method=method,
        max_iterations=max_it,
        tolerance=tol,
        first_step=first,
        gradient=gradient,
        step_mm=step_mm,
        step_pct=step_pct,
        robust=robust,
        robustness=robustness,
        integrator=integrator,
        elements=elements,
        dt=dt,
        lanes=lanes,
    )


def _presag_bounds(lo_hi) -> tuple[float, float]:
    """[low, high] of the pre-sag [mm], 0 <= low < high <= 1000."""
    allowed = "must be [low, high] with 0 <= low < high <= 1000 mm"
    if not (isinstance(lo_hi, list) and len(lo_hi) == 2):
        raise DesignError("bounds.presag_mm", lo_hi, allowed)
    lo, hi = (tt.number(f"bounds.presag_mm[{i}]", x, "mm", at_least=0, at_most=1000) for i, x in enumerate(lo_hi))
    if not lo < hi:
        raise DesignError("bounds.presag_mm", lo_hi, allowed)
    return lo, hi


def check_presag_bounds(design: Design, presag_mm: tuple[float, float]) -> None:
    """The pre-sag bounds [mm] hold every span's nominal pre-sag: the optimisation starts there,
    and its one pre-sag change is shared by all spans."""
    presags = 1e3 * design.catenary.layout().presags
    low, high = float(presags.min()), float(presags.max())
    if not (presag_mm[0] - low <= 0.0 <= presag_mm[1] - high):
        nominal = f"{low:g} mm in every span" if low == high else f"{low:g} mm to {high:g} mm over the spans"
        raise DesignError(
            "bounds.presag_mm",
            list(presag_mm),
            f"must hold the design's nominal pre-sag ({nominal}): low <= {low:g} mm and high >= {high:g} mm, "
            "as the optimisation starts there and one pre-sag change is shared by all spans",
        )


def _campaign_path(rs: tt.Table, folder: Path) -> str | None:
    if "campaign" not in rs:
        return None
    c = tt.string("robustness.campaign", rs.get("campaign"))
    path = folder / c if not Path(c).is_absolute() else Path(c)
    if not path.is_file():
        raise DesignError("robustness.campaign", c, f"must be a campaign file ({path} not found)")
    return str(path)


def robustness_campaign(path: str | Path, design: Design, given=None) -> Campaign:
    """The Monte Carlo campaign of the robustness check (its first draws applied to the nominal
    and the optimised design, in one batch), read and checked: it is a valid campaign file; it
    draws ([[vary]]) on no grid; it studies the design's line (the same catenary and
    pantographs: spans, droppers, wires, pantographs); and each input it draws is one the
    kernels vary inside one batch (one mesh for every draw). `given`: the name as the file
    gives it (the refusals' value; default `path`)."""
    field_, given = "robustness.campaign", str(path) if given is None else given
    try:
        camp = load_campaign(path)
    except DesignError as e:
        raise DesignError(field_, given, f"is not a valid campaign file: {e}") from None
    if camp.grid_points != 1:
        axes = ", ".join(f"{g.where} ({g.path})" for g in camp.grid)
        raise DesignError(
            field_, given, f"has a grid ({axes}): must be a Monte Carlo study without a grid ([[vary]] inputs only)"
        )
    if not camp.vary:
        raise DesignError(field_, given, "draws nothing: must be a Monte Carlo study ([[vary]] inputs)")
    diff = _first_difference(
        {"catenary": dataclasses.asdict(camp.design.catenary), "pantographs": _train(camp.design)},
        {"catenary": dataclasses.asdict(design.catenary), "pantographs": _train(design)},
    )
    if diff is not None:
        where, theirs, ours = diff
        raise DesignError(
            field_,
            given,
            f"must study the optimised design's line: its design has {where} = {theirs!r}, the optimisation's "
            f"{ours!r} (the same catenary and pantographs are needed: its draws are applied to this line)",
        )
    for inp in camp.inputs:
        if inp.kernel is None:
            raise DesignError(
                field_,
                given,
                f"draws {inp.path} ({inp.where}), which changes the mesh or the matrices: the check runs "
                "every draw in one batch of one mesh; draw only inputs the kernels vary (tensions, densities, "
                "dropper-length errors, pantograph parameters, speed, irregularity)",
            )
    return camp


def _train(design: Design) -> list[dict]:
    return [dataclasses.asdict(q) for q in design.train]


def _first_difference(a, b, where: str = ""):
    """The first dotted path where nested dicts and lists a and b differ, with both values (None: equal)."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in list(a) + [k for k in b if k not in a]:
            d = _first_difference(a.get(k), b.get(k), f"{where}.{k}" if where else k)
            if d is not None:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            d = _first_difference(x, y, f"{where}[{i}]")
            if d is not None:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        return f"{where} (length)", len(a), len(b)
    return None if a == b else (where, a, b)


def load(path: str | Path) -> OptimiseSpec:
    """Read and check an optimisation file, with the files it names."""
    path = Path(path)
    return parse(read_toml(path, "FILE", "optimisation file"), path.parent)
