"""`warpcat optimise`: SciPy (SLSQP or L-BFGS-B) on the batched finite-difference gradient.

The directory keeps every evaluation as it finishes (evaluations.jsonl: the point, the
objective, its gradient, the statistics), so a killed optimisation resumes: the optimiser is
started again from the same point and, being deterministic, asks for the same points, which come
from the file at once until it reaches the first one not evaluated. iterates.jsonl holds the
accepted iterates; spec.json the file's digest (another file's directory is refused).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize
from tqdm import tqdm

from warpcat.errors import DesignError
from warpcat.optimise.problem import Problem
from warpcat.optimise.spec import OptimiseSpec

EVALUATIONS = "evaluations.jsonl"
ITERATES = "iterates.jsonl"
SPEC = "spec.json"


def _key(x) -> str:
    return json.dumps([float(v) for v in np.asarray(x, dtype=float)])


def _append(path: Path, entry: dict) -> None:
    with open(path, "a") as fh:
        fh.write(json.dumps(entry) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def read_lines(path: Path) -> list[dict]:
    """The complete lines of a JSON-lines file (a line cut short by a kill is dropped)."""
    out = []
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                break
    return out


class Optimisation:
    def __init__(self, spec: OptimiseSpec, out: Path, log=print, progress: bool = True):
        self.spec, self.out, self.log = spec, Path(out), log
        self.show = progress
        self.bar = None
        self.problem = Problem(spec, progress=self._batch_progress if progress else None)
        self.cache: dict[str, dict] = {}
        self.history: list[dict] = []
        self.new_runs = 0
        self._c: dict[str, np.ndarray] = {}

    def _batch_progress(self, share: float) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(f"batch {100 * share:.0f} %", refresh=False)

    def _open(self) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        digest = self.spec.digest()
        sp = self.out / SPEC
        if sp.exists():
            held = json.loads(sp.read_text()).get("digest")
            if held != digest:
                raise DesignError(
                    "--out",
                    str(self.out),
                    f"holds another optimisation (digest {held}, this file {digest}); use another directory",
                )
        else:
            sp.write_text(
                json.dumps({"digest": digest, "name": self.spec.name, "variables": self.problem.vars.names}, indent=1)
            )
        ev = self.out / EVALUATIONS
        kept = read_lines(ev)
        if ev.exists() and ev.read_text() != "".join(json.dumps(e) + "\n" for e in kept):
            ev.write_text("".join(json.dumps(e) + "\n" for e in kept))  # a line cut short by a kill goes
        for e in kept:
            self.cache[_key(e["x"])] = e
        if self.cache:
            self.log(f"optimise: resuming {self.out}: {len(self.cache)} evaluations on file")
        (self.out / ITERATES).write_text("")  # rewritten as the optimiser passes them again

    def evaluate(self, x) -> dict:
        k = _key(x)
        if k in self.cache:
            return self.cache[k]
        runs0, wall0 = self.problem.runs, self.problem.wall_s
        f, g, stats = self.problem.evaluate(np.asarray(x, dtype=float))
        entry = {
            "x": [float(v) for v in x],
            "f": f,
            "g": [float(v) for v in g],
            "stats": stats,
            "runs": self.problem.runs - runs0,
            "wall_s": self.problem.wall_s - wall0,
        }
        _append(self.out / EVALUATIONS, entry)
        self.cache[k] = entry
        self.new_runs += entry["runs"]
        return entry

    def run(self) -> dict:
        """Optimise; returns the summary (the optimum, the history, the cost)."""
        self._open()
        p, s = self.problem, self.spec
        x0 = np.zeros(p.vars.n)
        t0 = time.perf_counter()
        e0 = self.evaluate(x0)
        f0 = e0["f"]
        # the optimiser sees F = (J - J0) * S, S such that its first step (steepest descent, the
        # identity as the first Hessian) moves the steepest variable by `first_step` of its units
        g0 = float(np.max(np.abs(e0["g"])))
        scale = s.first_step / g0 if g0 > 0 else 1.0

        def fun(x):
            e = self.evaluate(x)
            return (e["f"] - f0) * scale, np.asarray(e["g"]) * scale

        def callback(xk, *args):
            e = self.evaluate(xk)
            it = {"iteration": len(self.history), "x": [float(v) for v in xk], "f": e["f"]}
            self.history.append(it)
            _append(self.out / ITERATES, it)
            if self.bar is not None:
                self.bar.update(1)
                self.bar.set_description(f"optimise f {e['f']:.5g}")

        self.history = [{"iteration": 0, "x": [0.0] * p.vars.n, "f": f0}]
        _append(self.out / ITERATES, self.history[0])
        bounds = list(zip(p.vars.lower, p.vars.upper))
        cons = []
        if s.method == "SLSQP" and (s.cw_height_mm is not None or s.min_dropper_force is not None):
            cons = [{"type": "ineq", "fun": self._cons, "jac": self._cons_jac}]
        c0 = self._cons(x0) if cons else None
        if c0 is not None and np.any(c0 < 0):
            self.log(
                f"optimise: the nominal design violates a constraint by {-float(np.min(c0)):.3g} "
                "(mm or N); the optimiser starts outside and moves in"
            )
        opts = {"maxiter": s.max_iterations, "ftol": s.tolerance}
        if s.method == "L-BFGS-B":
            opts["gtol"] = 1e-9
        self.bar = tqdm(total=s.max_iterations, desc="optimise", unit="it", disable=not self.show)
        try:
            res = minimize(
                fun, x0, jac=True, method=s.method, bounds=bounds, constraints=cons, callback=callback, options=opts
            )
        finally:
            self.bar.close()
            self.bar = None
        best = self.evaluate(res.x)
        return {
            "x": [float(v) for v in res.x],
            "f": best["f"],
            "f0": f0,
            "success": bool(res.success),
            "message": str(res.message),
            "iterations": int(res.nit),
            "evaluations": len(self.cache),
            "transient_runs": int(sum(e["runs"] for e in self.cache.values())),
            "wall_s_evaluations": float(sum(e["wall_s"] for e in self.cache.values())),
            "wall_s_this_session": time.perf_counter() - t0,
            "history": self.history,
            "variables": p.vars.names,
            "units": p.vars.units,
            "objective_scale": scale,
            "lower": p.vars.lower.tolist(),
            "upper": p.vars.upper.tolist(),
        }

    def _cons(self, x):
        """The constraints at x, cached (SLSQP asks for them several times at one point)."""
        k = _key(x)
        if k not in self._c:
            self._c[k] = self.problem.constraints(np.asarray(x, dtype=float))
        return self._c[k]

    def _cons_jac(self, x):
        x = np.asarray(x, dtype=float)
        c = self._cons(x)
        J = np.zeros((len(c), len(x)))
        for i in range(len(x)):
            e = np.zeros(len(x))
            e[i] = 1.0  # exact while the droppers' active set holds (linear in lengths and pre-sag)
            J[:, i] = self._cons(x + e) - c
        return J


def check_gradient(spec: OptimiseSpec, log=print, progress: bool = True) -> dict:
    """The optimiser's gradient at the nominal design against central differences at two other
    step sizes (twice and half its step), all in one batch. For a smooth objective the central
    differences at h/2, h and 2h agree to O(h²): the h/2 and h pair 4 times closer than the h and
    2h pair."""
    p = Problem(spec)
    n = p.vars.n
    x = np.zeros(n)
    h = p.vars.step
    pts = [x]
    scales = (0.5, 1.0, 2.0)
    for sc in scales:
        for i in range(n):
            e = np.zeros(n)
            e[i] = sc * h[i]
            pts += [x + e, x - e]
    if spec.gradient == "forward":
        for i in range(n):
            e = np.zeros(n)
            e[i] = h[i]
            pts.append(x + e)
    f, _, _ = p.run(np.array(pts), label="gradient check")
    out = {
        "variables": p.vars.names,
        "units": p.vars.units,
        "step": h.tolist(),
        "f0": float(f[0]),
        "objective": spec.objective,
        "speeds": spec.speeds,
        "runs": p.runs,
        "wall_s": p.wall_s,
        "gradient": spec.gradient,
    }
    k = 1
    central = {}
    for sc in scales:
        c = (f[k : k + 2 * n : 2] - f[k + 1 : k + 2 * n : 2]) / (2 * sc * h)
        central[sc] = c
        out[f"central_{sc:g}h"] = c.tolist()
        k += 2 * n
    used = central[1.0] if spec.gradient == "central" else (f[k : k + n] - f[0]) / h
    out["optimiser"] = used.tolist()
    scale = max(float(np.max(np.abs(central[1.0]))), 1e-300)
    out["max_rel_diff_half"] = float(np.max(np.abs(used - central[0.5])) / scale)
    out["max_rel_diff_double"] = float(np.max(np.abs(used - central[2.0])) / scale)
    log(
        f"gradient check: largest difference to central differences at h/2 {out['max_rel_diff_half']:.2e}, "
        f"at 2h {out['max_rel_diff_double']:.2e} (of the largest component)"
    )
    return out
