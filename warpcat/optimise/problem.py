"""The optimisation problem: design variables as overrides of one batch, the objective of a set of
design points from one batch run, its finite-difference gradient, and the static constraints.

Design variables (units of x):
- dropper-length changes [mm], per dropper or per position of a span type (`symmetric`: a
  position and its mirror in the span share one variable);
- the pre-sag change [mm], the same for every span. The dropper lengths follow it through the
  linear statics that set them (`design_lengths` is affine in the pre-sag targets, so the change
  is exactly Δp times the lengths' derivative, taken at the nominal tensions);
- the CW and MW tension changes [% of nominal]; each tension re-designs the dropper lengths
  for its own statics (a matrix group's lengths), as a campaign's tension does.

Every design point of one gradient (the point and its 2n or n perturbations), every speed and
every robust draw run in one batch: one `run_batch` per evaluation.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from warpcat.design.spec import Design
from warpcat.design.variants import make_variants, variant_data
from warpcat.dynamics.batch import run_batch
from warpcat.dynamics.integrators import DEFAULT_ELEMENTS, SCHEMES
from warpcat.errors import SolveError
from warpcat.fem.mesh import CW, build_mesh, dof
from warpcat.optimise.spec import OptimiseSpec, check_presag_bounds
from warpcat.post import en50318 as en
from warpcat.statics.groups import make_group
from warpcat.statics.linear import design_lengths, step1
from warpcat.statics.own_droppers import with_own_droppers


@dataclass
class Variables:
    names: list[str]
    units: list[str]
    lower: np.ndarray
    upper: np.ndarray
    step: np.ndarray
    """Finite-difference step of each variable (its units)."""
    P: np.ndarray
    """Dropper-length change per unit of each variable [m], shape (ndropper, n)."""
    cw: int | None
    mw: int | None
    """Index of the CW and MW tension variables, or None."""

    @property
    def n(self) -> int:
        return len(self.names)


def with_presag(design: Design, delta_m: float) -> Design:
    """The design with every span's pre-sag changed by delta_m [m]."""
    d = copy.deepcopy(design)
    c = d.catenary
    if c.span_types:  # a pre-sag at its lower bound 0 may come out as -1e-17: held at 0
        c.span_types = [dataclasses.replace(t, presag=max(0.0, t.presag + delta_m)) for t in c.span_types]
    else:
        c.presag = max(0.0, c.presag + delta_m)
    return d


class Problem:
    """Evaluates design points of an OptimiseSpec; `progress(share)` is called as each batch runs."""

    def __init__(self, spec: OptimiseSpec, progress=None):
        self.spec = spec
        self.design = with_own_droppers(spec.design)  # every candidate takes the nominal droppers' own EA / L
        self.progress = progress
        n = spec.elements or self.design.run.elements_between_droppers or DEFAULT_ELEMENTS[spec.integrator]
        self.mesh = build_mesh(self.design.catenary, n)
        self.layout = self.design.catenary.layout()
        self.nd = self.layout.n_droppers
        self.runs = 0
        self.wall_s = 0.0
        self.vars = self._variables()
        self.draws = self._draws()

    # --- variables -------------------------------------------------------------------------
    def _variables(self) -> Variables:
        s, lay = self.spec, self.layout
        names, units, lo, hi, step, cols = [], [], [], [], [], []
        span = lay.dropper_span
        pos = np.concatenate([np.arange(len(p)) for p in lay.positions])
        npos = np.array([len(lay.positions[k]) for k in span])
        kind = np.array([lay.names[k] for k in span])
        if s.droppers != "none":
            mirror = np.minimum(pos, npos - 1 - pos) if s.symmetric else pos
            if s.droppers == "dropper":
                keys = list(zip(span, mirror))
            else:
                keys = list(zip(kind, mirror))
            seen = list(dict.fromkeys(keys))
            for key in seen:
                col = np.array([1e-3 if k == key else 0.0 for k in keys])
                if s.droppers == "dropper":
                    label = f"dropper span {key[0] + 1} position {key[1] + 1}"
                else:
                    label = f"dropper {key[0]} position {key[1] + 1}"
                if s.symmetric:
                    label += " (and mirror)"
                names.append(label)
                units.append("mm")
                lo.append(-s.dropper_mm)
                hi.append(s.dropper_mm)
                step.append(s.step_mm)
                cols.append(col)
        if s.presag:
            presags = 1e3 * lay.presags
            check_presag_bounds(self.design, s.presag_mm)
            names.append("pre-sag change")
            units.append("mm")
            lo.append(s.presag_mm[0] - float(presags.min()))
            hi.append(s.presag_mm[1] - float(presags.max()))
            step.append(s.step_mm)
            cols.append(self._presag_pattern())
        cw = mw = None
        if s.tensions:
            for label in ("CW tension change", "MW tension change"):
                names.append(label)
                units.append("%")
                lo.append(-s.tension_pct)
                hi.append(s.tension_pct)
                step.append(s.step_pct)
                cols.append(np.zeros(self.nd))
            cw, mw = len(names) - 2, len(names) - 1
        return Variables(
            names,
            units,
            np.array(lo),
            np.array(hi),
            np.array(step),
            np.stack(cols, axis=1) if cols else np.zeros((self.nd, 0)),
            cw,
            mw,
        )

    def _presag_pattern(self) -> np.ndarray:
        """Dropper-length change per mm of pre-sag [m/mm] at the nominal tensions."""
        vd = variant_data(self.design, make_variants(self.design, self.nd), 0)
        delta = 0.01
        a = design_lengths(self.mesh, self.design.catenary, vd)
        b = design_lengths(self.mesh, with_presag(self.design, delta).catenary, vd)
        return (b - a) / (1e3 * delta)

    def _draws(self) -> np.ndarray:
        """Robust draws of the dropper-length errors [m], shape (draws or 1, ndropper)."""
        r = self.spec.robust
        if r.draws == 0:
            return np.zeros((1, self.nd))
        rng = np.random.default_rng(r.seed)
        return rng.normal(0.0, 1e-3 * r.std_mm, (r.draws, self.nd))

    def overrides(self, X: np.ndarray, extra_offsets: np.ndarray | None = None, speeds=None) -> dict:
        """Batch overrides of the points X (npoint, n): for each point, each speed (default the
        file's), each draw (default the robust draws)."""
        X = np.atleast_2d(X)
        draws = self.draws if extra_offsets is None else extra_offsets
        speeds = np.asarray(self.spec.speeds if speeds is None else speeds, dtype=float)
        npt, ns, nr = len(X), len(speeds), len(draws)
        off = (X @ self.vars.P.T)[:, None, None, :] + draws[None, None, :, :]
        ov = {
            "dropper_offset": np.broadcast_to(off, (npt, ns, nr, self.nd)).reshape(-1, self.nd),
            "speed_kmh": np.broadcast_to(speeds[None, :, None], (npt, ns, nr)).reshape(-1),
        }
        c = self.design.catenary
        for i, key, t in (
            (self.vars.cw, "cw_tension", c.contact_wire.tension),
            (self.vars.mw, "mw_tension", c.messenger_wire.tension),
        ):
            if i is not None:
                ov[key] = np.broadcast_to((t * (1 + X[:, i] / 100.0))[:, None, None], (npt, ns, nr)).reshape(-1)
        return ov

    # --- statics -----------------------------------------------------------------------------
    def _variant(self, x: np.ndarray):
        ov = {k: v[:1] for k, v in self.overrides(x[None, :], np.zeros((1, self.nd))).items()}
        var = make_variants(self.design, self.nd, ov)
        return variant_data(self.design, var, 0)

    def lengths_of(self, x: np.ndarray) -> np.ndarray:
        """Unstressed dropper lengths of design point x [m], as the batch computes them: its
        tension's design lengths plus the offset of x."""
        vd = self._variant(x)
        g = make_group(self.mesh, self.design.catenary, vd, self.design.span_range()[0])
        if g.lengths is None:
            raise SolveError(f"design point {list(x)}: {g.error}")
        return g.lengths + vd.offset

    def statics(self, x: np.ndarray) -> dict:
        """Static state of design point x at rest (step 1): CW height at every dropper and its
        pre-sag target [m], dropper forces [N], lengths [m]."""
        vd = self._variant(x)
        lengths = self.lengths_of(x)
        y1, e0 = step1(self.mesh, self.design.catenary, vd, lengths)
        dp = 0.0
        if self.spec.presag:
            dp = 1e-3 * x[self.vars.names.index("pre-sag change")]
        target = with_presag(self.design, dp).catenary.layout().presag_targets()
        return {
            "height": y1[dof(self.mesh.dropper_nodes, CW)],
            "target": target,
            "force": vd.k_d * np.maximum(e0, 0.0),
            "elongation": e0,
            "lengths": lengths,
        }

    def constraints(self, x: np.ndarray) -> np.ndarray:
        """Inequality constraints c(x) >= 0 [mm, N]: the CW height within ± cw_height_mm of its
        target at every dropper, every dropper force >= min_dropper_force."""
        st = self.statics(x)
        out = []
        if self.spec.cw_height_mm is not None:
            dev = 1e3 * (st["height"] - st["target"])
            out += [self.spec.cw_height_mm - dev, self.spec.cw_height_mm + dev]
        if self.spec.min_dropper_force is not None:
            out.append(self.design.catenary.droppers.stiffness * st["elongation"] - self.spec.min_dropper_force)
        return np.concatenate(out) if out else np.zeros(0)

    # --- the transient -----------------------------------------------------------------------
    def per_variant(self, stats: dict) -> float:
        o = self.spec.objective
        if o == "sigma_over_fm":
            return stats["std_N"] / stats["mean_N"]
        if o == "sigma":
            return stats["std_N"]
        if o == "stat_min":
            return -stats["stat_min_N"]
        return -stats["min_N"]

    def packing(self, ov: dict) -> dict:
        """run_batch's packing for a batch of these overrides: packs of `lanes` even in a small
        batch (run_batch would run under 16 variants a variant a thread); mixed packs where the
        tensions differ between variants (each its own matrix group: packs of one group would be
        mostly padding), when the scheme has them (Newmark, undamped), else run_batch's choice.
        The packing changes no result (every choice does the same arithmetic per variant)."""
        nv = max(len(np.atleast_1d(v)) for v in ov.values())
        groups = any(np.unique(np.asarray(ov[k])).size > 1 for k in ("cw_tension", "mw_tension") if k in ov)
        if not groups:
            return {"lanes": self.spec.lanes} if nv > 1 else {}
        if SCHEMES[self.spec.integrator].mixes(self.design):
            return {"lanes": self.spec.lanes, "mixed": True}
        return {}

    def batch(self, design: Design, ov: dict, **options):
        """run_batch of these overrides with the file's integrator, mesh, step and packing
        (`options`: more run_batch options), counted in `runs` and `wall_s`."""
        t = time.perf_counter()
        r = run_batch(
            design,
            ov,
            integrator=self.spec.integrator,
            elements=self.spec.elements,
            dt=self.spec.dt,
            **({"masts": "analysis", "progress": self.progress or False} | self.packing(ov) | options),
        )
        self.wall_s += time.perf_counter() - t
        self.runs += r.nvariant
        return r

    def run(self, X: np.ndarray, extra_offsets=None, speeds=None, label: str = ""):
        """Run the points X in one batch, at `speeds` (default the file's) under `extra_offsets`
        (default the robust draws); returns (the weighted objective per point, None with other
        speeds; the statistics per point, speed and draw; the BatchResult)."""
        X = np.atleast_2d(X)
        ov = self.overrides(X, extra_offsets, speeds)
        speeds = self.spec.speeds if speeds is None else list(speeds)
        nv = len(ov["speed_kmh"])
        r = self.batch(self.design, ov)
        ns = len(speeds)
        nr = nv // (len(X) * ns)
        stats = []
        vals = np.full((len(X), ns, nr), np.nan)
        for v in range(nv):
            p, rest = divmod(v, ns * nr)
            s_, d_ = divmod(rest, nr)
            st = en.run_statistics(r, v) if r.ran(v) else None
            if st is None:
                raise SolveError(
                    f"{label} design point {list(X[p])} at {speeds[s_]:g} km/h did not run: "
                    f"{r.messages.get(v, 'diverged')}"
                )
            stats.append(st)
            vals[p, s_, d_] = self.per_variant(st)
        if speeds != self.spec.speeds:
            return None, stats, r
        if self.spec.robust.draws and extra_offsets is None:
            agg = (
                np.mean(vals, axis=2)
                if self.spec.robust.statistic == "mean"
                else np.quantile(vals, self.spec.robust.quantile, axis=2)
            )
        else:
            agg = vals[:, :, 0]
        w = np.asarray(self.spec.weights)
        return agg @ w / w.sum(), stats, r

    def evaluate(self, x: np.ndarray, gradient: bool = True, step_scale: float = 1.0):
        """Objective at x and (gradient) its finite-difference gradient, from one batch; returns
        (f, g or None, the statistics of x at each speed)."""
        n = self.vars.n
        h = self.vars.step * step_scale
        pts = [x]
        if gradient:
            for i in range(n):
                e = np.zeros(n)
                e[i] = h[i]
                pts += [x + e, x - e] if self.spec.gradient == "central" else [x + e]
        f, stats, _ = self.run(np.array(pts))
        g = None
        if gradient:
            if self.spec.gradient == "central":
                g = (f[1::2] - f[2::2]) / (2 * h)
            else:
                g = (f[1:] - f[0]) / h
        per = len(self.spec.speeds) * len(self.draws)
        return float(f[0]), g, stats[:per]
