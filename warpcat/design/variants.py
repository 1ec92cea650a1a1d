"""Parameters that may differ between the variants of a batch.

Each is stored with a leading dimension of 1 (shared by all variants) or nvariant,
so a study pays only for what it varies; kernels read ``p[v % p.shape[0]]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from warpcat.design.irregularity import components
from warpcat.design.spec import Design
from warpcat.errors import DesignError

# name: (per-variant trailing shape key, unit, meaning)
PARAMETERS: dict[str, tuple[str, str, str]] = {
    "speed_kmh": ("", "km/h", "pantograph speed"),
    "cw_tension": ("", "N", "contact-wire tension"),
    "mw_tension": ("", "N", "messenger-wire tension"),
    "cw_density": ("", "kg/m", "contact-wire linear density"),
    "mw_density": ("", "kg/m", "messenger-wire linear density"),
    "dropper_stiffness": (
        "dropper",
        "N/m",
        "each dropper's stiffness in tension (an override of one value per variant sets every dropper's)",
    ),
    "dropper_offset": ("dropper", "m", "change of each dropper's unstressed length"),
    "steady_arm_mass": ("", "kg", "steady-arm mass"),
    "stage_mass": ("stage", "kg", "pantograph stage masses, head first, pantograph by pantograph"),
    "stage_stiffness": ("stage", "N/m", "pantograph stage springs, head first, pantograph by pantograph"),
    "stage_damping": ("stage", "N s/m", "pantograph stage dampers, head first, pantograph by pantograph"),
    "uplift_force": (
        "pantograph",
        "N",
        "uplift force of each pantograph at standstill F0; the batch runs F0 + c v^2 at the variant's speed",
    ),
    "uplift_speed_coefficient": (
        "pantograph",
        "N/(km/h)^2",
        "c of each pantograph's uplift F0 + c v^2 (folded into uplift_force when the batch is made)",
    ),
    "contact_stiffness": ("pantograph", "N/m", "penalty contact stiffness of each pantograph"),
    "irregularity": ("irregularity", "m, rad/m, rad", "contact-wire irregularity: amplitude, wavenumber, phase"),
}

PER_VARIANT_SCALAR = ("dropper_stiffness",)
"""Per-dropper parameters whose one-dimensional override holds one value per variant (every
dropper alike); a two-dimensional one, shape (nvariant, ndropper), gives each its own."""
MATRIX_KEYS = ("cw_tension", "mw_tension", "cw_density", "mw_density", "dropper_stiffness", "steady_arm_mass")
"""Parameters that change the matrices (with the design's damping and the batch's dt)."""
STEP1_KEYS = MATRIX_KEYS + ("dropper_offset",)
"""Parameters that change step 1 (gravity and tension)."""
STEP2_KEYS = STEP1_KEYS + ("stage_stiffness", "uplift_force", "contact_stiffness", "irregularity")
"""Parameters that change step 2 (the pantograph pressed on)."""


def nominal(design: Design, ndropper: int) -> dict[str, np.ndarray]:
    """Every parameter at its design value, shape (1, ...)."""
    c, train = design.catenary, design.train
    st = [s for p in train for s in p.stages]
    vals = {
        "speed_kmh": design.run.speed_kmh,
        "cw_tension": c.contact_wire.tension,
        "mw_tension": c.messenger_wire.tension,
        "cw_density": c.contact_wire.linear_density,
        "mw_density": c.messenger_wire.linear_density,
        "dropper_stiffness": c.droppers.stiffnesses(ndropper),
        "dropper_offset": np.zeros(ndropper),
        "steady_arm_mass": c.steady_arm.mass,
        "stage_mass": [s.mass for s in st],
        "stage_stiffness": [s.stiffness for s in st],
        "stage_damping": [s.damping for s in st],
        "uplift_force": [p.uplift_force for p in train],
        "uplift_speed_coefficient": [p.uplift_speed_coefficient for p in train],
        "contact_stiffness": [p.contact_stiffness for p in train],
        "irregularity": components(c.irregularity),
    }
    return {k: np.asarray(v, dtype=np.float64)[None, ...] for k, v in vals.items()}


@dataclass
class Variants:
    """Resolved per-variant parameters of a batch."""

    values: dict[str, np.ndarray]
    """Parameter name -> array of shape (1 or nvariant, ...) [units in PARAMETERS]."""
    nvariant: int
    """Number of variants in the batch."""
    invalid: dict[int, str]
    """Variant index -> reason, for variants refused by the checks; they are not run."""
    design_values: dict[str, np.ndarray]
    """Every parameter at its design value, shape (1, ...) (before the overrides)."""

    def get(self, name: str, v: int) -> np.ndarray | float:
        """Value of parameter `name` for variant v (a float, or an array for vector parameters)."""
        a = self.values[name]
        x = a[v % a.shape[0]]
        return float(x) if x.ndim == 0 else x

    def key(self, v: int, names: tuple[str, ...]) -> bytes:
        """Bytes identifying variant v's values of `names` (equal keys: equal values)."""
        return b"".join(np.ascontiguousarray(self.get(k, v), dtype=np.float64).tobytes() for k in names)


def make_variants(design: Design, ndropper: int, overrides: dict | None = None) -> Variants:
    """Resolve `overrides` (name -> sequence with one entry per variant) against the design.

    An unknown name or a wrong shape raises DesignError; a variant whose values are out of
    range is recorded in `invalid` with the field, value and allowed range, and the rest
    of the batch goes on.
    """
    values = nominal(design, ndropper)
    own = dict(values)
    overrides = overrides or {}
    nv = 1
    for name, raw in overrides.items():
        if name not in PARAMETERS:
            raise DesignError(f"variants.{name}", "...", f"unknown parameter; allowed: {sorted(PARAMETERS)}")
        arr = np.asarray(raw, dtype=np.float64)
        trail = values[name].shape[1:]
        if PARAMETERS[name][0] == "pantograph" and trail == (1,) and arr.ndim <= 1:
            arr = arr.reshape(-1, 1)  # one pantograph: one value per variant
        if name in PER_VARIANT_SCALAR and arr.ndim <= 1:
            arr = np.repeat(arr.reshape(-1, 1), trail[0], axis=1)  # one value per variant: every dropper's
        if arr.ndim == len(trail):
            arr = arr[None, ...]
        if arr.shape[1:] != trail:
            raise DesignError(
                f"variants.{name}", f"<shape {arr.shape}>", f"must have shape (nvariant, {', '.join(map(str, trail))})"
            )
        if arr.shape[0] != 1:
            if nv not in (1, arr.shape[0]):
                raise DesignError(
                    f"variants.{name}",
                    f"<{arr.shape[0]} variants>",
                    f"must have 1 or {nv} variants like the other parameters",
                )
            nv = arr.shape[0]
        values[name] = arr
    values, own = with_speed_uplift(values), with_speed_uplift(own)
    var = Variants(values=values, nvariant=nv, invalid={}, design_values=own)
    for v in range(nv):
        reason = _check(design, var, v)
        if reason:
            var.invalid[v] = reason
    return var


def with_speed_uplift(values: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """`values` with each pantograph's uplift F0 + c v^2 at each variant's speed (Pantograph.uplift_at);
    unchanged (the same arrays) where every c is 0."""
    c = values["uplift_speed_coefficient"]
    if not c.any():
        return values
    speed = values["speed_kmh"].reshape(-1, 1)
    return dict(values, uplift_force=values["uplift_force"] + c * speed**2)


def _check(design: Design, var: Variants, v: int) -> str | None:
    positive = [
        "cw_tension",
        "mw_tension",
        "cw_density",
        "mw_density",
        "dropper_stiffness",
        "uplift_force",
        "contact_stiffness",
        "stage_mass",
        "speed_kmh",
    ]
    for name in positive:
        x = np.atleast_1d(var.get(name, v))
        if PARAMETERS[name][0] == "pantograph":
            x = x[:1]  # a trailing pantograph may be lowered: uplift and contact stiffness 0 (below)
        bad = ~(np.isfinite(x) & (x > 0))
        if bad.any():
            return str(
                DesignError(
                    f"variants.{name}[{v}]", float(x[bad][0]), f"must be a finite number > 0 {PARAMETERS[name][1]}"
                )
            )
    for name in [
        "steady_arm_mass",
        "stage_stiffness",
        "stage_damping",
        "uplift_force",
        "uplift_speed_coefficient",
        "contact_stiffness",
    ]:
        x = np.atleast_1d(var.get(name, v))
        bad = ~(np.isfinite(x) & (x >= 0))
        if bad.any():
            return str(
                DesignError(
                    f"variants.{name}[{v}]", float(x[bad][0]), f"must be a finite number >= 0 {PARAMETERS[name][1]}"
                )
            )
    if not np.all(np.isfinite(var.get("irregularity", v))):
        return str(DesignError(f"variants.irregularity[{v}]", "<not finite>", "must be finite numbers"))
    off = var.get("dropper_offset", v)
    if not np.all(np.isfinite(off)) or np.any(np.abs(off) >= design.catenary.encumbrance):
        return str(
            DesignError(
                f"variants.dropper_offset[{v}]",
                float(np.max(np.abs(off))),
                f"must be finite with |offset| < the encumbrance {design.catenary.encumbrance} m",
            )
        )
    own = section_wire_values(design, var, v)
    if own is None:
        c = math.sqrt(var.get("cw_tension", v) / var.get("cw_density", v))
    else:
        c = float(np.sqrt(own[:, 0, 0] / own[:, 0, 1]).min())
    speed = var.get("speed_kmh", v)
    if speed / 3.6 >= c:
        return str(
            DesignError(
                f"variants.speed_kmh[{v}]", speed, f"must be below the contact-wire wave speed {c * 3.6:.1f} km/h"
            )
        )
    return None


@dataclass
class VariantData:
    """Scalars of one variant, as the statics and the reference use them."""

    T: tuple[float, float]
    """Tension of (CW, MW) [N]."""
    rho: tuple[float, float]
    """Linear density of (CW, MW) [kg/m]."""
    EI: tuple[float, float]
    """Bending stiffness of (CW, MW) [N m^2]."""
    k_d: np.ndarray
    """Each dropper's stiffness [N/m], shape (ndropper,)."""
    offset: np.ndarray
    """Dropper unstressed-length offsets [m], shape (ndropper,)."""
    m_sa: float
    """Steady-arm mass [kg]."""
    k_sa: float
    k_ms: float | None
    """Messenger support stiffness at the interior masts [N/m]; None: held rigidly."""
    """Steady-arm vertical stiffness [N/m]."""
    stage_m: np.ndarray
    """Stage masses [kg], head first, pantograph by pantograph, shape (nstage,)."""
    stage_k: np.ndarray
    stage_r: np.ndarray
    uplift: np.ndarray
    """Static uplift of each pantograph [N], shape (npanto,)."""
    k_c: np.ndarray
    """Contact stiffness of each pantograph [N/m], shape (npanto,)."""
    first: np.ndarray
    """Index of each pantograph's first stage, and nstage last, shape (npanto + 1,)."""
    offsets: np.ndarray
    """Each pantograph's distance behind the first [m], shape (npanto,)."""
    irregularity: np.ndarray
    """Contact-wire irregularity components (amplitude [m], wavenumber [rad/m], phase [rad]), shape (K, 3)."""
    speed: float
    """Pantograph speed [m/s]."""
    alpha: float
    beta: float
    section_wires: np.ndarray | None = None
    """Each tension section's (T, rho, EI) of (CW, MW), shape (nsection, 2, 3), where a section
    has wires of its own (warpcat.design.sections.SectionWires); None: every section's are T,
    rho, EI."""

    @property
    def npanto(self) -> int:
        return len(self.first) - 1

    def stages(self, q: int) -> slice:
        """The stages of pantograph q in stage_m, stage_k, stage_r."""
        return slice(int(self.first[q]), int(self.first[q + 1]))


def stage_first(train: list) -> np.ndarray:
    """Index of each pantograph's first stage in the stage arrays of `train` (Design.train), and
    the stage count last, shape (npanto + 1,)."""
    return np.concatenate([[0], np.cumsum([len(p.stages) for p in train])]).astype(int)


def section_wire_values(design: Design, var: Variants, v: int) -> np.ndarray | None:
    """Each tension section's (T, rho, EI) of (CW, MW) for variant v, shape (nsection, 2, 3):
    a section's own value where it has one, else the variant's (its tension and density may be
    varied) or the catenary's; None where no section has wires of its own."""
    sec = design.catenary.sections
    if sec is None or sec.wires is None:
        return None
    varied = (("cw_tension", "cw_density"), ("mw_tension", "mw_density"))
    out = np.zeros((len(sec.wires), 2, 3))
    for s, (own, wires) in enumerate(zip(sec.wires, design.catenary.section_wires())):
        for w, (mine, wire, keys) in enumerate(zip((own.contact_wire, own.messenger_wire), wires, varied)):
            T = var.get(keys[0], v) if mine is None or mine.tension is None else mine.tension
            rho = var.get(keys[1], v) if mine is None or mine.linear_density is None else mine.linear_density
            out[s, w] = T, rho, wire.bending_stiffness
    return out


def variant_data(
    design: Design, var: Variants, v: int, first: np.ndarray | None = None, offsets: np.ndarray | None = None
) -> VariantData:
    """The scalars of variant v of `var` (`first`: stage_first(design.train) and `offsets` the
    pantographs' offsets [m], when already known)."""
    c = design.catenary
    g = var.get
    return VariantData(
        T=(g("cw_tension", v), g("mw_tension", v)),
        rho=(g("cw_density", v), g("mw_density", v)),
        EI=(c.contact_wire.bending_stiffness, c.messenger_wire.bending_stiffness),
        k_d=np.atleast_1d(g("dropper_stiffness", v)),
        offset=np.atleast_1d(g("dropper_offset", v)),
        m_sa=g("steady_arm_mass", v),
        k_sa=c.steady_arm.stiffness,
        k_ms=c.messenger_support,
        stage_m=np.atleast_1d(g("stage_mass", v)),
        stage_k=np.atleast_1d(g("stage_stiffness", v)),
        stage_r=np.atleast_1d(g("stage_damping", v)),
        uplift=np.atleast_1d(g("uplift_force", v)),
        k_c=np.atleast_1d(g("contact_stiffness", v)),
        first=stage_first(design.train) if first is None else first,
        offsets=np.array([p.offset for p in design.train]) if offsets is None else offsets,
        irregularity=np.atleast_2d(g("irregularity", v)),
        speed=g("speed_kmh", v) / 3.6,
        alpha=c.damping.alpha,
        beta=c.damping.beta,
        section_wires=section_wire_values(design, var, v),
    )
