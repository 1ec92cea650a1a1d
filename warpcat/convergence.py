"""Mesh-convergence and time-step studies of the reference case (README tables)."""

from __future__ import annotations

import sys

from . import en50318 as en
from .spec import Design

SIGMA_REL_TOL = 0.01
"""A mesh is converged when its sigma is within 1 % of the finest mesh's ..."""
UPLIFT_TOL_MM = 1.0
"""... its uplift within 1 mm ..."""
EXTREME_REL_TOL = 0.025
"""... and its actual maximum and minimum within 2.5 % (the extremes converge slowly, SPEC §6;
without this the two integrators' defaults disagree by 7 % on the actual minimum)."""


def mesh_study(design: Design, speeds=(250.0, 300.0), integrators=("newmark", "explicit"),
               meshes=(4, 8, 15, 30, 60), out=sys.stdout) -> dict:
    """Run every (integrator, mesh) with all speeds in one batch; print one table per
    integrator and the coarsest converged mesh. Returns {integrator: {mesh: [stats per speed]}}."""
    from .simulate import run_batch

    results: dict = {}
    for integ in integrators:
        results[integ] = {}
        for n in meshes:
            r = run_batch(design, {"speed_kmh": list(speeds)}, integrator=integ, elements=n)
            results[integ][n] = [en.run_statistics(r, v) | {"dt_s": r.dt, "wall_s": r.wall_s}
                                 for v in range(len(speeds))]
        finest = max(meshes)
        print(f"\n{integ}: reference case, elements between droppers vs the {finest}-element mesh", file=out)
        print(f"{'n':>4s} {'speed':>6s} {'dt [s]':>9s} {'Fm':>8s} {'sigma':>8s} {'dsigma%':>8s} {'max':>8s} "
              f"{'min':>8s} {'dext%':>6s} {'uplift':>8s} {'dup mm':>7s} {'wall s':>7s}", file=out)
        converged = []
        for n in meshes:
            ok = True
            for k, sp in enumerate(speeds):
                s, f = results[integ][n][k], results[integ][finest][k]
                ds = (s["std_N"] - f["std_N"]) / f["std_N"]
                du = s["uplift_mm"] - f["uplift_mm"]
                dx = max(abs(s[q] - f[q]) / abs(f[q]) for q in ("max_N", "min_N"))
                ok &= abs(ds) <= SIGMA_REL_TOL and abs(du) <= UPLIFT_TOL_MM and dx <= EXTREME_REL_TOL
                print(f"{n:4d} {sp:6.0f} {s['dt_s']:9.2e} {s['mean_N']:8.2f} {s['std_N']:8.2f} {100 * ds:8.2f} "
                      f"{s['max_N']:8.2f} {s['min_N']:8.2f} {100 * dx:6.2f} {s['uplift_mm']:8.2f} {du:7.2f} "
                      f"{s['wall_s']:7.1f}", file=out)
            if ok:
                converged.append(n)
        best = min(converged) if converged else None
        print(f"{integ}: coarsest mesh within {100 * SIGMA_REL_TOL:g} % sigma, {UPLIFT_TOL_MM:g} mm uplift and "
              f"{100 * EXTREME_REL_TOL:g} % actual max/min at every speed: {best}", file=out)
        results[integ]["default"] = best
    return results
