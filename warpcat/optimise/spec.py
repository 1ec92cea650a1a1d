"""The optimisation file (`warpcat optimise FILE.toml`): what is optimised, over which speeds, for
which objective, within which bounds and constraints. Every refusal names the key, the value
and what is allowed (DesignError)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from warpcat.design.spec import Design
from warpcat.dynamics.integrators import NAMES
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
        d["design_toml"] = _design_text(self.design)
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _design_text(design: Design) -> str:
    from warpcat.design.io import design_to_toml

    return design_to_toml(design)


def _take(table: dict, key: str, where: str, kind, default, check=None, allowed: str = ""):
    if key not in table:
        return default
    v = table[key]
    ok = isinstance(v, kind) and not (kind in (int, float, (int, float)) and isinstance(v, bool))
    if ok and check is not None:
        ok = check(v)
    if not ok:
        raise DesignError(f"{where}.{key}", v, allowed)
    return float(v) if kind == (int, float) else v


def _refuse_unknown(table, allowed, where: str) -> None:
    if not isinstance(table, dict):
        raise DesignError(where, table, "must be a TOML table")
    for k in table:
        if k not in allowed:
            raise DesignError(f"{where}.{k}" if where else k, table[k], f"unknown key; allowed: {', '.join(allowed)}")


NUM = (int, float)


def parse(data: dict, folder: Path | str = ".") -> OptimiseSpec:
    """Check an optimisation file read from TOML."""
    from warpcat.campaigns.files import _base_design

    _refuse_unknown(data, TOP_KEYS, "")
    head = data.get("optimise", {})
    _refuse_unknown(head, ("name", "design", "method", "max_iterations", "tolerance", "first_step"), "optimise")
    if "design" not in head:
        raise DesignError("optimise.design", None, "is required: a preset name or a design file")
    design, source = _base_design(head["design"], "optimise.design", Path(folder))
    name = _take(head, "name", "optimise", str, "optimise", lambda s: bool(s), "must be a non-empty string")

    sp = data.get("speeds", {})
    _refuse_unknown(sp, ("kmh", "weights"), "speeds")
    if "kmh" not in sp:
        raise DesignError("speeds.kmh", None, "is required: one speed or a list [km/h]")
    kmh = sp["kmh"] if isinstance(sp["kmh"], list) else [sp["kmh"]]
    for i, s in enumerate(kmh):
        if not (isinstance(s, NUM) and not isinstance(s, bool) and 0 < s <= 500):
            raise DesignError(f"speeds.kmh[{i}]", s, "must be a speed in (0, 500] km/h")
    weights = sp.get("weights", [1.0] * len(kmh))
    if not (isinstance(weights, list) and len(weights) == len(kmh)):
        raise DesignError("speeds.weights", weights, f"must be a list of {len(kmh)} weights, one per speed")
    for i, w in enumerate(weights):
        if not (isinstance(w, NUM) and not isinstance(w, bool) and w >= 0):
            raise DesignError(f"speeds.weights[{i}]", w, "must be a number >= 0")
    if sum(weights) <= 0:
        raise DesignError("speeds.weights", weights, "must not all be 0")

    ob = data.get("objective", {})
    _refuse_unknown(ob, ("kind",), "objective")
    objective = _take(
        ob,
        "kind",
        "objective",
        str,
        "sigma_over_fm",
        lambda s: s in OBJECTIVES,
        f"must be one of {', '.join(OBJECTIVES)}",
    )

    va = data.get("variables", {})
    _refuse_unknown(va, ("droppers", "symmetric", "presag", "tensions"), "variables")
    droppers = _take(
        va,
        "droppers",
        "variables",
        str,
        "position",
        lambda s: s in DROPPER_MODES,
        f"must be one of {', '.join(DROPPER_MODES)}",
    )
    symmetric = _take(va, "symmetric", "variables", bool, True, allowed="must be true or false")
    presag = _take(va, "presag", "variables", bool, True, allowed="must be true or false")
    tensions = _take(va, "tensions", "variables", bool, False, allowed="must be true or false")
    if droppers == "none" and not presag and not tensions:
        raise DesignError("variables", va, "must name at least one design variable (droppers, presag, tensions)")

    bo = data.get("bounds", {})
    _refuse_unknown(bo, ("dropper_mm", "presag_mm", "tension_pct"), "bounds")
    dropper_mm = _take(bo, "dropper_mm", "bounds", NUM, 20.0, lambda x: 0 < x <= 200, "must be in (0, 200] mm")
    lo_hi = bo.get("presag_mm", [0.0, 150.0])
    if not (
        isinstance(lo_hi, list)
        and len(lo_hi) == 2
        and all(isinstance(x, NUM) for x in lo_hi)
        and 0 <= lo_hi[0] < lo_hi[1] <= 1000
    ):
        raise DesignError("bounds.presag_mm", lo_hi, "must be [low, high] with 0 <= low < high <= 1000 mm")
    tension_pct = _take(bo, "tension_pct", "bounds", NUM, 10.0, lambda x: 0 < x <= 50, "must be in (0, 50] %")

    co = data.get("constraints", {})
    _refuse_unknown(co, ("cw_height_mm", "min_dropper_force"), "constraints")
    cw_height = _take(co, "cw_height_mm", "constraints", NUM, 20.0, lambda x: x > 0, "must be > 0 mm")
    min_force = _take(co, "min_dropper_force", "constraints", NUM, 10.0, lambda x: x >= 0, "must be >= 0 N")

    method = _take(
        head, "method", "optimise", str, "SLSQP", lambda s: s in METHODS, f"must be one of {', '.join(METHODS)}"
    )
    if method == "L-BFGS-B" and co:
        raise DesignError(
            "optimise.method", method, "L-BFGS-B takes bounds only; the [constraints] need SLSQP (or remove them)"
        )
    if method == "L-BFGS-B":
        cw_height = min_force = None
    max_it = _take(head, "max_iterations", "optimise", int, 15, lambda n: 1 <= n <= 1000, "must be in 1..1000")
    tol = _take(head, "tolerance", "optimise", NUM, 1e-4, lambda x: 0 < x < 1, "must be in (0, 1)")
    first = _take(head, "first_step", "optimise", NUM, 2.0, lambda x: 0 < x <= 50, "must be in (0, 50] (mm or %)")

    gr = data.get("gradient", {})
    _refuse_unknown(gr, ("kind", "step_mm", "step_pct"), "gradient")
    gradient = _take(
        gr, "kind", "gradient", str, "central", lambda s: s in GRADIENTS, f"must be one of {', '.join(GRADIENTS)}"
    )
    step_mm = _take(gr, "step_mm", "gradient", NUM, 0.5, lambda x: 0 < x <= 10, "must be in (0, 10] mm")
    step_pct = _take(gr, "step_pct", "gradient", NUM, 0.1, lambda x: 0 < x <= 5, "must be in (0, 5] %")

    rb = data.get("robust", {})
    _refuse_unknown(rb, ("draws", "std_mm", "seed", "statistic", "quantile"), "robust")
    robust = Robust(
        draws=_take(rb, "draws", "robust", int, 0, lambda n: 0 <= n <= 4096, "must be in 0..4096"),
        std_mm=_take(rb, "std_mm", "robust", NUM, 5.0, lambda x: x > 0, "must be > 0 mm"),
        seed=_take(rb, "seed", "robust", int, 1, allowed="must be an integer"),
        statistic=_take(
            rb, "statistic", "robust", str, "mean", lambda s: s in STATISTICS, f"must be one of {', '.join(STATISTICS)}"
        ),
        quantile=_take(rb, "quantile", "robust", NUM, 0.9, lambda q: 0 < q < 1, "must be in (0, 1)"),
    )
    rs = data.get("robustness", {})
    _refuse_unknown(rs, ("samples", "std_mm", "seed", "campaign"), "robustness")
    robustness = Robustness(
        samples=_take(rs, "samples", "robustness", int, 64, lambda n: 0 <= n <= 4096, "must be in 0..4096"),
        std_mm=_take(rs, "std_mm", "robustness", NUM, 5.0, lambda x: x > 0, "must be > 0 mm"),
        seed=_take(rs, "seed", "robustness", int, 50318, allowed="must be an integer"),
        campaign=_campaign_path(rs, Path(folder)),
    )
    ru = data.get("run", {})
    _refuse_unknown(ru, ("integrator", "elements", "dt", "lanes"), "run")
    integrator = _take(
        ru,
        "integrator",
        "run",
        str,
        design.run.integrator,
        lambda s: s in NAMES,
        f"must be one of {', '.join(NAMES)}",
    )
    elements = _take(ru, "elements", "run", int, None, lambda n: 1 <= n <= 200, "must be in 1..200")
    dt = _take(ru, "dt", "run", NUM, None, lambda x: 0 < x <= 1e-2, "must be in (0, 0.01] s")
    lanes = _take(ru, "lanes", "run", int, 8, lambda n: n in (1, 2, 4, 8, 16), "must be 1, 2, 4, 8 or 16")
    if presag and design.catenary.droppers.unstressed_lengths is not None:
        raise DesignError(
            "variables.presag",
            True,
            "the design gives its dropper lengths (catenary.droppers.unstressed_lengths): "
            "pre-sag no longer sets them; optimise the dropper lengths instead",
        )
    return OptimiseSpec(
        name=name,
        design=design,
        design_source=source,
        speeds=[float(s) for s in kmh],
        weights=[float(w) for w in weights],
        objective=objective,
        droppers=droppers,
        symmetric=symmetric,
        presag=presag,
        tensions=tensions,
        dropper_mm=dropper_mm,
        presag_mm=(float(lo_hi[0]), float(lo_hi[1])),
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


def _campaign_path(table: dict, folder: Path) -> str | None:
    if "campaign" not in table:
        return None
    c = table["campaign"]
    path = folder / c if isinstance(c, str) and not Path(c).is_absolute() else Path(str(c))
    if not (isinstance(c, str) and path.is_file()):
        raise DesignError("robustness.campaign", c, f"must be a campaign file ({path} not found)")
    return str(path)


def load(path: str | Path) -> OptimiseSpec:
    from warpcat.design.io import read_toml

    path = Path(path)
    return parse(read_toml(path, "FILE", "optimisation file"), path.parent)
