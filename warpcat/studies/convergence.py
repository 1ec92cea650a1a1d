"""Mesh and time-step convergence of the reference case, and the discretisation uncertainty of
each integrator's default (``warpcat convergence``; README tables).

Every (integrator, mesh, step) runs both speeds in one batch. The uncertainty of a statistic
at an integrator's default is the sum of
- a mesh part: its difference to the finest mesh plus a bound on the finest mesh's own error,
  the difference between the two finest meshes (a bound when the error at least halves with
  each halving of the element size, i.e. first order or better), at the default step;
- a step part: Newmark, the larger of the differences default step vs half of it and half
  vs a quarter; explicit, the difference between its default safety factor and half of it,
  at the default mesh.
Explicit and Newmark converge to the same model, so the gap between their defaults must lie
within the sum of their uncertainties; the study also reports the gap on common fine meshes.
The uncertainty and the gap are derived from the stored runs (``derive``), so
``warpcat convergence --rederive FILE`` recomputes them without running anything.
"""

from __future__ import annotations

import copy
import sys

import numpy as np

from warpcat.design.spec import Design, check_elements
from warpcat.dynamics.batch import run_batch
from warpcat.dynamics.integrators import DEFAULT_ELEMENTS, NAMES, SCHEMES
from warpcat.errors import DesignError
from warpcat.post import en50318 as en
from warpcat.publish.results import fmt
from warpcat.publish.tables import markdown_table

MESHES = (4, 8, 15, 30, 60, 120)
"""Elements between droppers of the mesh study."""
NEWMARK_DTS = (5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5)
"""Newmark steps of the time-step study [s] (the default and two halvings among them)."""
EXPLICIT_SAFETY = (0.8, 0.4)
"""Explicit safety factors of the time-step study (the default first)."""
CRITERION = {"std_N": ("rel", 0.01), "uplift_mm": ("abs", 1.0), "max_N": ("rel", 0.025), "min_N": ("rel", 0.025)}
"""A mesh counts as converged when, against the finest mesh at every speed, sigma is within 1 %,
the uplift within 1 mm and the actual max and min within 2.5 % (the extremes converge slowly,
docs/model.md §6)."""
KEYS = ("mean_N", "std_N", "stat_max_N", "stat_min_N", "max_N", "min_N", "uplift_mm")
"""Statistics whose uncertainty is stated."""
LABELS = {
    "mean_N": "Fm [N]",
    "std_N": "σ [N]",
    "stat_max_N": "Fm + 3σ [N]",
    "stat_min_N": "Fm − 3σ [N]",
    "max_N": "actual max [N]",
    "min_N": "actual min [N]",
    "uplift_mm": "uplift [mm]",
}
"""Short labels of the KEYS in this study's tables and text: symbols (Fm, σ), not the standard's
wording of en50318.QUANTITIES, so kept apart from it."""


def _run(design: Design, speeds, integrator: str, elements: int, dt=None, safety=None, log=None) -> dict:
    """One batch with every speed; refuses a flagged variant. Returns the row of the study."""

    d = copy.deepcopy(design)
    if SCHEMES[integrator].default_dt is None:  # its step follows from the mesh and the safety factor
        d.run.dt = None
    if safety is not None:
        d.run.safety_factor = safety
    if log:
        log(f"{integrator}, {elements} elements, " + (f"dt {dt:.4g} s" if dt else f"safety {d.run.safety_factor:g}"))
    r = run_batch(d, {"speed_kmh": list(speeds)}, integrator=integrator, elements=elements, dt=dt)
    r.require_ok(f"convergence study ({integrator}, {elements} elements)")
    head = r.panto[:, :, 0].astype(np.float64)
    return {
        "integrator": integrator,
        "elements": elements,
        "dt_s": r.dt,
        "safety": safety,
        "wall_s": r.wall_s,
        "max_iterations": [int(x) for x in r.max_iterations],
        "stats": [en.run_statistics(r, v) for v in range(len(speeds))],
        **(
            {"second": [en.section_statistics(r, v, *d.run.second_analysis) for v in range(len(speeds))]}
            if d.run.second_analysis is not None
            else {}
        ),
        "_head": head,
        "_record_dt": r.record_dt,
    }


def _check(meshes, speeds, dts) -> None:
    for n in meshes:
        check_elements("--meshes", n)
    for s in speeds:
        if not (s > 0):
            raise DesignError("--speeds", s, "each must be > 0 km/h")
    for dt in dts:
        if not (dt > 0):
            raise DesignError("--dts", dt, "each must be > 0 s")
    if len(meshes) < 2:
        raise DesignError("--meshes", list(meshes), "needs at least two meshes")


def convergence_study(
    design: Design,
    speeds=en.SPEEDS,
    meshes=MESHES,
    newmark_dts=NEWMARK_DTS,
    explicit_safety=EXPLICIT_SAFETY,
    integrators=NAMES,
    progress: bool = True,
) -> dict:
    """Run the mesh and time-step studies; returns the results-file content."""
    meshes, dts = sorted(meshes), sorted(newmark_dts, reverse=True)
    _check(meshes, speeds, dts)
    for integ in integrators:
        if DEFAULT_ELEMENTS[integ] not in meshes:
            raise DesignError(
                "--meshes", meshes, f"must include the {integ} default, {DEFAULT_ELEMENTS[integ]} elements"
            )
    for integ in integrators:
        own = SCHEMES[integ].default_dt
        if own is not None and own not in dts:
            raise DesignError("--dts", dts, f"must include the {integ} default {own} s")
    count = {"k": 0}

    def log(msg):
        count["k"] += 1
        if progress:
            print(f"  convergence run {count['k']}: {msg}", file=sys.stderr, flush=True)

    default_dt = {name: cls.default_dt for name, cls in SCHEMES.items()}
    data = {
        "speeds": list(speeds),
        "defaults": {
            "newmark": {"elements": DEFAULT_ELEMENTS["newmark"], "dt_s": default_dt["newmark"]},
            "explicit": {"elements": DEFAULT_ELEMENTS["explicit"], "safety": design.run.safety_factor},
        },
        "mesh": {},
        "timestep": {},
        "uncertainty": {},
    }
    for integ in integrators:
        data["mesh"][integ] = [_run(design, speeds, integ, n, dt=default_dt[integ], log=log) for n in meshes]
        n_def = DEFAULT_ELEMENTS[integ]
        by_n = {row["elements"]: row for row in data["mesh"][integ]}
        if default_dt[integ] is not None:  # a chosen step: the study halves it
            steps = [
                by_n[n_def] if dt == default_dt[integ] else _run(design, speeds, integ, n_def, dt=dt, log=log)
                for dt in dts
            ]
        else:
            steps = [by_n[n_def]] + [_run(design, speeds, integ, n_def, safety=s, log=log) for s in explicit_safety[1:]]
        data["timestep"][integ] = steps
    if "newmark" in data["timestep"]:
        data["head_order"] = head_order(data["timestep"]["newmark"])
    for rows in list(data["mesh"].values()) + list(data["timestep"].values()):
        for row in rows:
            row.pop("_head", None)
            row.pop("_record_dt", None)
    return derive(data)


def derive(data: dict) -> dict:
    """`data` with the uncertainty of each default and the integrator gap computed from its runs."""
    data = dict(data)
    data["uncertainty"] = {}
    for integ, steps in data["timestep"].items():
        d = data["defaults"][integ]
        i_def = next(i for i, r in enumerate(steps) if r["dt_s"] == d["dt_s"]) if d.get("dt_s") else 0
        data["uncertainty"][integ] = uncertainty(data["mesh"][integ], steps, d["elements"], i_def, len(data["speeds"]))
        if all("second" in r for r in data["mesh"][integ] + steps):
            data.setdefault("second_uncertainty", {})[integ] = uncertainty(
                data["mesh"][integ], steps, d["elements"], i_def, len(data["speeds"]), "second"
            )
    data["gap"] = integrator_gap(data)
    return data


def uncertainty(
    mesh_rows: list[dict], step_rows: list[dict], n_default: int, i_default: int, nspeed: int, field: str = "stats"
) -> list[dict]:
    """Per speed and statistic: value at the default and its mesh, step and total uncertainty.
    step_rows run from the coarsest step to the finest, the default at index i_default; the
    step part uses the default and the (up to) two finer steps after it. `field`: "stats", the
    analysis section's statistics, or "second", the second analysis section's."""
    by_n = {r["elements"]: r for r in mesh_rows}
    ns = sorted(by_n)
    finest, second, default = by_n[ns[-1]], by_n[ns[-2]], by_n[n_default]
    finer = step_rows[i_default : i_default + 3]
    if len(finer) < 2:
        raise DesignError("--dts", [r["dt_s"] for r in step_rows], "needs a step finer than the default")
    out = []
    for k in range(nspeed):
        row = {}
        for q in KEYS:
            val = default[field][k][q]
            u_mesh = abs(val - finest[field][k][q]) + abs(second[field][k][q] - finest[field][k][q])
            seq = [r[field][k][q] for r in finer]
            u_dt = max((abs(a - b) for a, b in zip(seq[:-1], seq[1:])), default=0.0)
            row[q] = {"value": val, "mesh": u_mesh, "dt": u_dt, "total": u_mesh + u_dt}
        out.append(row)
    return out


def head_order(step_rows: list[dict], t_end: float = 0.5) -> dict:
    """Observed order of the pantograph head displacement over the first t_end seconds: the
    largest difference to the finest step, for each coarser step."""
    ref = step_rows[-1]
    if any(abs(r["_record_dt"] - ref["_record_dt"]) > 1e-12 for r in step_rows):
        raise DesignError("--dts", [r["dt_s"] for r in step_rows], "must all divide the record interval")
    n = int(round(t_end / ref["_record_dt"]))
    errs = [float(np.max(np.abs(r["_head"][:, :n] - ref["_head"][:, :n]))) for r in step_rows[:-1]]
    dts = [r["dt_s"] for r in step_rows[:-1]]
    orders = [
        float(np.log(a / b) / np.log(da / db)) if a > 0 and b > 0 else float("nan")
        for a, b, da, db in zip(errs[:-1], errs[1:], dts[:-1], dts[1:])
    ]
    return {
        "t_end_s": t_end,
        "dt_s": [r["dt_s"] for r in step_rows[:-1]],
        "error_m": errs,
        "order": orders,
        "reference_dt_s": ref["dt_s"],
    }


def integrator_gap(data: dict) -> dict:
    """Newmark minus explicit: at the two defaults, with the sum of their uncertainties as the
    bound (both estimate the same converged value), and on every mesh both ran at least as
    fine as the finer default (measured only)."""
    if not {"newmark", "explicit"} <= set(data["mesh"]):
        return {}
    nm = {r["elements"]: r for r in data["mesh"]["newmark"]}
    ex = {r["elements"]: r for r in data["mesh"]["explicit"]}
    un, ue = data["uncertainty"]["newmark"], data["uncertainty"]["explicit"]
    defaults = [
        {
            q: {"gap": un[k][q]["value"] - ue[k][q]["value"], "bound": un[k][q]["total"] + ue[k][q]["total"]}
            for q in KEYS
        }
        for k in range(len(data["speeds"]))
    ]
    common = [
        {
            "elements": n,
            "speeds": [
                {q: nm[n]["stats"][k][q] - ex[n]["stats"][k][q] for q in KEYS} for k in range(len(data["speeds"]))
            ],
        }
        for n in sorted(set(nm) & set(ex))
        if n >= max(DEFAULT_ELEMENTS.values())
    ]
    return {"defaults": defaults, "common": common}


def meets_criterion(stats: list[dict], reference: list[dict]) -> list[str]:
    """The statistics (with their speed index) of `stats` outside CRITERION against `reference`."""
    out = []
    for k, (s, r) in enumerate(zip(stats, reference)):
        for q, (kind, tol) in CRITERION.items():
            limit = tol * abs(r[q]) if kind == "rel" else tol
            if abs(s[q] - r[q]) > limit:
                out.append(f"{q} #{k}")
    return out


def _speeds(data):
    return [f"{s:g}" for s in data["speeds"]]


def render_mesh(data: dict) -> str:
    sp = _speeds(data)
    head = (
        ["integrator", "n", "dt [ms]"]
        + [f"{LABELS[q].split(' [')[0]} {s}" for s in sp for q in ("std_N", "max_N", "min_N", "uplift_mm")]
        + ["wall s"]
    )
    body = []
    for integ, rows in data["mesh"].items():
        for r in rows:
            mark = "**" if r["elements"] == data["defaults"][integ]["elements"] else ""
            cells = [f"{mark}{integ}{mark}", f"{mark}{r['elements']}{mark}", f"{r['dt_s'] * 1e3:.4g}"]
            cells += [fmt(st[q]) for st in r["stats"] for q in ("std_N", "max_N", "min_N", "uplift_mm")]
            cells.append(f"{r['wall_s']:.1f}")
            body.append(cells)
    lines = [markdown_table(head, body)]
    lines += [
        "",
        "σ, actual max and min [N], uplift [mm]; bold: the integrator's default mesh. Wall time of "
        "step 3 for all speeds in one batch.",
    ]
    for integ, rows in data["mesh"].items():
        finest = rows[-1]
        ok = [r["elements"] for r in rows[:-1] if not meets_criterion(r["stats"], finest["stats"])]
        default = next(r for r in rows if r["elements"] == data["defaults"][integ]["elements"])
        miss = meets_criterion(default["stats"], finest["stats"])
        lines += [
            "",
            f"{integ}: coarsest mesh within σ 1 %, uplift 1 mm and actual max/min 2.5 % of the "
            f"{finest['elements']}-element mesh at every speed: {min(ok) if ok else 'none'}; the default "
            f"{default['elements']} "
            + (
                "meets it."
                if not miss
                else "misses it on "
                + ", ".join(f"{LABELS[m.split()[0]]} at {_speeds(data)[int(m.split('#')[1])]} km/h" for m in miss)
                + "."
            )
            + f" The {finest['elements']}-element runs took {finest['wall_s'] / default['wall_s']:.1f}× the "
            f"default's wall time.",
        ]
    return "\n".join(lines)


def render_dt(data: dict) -> str:
    sp = _speeds(data)
    head = (
        ["integrator", "n", "dt [ms]"]
        + [f"{LABELS[q].split(' [')[0]} {s}" for s in sp for q in ("std_N", "min_N", "uplift_mm")]
        + ["iterations (max)"]
    )
    body = []
    for integ, rows in data["timestep"].items():
        for r in rows:
            default = (r["dt_s"] == data["defaults"][integ].get("dt_s")) or (
                "safety" in data["defaults"][integ] and r.get("safety") in (None, data["defaults"][integ]["safety"])
            )
            mark = "**" if default else ""
            cells = [f"{mark}{integ}{mark}", str(r["elements"]), f"{mark}{r['dt_s'] * 1e3:.4g}{mark}"]
            cells += [fmt(st[q]) for st in r["stats"] for q in ("std_N", "min_N", "uplift_mm")]
            cells.append(", ".join(str(i) for i in r["max_iterations"]) if any(r["max_iterations"]) else "–")
            body.append(cells)
    lines = [markdown_table(head, body)]
    for integ, rows in data["timestep"].items():
        for a, b in zip(rows[:-1], rows[1:]):
            worst = max(
                (
                    (abs(b["stats"][k][q] - a["stats"][k][q]), q, k)
                    for k in range(len(sp))
                    for q in ("std_N", "max_N", "min_N")
                ),
                key=lambda t: t[0],
            )
            lines.append(
                ("" if a is not rows[0] else "\n") + f"{integ} {a['dt_s'] * 1e3:.4g} → {b['dt_s'] * 1e3:.4g} ms: "
                f"largest change {worst[0]:.2f} N ({LABELS[worst[1]].split(' [')[0]}, {sp[worst[2]]} km/h).  "
            )
    ho = data.get("head_order")
    if ho:
        pairs = ", ".join(f"{o:.2f}" for o in ho["order"])
        lines += [
            "",
            f"Head displacement over the first {ho['t_end_s']:g} s against dt = "
            f"{ho['reference_dt_s'] * 1e3:.4g} ms: largest differences "
            + ", ".join(f"{e:.2e}" for e in ho["error_m"])
            + " m at dt = "
            + ", ".join(f"{d * 1e3:.4g}" for d in ho["dt_s"])
            + f" ms; observed orders {pairs}.",
        ]
    return "\n".join(lines)


def render_uncertainty(data: dict) -> str:
    cols = [(integ, k, s) for integ in data["uncertainty"] for k, s in enumerate(_speeds(data))]
    head = ["quantity"] + [f"{integ} {s}" for integ, _, s in cols]
    rows = []
    for q in KEYS:
        cells = [LABELS[q]]
        for integ, k, _ in cols:
            u = data["uncertainty"][integ][k][q]
            cells.append(f"{fmt(u['value'])} ± {u['total']:.2f}")
        rows.append(cells)
    lines = [markdown_table(head, rows)]
    d = data["defaults"]
    sp = _speeds(data)
    if "300" in sp:
        k = sp.index("300")
        bands = []
        for integ in data["uncertainty"]:
            u = data["uncertainty"][integ][k]["min_N"]
            bands.append(
                f"{integ} {fmt(u['value'])} ± {u['total']:.2f} N (mesh {u['mesh']:.2f}, step "
                f"{u['dt']:.2f}), between {fmt(u['value'] - u['total'])} and {fmt(u['value'] + u['total'])} N"
            )
        lines += ["", "Actual minimum at 300 km/h: " + "; ".join(bands) + "."]
    lines += [
        "",
        f"Value at each integrator's default (Newmark {d['newmark']['elements']} elements, dt "
        f"{d['newmark']['dt_s'] * 1e3:g} ms; explicit {d['explicit']['elements']} elements, "
        f"{d['explicit']['safety']:g} × the stable step) ± its discretisation uncertainty "
        f"(mesh part + step part, see `warpcat/studies/convergence.py`).",
    ]
    return "\n".join(lines)


def render_gap(data: dict) -> str:
    sp = _speeds(data)
    g = data["gap"]
    if not g:
        return "(explicit and Newmark were not both run)"
    shown = ("std_N", "max_N", "min_N", "uplift_mm")
    head = ["meshes"] + [f"{LABELS[q].split(' [')[0]} {s}" for s in sp for q in shown]
    d = data["defaults"]
    cells = [f"defaults ({d['newmark']['elements']} / {d['explicit']['elements']})"]
    cells += [f"{fmt(per[q]['gap'])} (≤ {per[q]['bound']:.2f})" for per in g["defaults"] for q in shown]
    rows = [cells] + [
        [f"both {row['elements']}"] + [fmt(per[q]) for per in row["speeds"] for q in shown] for row in g["common"]
    ]
    lines = [markdown_table(head, rows)]
    out = [
        f"{LABELS[q]} at {sp[k]} km/h"
        for k, per in enumerate(g["defaults"])
        for q in KEYS
        if abs(per[q]["gap"]) > per[q]["bound"]
    ]
    lines += [
        "",
        "Newmark minus explicit [N, mm]. At the defaults, in brackets, the sum of the two "
        "uncertainties: both estimate the same converged value, so the gap must lie within it. "
        + ("It does for every statistic at both speeds." if not out else "It does not for: " + ", ".join(out) + ".")
        + " On the common meshes both integrators use their default steps.",
    ]
    return "\n".join(lines)


SECOND_LINE = "line-55m"
SECTIONS_LINE = "section-55m"
"""The line of two tension sections whose convergence covers its second analysis section, the
overlap (render_second)."""


def render_second(data: dict) -> str:
    """The second analysis section's σ, actual max and min [N] on every mesh and step of the
    study (the overlap of section-55m), beside the first section's σ and extremes."""
    sp = _speeds(data)
    qs = ("std_N", "max_N", "min_N")
    head = ["integrator", "n", "dt [ms]"]
    head += [f"{LABELS[q].split(' [')[0]} {s} (overlap)" for s in sp for q in qs]
    head += [f"{LABELS[q].split(' [')[0]} {s} (plain spans)" for s in sp for q in qs]
    body, seen = [], set()
    for part in ("mesh", "timestep"):
        for integ, rows in data[part].items():
            for r in rows:
                key = (integ, r["elements"], r["dt_s"])
                if key in seen or "second" not in r:
                    continue
                seen.add(key)
                cells = [integ, str(r["elements"]), f"{r['dt_s'] * 1e3:.4g}"]
                cells += [fmt(st[q]) for st in r["second"] for q in qs]
                cells += [fmt(st[q]) for st in r["stats"] for q in qs]
                body.append(cells)
    return "\n".join(
        [
            markdown_table(head, body),
            "",
            "σ, actual max and min [N] of the filtered contact force over the overlap (the design's "
            "run.second_analysis) and over the plain spans (its analysis section), on every mesh and step of "
            "the study.",
        ]
    )


"""The second reference line's study (`warpcat convergence --preset line-55m`, results file
convergence-line-55m, docs/line-55m.md; its blocks LINE-convergence-mesh, -dt and
-uncertainty)."""
