"""Mesh and time-step convergence of the reference case, and the discretisation uncertainty of
each integrator's default (``warpcat convergence``; README tables).

Every (integrator, mesh, step) runs both speeds in one batch. The uncertainty of a statistic
at an integrator's default is the sum of
- a mesh part: its difference to the finest mesh, and no less than the difference between
  the two finest meshes (an estimate of the finest mesh's own error), at the default step;
- a step part: Newmark, the larger of the differences default step vs half of it and half
  vs a quarter; explicit, the difference between its default safety factor and half of it,
  at the default mesh.
Explicit and Newmark converge to the same model, so on a common fine mesh their gap must lie
within the sum of their uncertainties; the study reports that gap.
"""

from __future__ import annotations

import sys

import numpy as np

from . import en50318 as en
from .errors import DesignError
from .model import DEFAULT_ELEMENTS, DEFAULT_NEWMARK_DT
from .results import fmt, renders
from .spec import Design

MESHES = (4, 8, 15, 30, 60, 120)
"""Elements between droppers of the mesh study."""
NEWMARK_DTS = (5e-4, 2.5e-4, 1.25e-4, 6.25e-5)
"""Newmark steps of the time-step study [s] (the default and two halvings among them)."""
EXPLICIT_SAFETY = (0.8, 0.4)
"""Explicit safety factors of the time-step study (the default first)."""
KEYS = ("mean_N", "std_N", "stat_max_N", "stat_min_N", "max_N", "min_N", "uplift_mm")
"""Statistics whose uncertainty is stated."""
LABELS = {"mean_N": "Fm [N]", "std_N": "σ [N]", "stat_max_N": "Fm + 3σ [N]", "stat_min_N": "Fm − 3σ [N]",
          "max_N": "actual max [N]", "min_N": "actual min [N]", "uplift_mm": "uplift [mm]"}


def _run(design: Design, speeds, integrator: str, elements: int, dt=None, safety=None, log=None) -> dict:
    """One batch with every speed; refuses a flagged variant. Returns the row of the study."""
    import copy

    from .simulate import run_batch
    d = design
    if safety is not None:
        d = copy.deepcopy(design)
        d.run.safety_factor = safety
    if log:
        log(f"{integrator}, {elements} elements, " + (f"dt {dt:.4g} s" if dt else
                                                        f"safety {d.run.safety_factor:g}"))
    r = run_batch(d, {"speed_kmh": list(speeds)}, integrator=integrator, elements=elements, dt=dt)
    r.require_ok(f"convergence study ({integrator}, {elements} elements)")
    head = r.panto[:, :, 0].astype(np.float64)
    return {"integrator": integrator, "elements": elements, "dt_s": r.dt, "safety": safety,
            "wall_s": r.wall_s, "max_iterations": [int(x) for x in r.max_iterations],
            "stats": [en.run_statistics(r, v) for v in range(len(speeds))],
            "_head": head, "_record_dt": r.record_dt}


def _check(meshes, speeds, dts) -> None:
    for n in meshes:
        if not (isinstance(n, int) and 1 <= n <= 200):
            raise DesignError("--meshes", n, "each must be an integer 1..200 (elements between droppers)")
    for s in speeds:
        if not (s > 0):
            raise DesignError("--speeds", s, "each must be > 0 km/h")
    for dt in dts:
        if not (dt > 0):
            raise DesignError("--dts", dt, "each must be > 0 s")
    if len(meshes) < 2:
        raise DesignError("--meshes", list(meshes), "needs at least two meshes")


def convergence_study(design: Design, speeds=(250.0, 300.0), meshes=MESHES, newmark_dts=NEWMARK_DTS,
                      explicit_safety=EXPLICIT_SAFETY, integrators=("newmark", "explicit"),
                      progress: bool = True) -> dict:
    """Run the mesh and time-step studies; returns the results-file content."""
    meshes, dts = sorted(meshes), sorted(newmark_dts, reverse=True)
    _check(meshes, speeds, dts)
    for integ in integrators:
        if DEFAULT_ELEMENTS[integ] not in meshes:
            raise DesignError("--meshes", meshes, f"must include the {integ} default, {DEFAULT_ELEMENTS[integ]} elements")
    if "newmark" in integrators and DEFAULT_NEWMARK_DT not in dts:
        raise DesignError("--dts", dts, f"must include the Newmark default {DEFAULT_NEWMARK_DT} s")
    count = {"k": 0}

    def log(msg):
        count["k"] += 1
        if progress:
            print(f"  convergence run {count['k']}: {msg}", file=sys.stderr, flush=True)

    default_dt = {"newmark": DEFAULT_NEWMARK_DT, "explicit": None}
    data = {"speeds": list(speeds), "defaults": {"newmark": {"elements": DEFAULT_ELEMENTS["newmark"],
                                                             "dt_s": DEFAULT_NEWMARK_DT},
                                                 "explicit": {"elements": DEFAULT_ELEMENTS["explicit"],
                                                              "safety": design.run.safety_factor}},
            "mesh": {}, "timestep": {}, "uncertainty": {}}
    for integ in integrators:
        data["mesh"][integ] = [_run(design, speeds, integ, n, dt=default_dt[integ], log=log) for n in meshes]
        n_def = DEFAULT_ELEMENTS[integ]
        by_n = {row["elements"]: row for row in data["mesh"][integ]}
        if integ == "newmark":
            steps = [by_n[n_def] if dt == DEFAULT_NEWMARK_DT else
                     _run(design, speeds, integ, n_def, dt=dt, log=log) for dt in dts]
            i_def = dts.index(DEFAULT_NEWMARK_DT)
        else:
            steps = [by_n[n_def]] + [_run(design, speeds, integ, n_def, safety=s, log=log)
                                     for s in explicit_safety[1:]]
            i_def = 0
        data["timestep"][integ] = steps
        data["uncertainty"][integ] = uncertainty(data["mesh"][integ], steps, n_def, i_def, len(speeds))
    if "newmark" in data["timestep"]:
        data["head_order"] = head_order(data["timestep"]["newmark"])
    data["gap"] = integrator_gap(data)
    for rows in list(data["mesh"].values()) + list(data["timestep"].values()):
        for row in rows:
            row.pop("_head", None)
            row.pop("_record_dt", None)
    return data


def uncertainty(mesh_rows: list[dict], step_rows: list[dict], n_default: int, i_default: int,
                nspeed: int) -> list[dict]:
    """Per speed and statistic: value at the default and its mesh, step and total uncertainty.
    step_rows run from the coarsest step to the finest, the default at index i_default; the
    step part uses the default and the (up to) two finer steps after it."""
    by_n = {r["elements"]: r for r in mesh_rows}
    ns = sorted(by_n)
    finest, second, default = by_n[ns[-1]], by_n[ns[-2]], by_n[n_default]
    finer = step_rows[i_default:i_default + 3]
    out = []
    for k in range(nspeed):
        row = {}
        for q in KEYS:
            val = default["stats"][k][q]
            u_mesh = max(abs(val - finest["stats"][k][q]), abs(second["stats"][k][q] - finest["stats"][k][q]))
            seq = [r["stats"][k][q] for r in finer]
            u_dt = max((abs(a - b) for a, b in zip(seq[:-1], seq[1:])), default=0.0)
            row[q] = {"value": val, "mesh": u_mesh, "dt": u_dt, "total": u_mesh + u_dt}
        out.append(row)
    return out


def head_order(step_rows: list[dict], t_end: float = 0.5) -> dict:
    """Observed order of the pantograph head displacement over the first t_end seconds: the
    largest difference to the finest step, for each coarser step."""
    ref = step_rows[-1]
    n = int(round(t_end / ref["_record_dt"]))
    errs = [float(np.max(np.abs(r["_head"][:, :n] - ref["_head"][:, :n]))) for r in step_rows[:-1]]
    orders = [float(np.log2(a / b)) if a > 0 and b > 0 else float("nan") for a, b in zip(errs[:-1], errs[1:])]
    return {"t_end_s": t_end, "dt_s": [r["dt_s"] for r in step_rows[:-1]], "error_m": errs, "order": orders,
            "reference_dt_s": ref["dt_s"]}


def integrator_gap(data: dict) -> list[dict]:
    """Newmark minus explicit on every mesh both ran, with the sum of their uncertainties."""
    if not {"newmark", "explicit"} <= set(data["mesh"]):
        return []
    nm = {r["elements"]: r for r in data["mesh"]["newmark"]}
    ex = {r["elements"]: r for r in data["mesh"]["explicit"]}
    out = []
    for n in sorted(set(nm) & set(ex)):
        if n < max(DEFAULT_ELEMENTS.values()):
            continue
        per = []
        for k in range(len(data["speeds"])):
            per.append({q: {"gap": nm[n]["stats"][k][q] - ex[n]["stats"][k][q],
                            "bound": data["uncertainty"]["newmark"][k][q]["total"]
                            + data["uncertainty"]["explicit"][k][q]["total"]} for q in KEYS})
        out.append({"elements": n, "speeds": per})
    return out


def _speeds(data):
    return [f"{s:g}" for s in data["speeds"]]


@renders("convergence-mesh", "convergence")
def render_mesh(data: dict) -> str:
    sp = _speeds(data)
    head = ["integrator", "n", "dt [ms]"] + [f"{LABELS[q].split(' [')[0]} {s}" for s in sp
                                             for q in ("std_N", "max_N", "min_N", "uplift_mm")] + ["wall s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for integ, rows in data["mesh"].items():
        for r in rows:
            mark = "**" if r["elements"] == data["defaults"][integ]["elements"] else ""
            cells = [f"{mark}{integ}{mark}", f"{mark}{r['elements']}{mark}", f"{r['dt_s'] * 1e3:.4g}"]
            cells += [fmt(st[q]) for st in r["stats"] for q in ("std_N", "max_N", "min_N", "uplift_mm")]
            cells.append(f"{r['wall_s']:.1f}")
            lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "σ, actual max and min [N], uplift [mm]; bold: the integrator's default mesh. Wall time of "
                  "step 3 for all speeds in one batch."]
    return "\n".join(lines)


@renders("convergence-dt", "convergence")
def render_dt(data: dict) -> str:
    sp = _speeds(data)
    head = ["integrator", "n", "dt [ms]"] + [f"{LABELS[q].split(' [')[0]} {s}" for s in sp
                                             for q in ("std_N", "min_N", "uplift_mm")] + ["iterations (max)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for integ, rows in data["timestep"].items():
        for r in rows:
            default = (r["dt_s"] == data["defaults"][integ].get("dt_s")) or \
                (integ == "explicit" and r.get("safety") in (None, data["defaults"][integ]["safety"]))
            mark = "**" if default else ""
            cells = [f"{mark}{integ}{mark}", str(r["elements"]), f"{mark}{r['dt_s'] * 1e3:.4g}{mark}"]
            cells += [fmt(st[q]) for st in r["stats"] for q in ("std_N", "min_N", "uplift_mm")]
            cells.append(", ".join(str(i) for i in r["max_iterations"]) if integ == "newmark" else "–")
            lines.append("| " + " | ".join(cells) + " |")
    ho = data.get("head_order")
    if ho:
        pairs = ", ".join(f"{o:.2f}" for o in ho["order"])
        lines += ["", f"Head displacement over the first {ho['t_end_s']:g} s against dt = "
                      f"{ho['reference_dt_s'] * 1e3:.4g} ms: largest differences "
                      + ", ".join(f"{e:.2e}" for e in ho["error_m"]) + " m at dt = "
                      + ", ".join(f"{d * 1e3:.4g}" for d in ho["dt_s"]) + f" ms; observed orders {pairs}."]
    return "\n".join(lines)


@renders("convergence-uncertainty", "convergence")
def render_uncertainty(data: dict) -> str:
    cols = [(integ, k, s) for integ in data["uncertainty"] for k, s in enumerate(_speeds(data))]
    head = ["quantity"] + [f"{integ} {s}" for integ, _, s in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for q in KEYS:
        cells = [LABELS[q]]
        for integ, k, _ in cols:
            u = data["uncertainty"][integ][k][q]
            cells.append(f"{fmt(u['value'])} ± {u['total']:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    d = data["defaults"]
    lines += ["", f"Value at each integrator's default (Newmark {d['newmark']['elements']} elements, dt "
                  f"{d['newmark']['dt_s'] * 1e3:g} ms; explicit {d['explicit']['elements']} elements, "
                  f"{d['explicit']['safety']:g} × the stable step) ± its discretisation uncertainty "
                  f"(mesh part + step part, see `warpcat/convergence.py`)."]
    return "\n".join(lines)


@renders("convergence-gap", "convergence")
def render_gap(data: dict) -> str:
    sp = _speeds(data)
    if not data["gap"]:
        return "(explicit and Newmark were not both run on a common fine mesh)"
    head = ["n"] + [f"{LABELS[q].split(' [')[0]} {s}" for s in sp for q in ("std_N", "min_N", "uplift_mm")]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in data["gap"]:
        cells = [str(g["elements"])]
        for per in g["speeds"]:
            for q in ("std_N", "min_N", "uplift_mm"):
                cells.append(f"{fmt(per[q]['gap'])} (≤ {per[q]['bound']:.2f})")
        lines.append("| " + " | ".join(cells) + " |")
    inside = all(abs(per[q]["gap"]) <= per[q]["bound"] for g in data["gap"] for per in g["speeds"] for q in KEYS)
    lines += ["", "Newmark minus explicit on a common mesh; in brackets the sum of the two defaults' "
                  "uncertainties. " + ("Every gap of every statistic lies within it." if inside else
                                       "Some gaps exceed it: " + ", ".join(
                                           f"{q} {sp[k]} at {g['elements']}" for g in data["gap"]
                                           for k, per in enumerate(g["speeds"]) for q in KEYS
                                           if abs(per[q]["gap"]) > per[q]["bound"]) + ".")]
    return "\n".join(lines)
