"""Acceptance of a line's current collection (``warpcat assess``, docs/acceptance.md).

The line runs at its line speed (and at the other speeds the criteria table names, as fractions
of it) with one pantograph, and with two at each spacing, all speeds of a case in one batch.
Each pantograph's statistics are checked against the criteria table resolved for the supply
system, the line speed and the case: criterion, limit, value, margin, pass or fail; over the
analysis section, and over the design's second analysis section (run.second_analysis, e.g. an
overlap) by the same criteria where it has one: the line passes only where both do.

By default every raised pantograph's mean force follows the system's mean-force curve of the
table (its uplift F0 + c v^2 set so that its static contact force on the line is on the curve,
follow_curve; ENE TSI 4.2.12 (2) asks for the upper limit of Fm); `uplift="design"` keeps the
design's own pantographs."""

from __future__ import annotations

import copy
import math

import numpy as np

from warpcat.design.spec import Design
from warpcat.design.variants import make_variants
from warpcat.dynamics.batch import run_batch
from warpcat.dynamics.integrators import scheme
from warpcat.dynamics.prepare import prepare
from warpcat.errors import DesignError
from warpcat.post import en50318 as en
from warpcat.post import spread
from warpcat.post.criteria import CriteriaTable
from warpcat.post.statistics import STATISTICS, sigma_over_fm
from warpcat.publish.tables import markdown_table
from warpcat.statics.own_droppers import with_own_droppers

SHIPPED = ("line-55m-ac-320", "en50318-2002-ac-250", "section-55m-ac-300")
"""The assessments docs/acceptance.md shows (results/assess-NAME.json, block assess-NAME):
`warpcat assess --preset line-55m --line-speed 320 --results results`, the reference line's
at 250 km/h and section-55m's (two sections and an overlap) at 300 km/h."""

UPLIFTS = ("curve", "design")
"""How the pantographs push: the system's mean-force curve, or the design's own uplift."""


def cases(design: Design, spacings: list[float]) -> list[tuple[str, Design]]:
    """(name, design) of each case: the design's first pantograph alone, then two of it at each
    spacing [m] (the second a copy of the first, `spacing` behind it)."""
    first = design.train[0]
    single = copy.deepcopy(design)
    single.pantograph, single.pantographs = copy.deepcopy(first), None
    out = [("one pantograph", single)]
    for s in spacings:
        d = copy.deepcopy(design)
        second = copy.deepcopy(first)
        second.offset = float(s)
        d.pantograph, d.pantographs = None, [copy.deepcopy(first), second]
        out.append((f"two pantographs {s:g} m apart", d))
    return out


def follow_curve(design: Design, table: CriteriaTable, system: str, device: str = "cpu") -> list[tuple[float, float]]:
    """Set every raised pantograph's uplift F0 + c v^2 so that its static contact force on this
    line follows the system's mean-force curve f0 + c v^2: the statics are affine in the uplift
    (Fc = a F + b, the roof spring taking b and a share 1 - a), so two static solves give a and b
    and F0 = (f0 - b) / a, c' = c / a. Returns (a, b) of each pantograph."""
    sysm = table.systems.get(system)
    if sysm is None or sysm.mean_force is None:
        raise DesignError("--system", system, f"the criteria table {table.path} gives no mean-force curve for it")
    raised = [p.uplift_force > 0.0 for p in design.train]
    nd = design.catenary.line().n_droppers
    trial = np.array([[100.0 if up else 0.0 for up in raised], [200.0 if up else 0.0 for up in raised]])
    elements = design.run.elements_between_droppers or scheme(design.run.integrator).default_elements
    own = with_own_droppers(design)  # a copy where it fills in the droppers: the uplifts are set on `design`
    prep = prepare(own, make_variants(own, nd, {"uplift_force": trial}), design.run.integrator, elements, device)
    if any(s is None for s in prep.states):
        raise DesignError("--uplift", "curve", f"the statics failed: {prep.errors}")
    f1, f2 = (np.asarray(prep.states[v].contact_force, dtype=float) for v in (0, 1))
    fits = []
    for q, p in enumerate(design.train):
        if not raised[q]:
            fits.append((0.0, 0.0))
            continue
        a = (f2[q] - f1[q]) / 100.0
        b = f1[q] - a * 100.0
        p.uplift_force = (sysm.mean_force.f0 - b) / a
        p.uplift_speed_coefficient = sysm.mean_force.c / a
        fits.append((float(a), float(b)))
    return fits


def assess(
    design: Design,
    table: CriteriaTable,
    system: str,
    line_speed: float,
    spacings: list[float] | None = None,
    *,
    uplift: str = "curve",
    repeats: int = spread.REPEATS,
    always_repeat: bool = False,
    source: str = "",
    device: str = "cpu",
    progress: bool = False,
) -> dict:
    """Run every case and check it; the data of `assess --json` (and of its results file).

    Where a pantograph loses contact at the line speed (or everywhere, `always_repeat`), the
    case is repeated `repeats` times under imperceptible perturbations (warpcat.post.spread)
    and each statistic one run does not decide is marked."""
    if system not in table.systems:
        raise DesignError("--system", system, f"the criteria table {table.path} names {sorted(table.systems)}")
    if not (line_speed > 0 and math.isfinite(line_speed)):
        raise DesignError("--line-speed", line_speed, "must be a finite number > 0 km/h")
    if spacings is None:
        s = table.spacing(line_speed, system)
        spacings = [] if s is None else [s]
    speeds = [round(f * line_speed, 9) for f in table.speeds]
    out_cases = []
    for name, d in cases(design, spacings):
        d.run.speed_kmh = line_speed
        d.validate()
        fits = follow_curve(d, table, system, device) if uplift == "curve" else None
        kind = "single" if len(d.train) == 1 else "multiple"
        result = run_batch(d, {"speed_kmh": speeds}, device=device, progress=progress)
        runs = [_run_entry(result, v, s, table, system, line_speed, kind, d) for v, s in enumerate(speeds)]
        entry = {"case": name, "kind": kind, "offsets_m": [p.offset for p in d.train], "runs": runs}
        if fits:
            entry["static_fit"] = [{"a": a, "b_N": b} for a, b in fits]
        lost = any(
            part["statistics"]["contact_loss_pct"] > 0
            for r in runs
            if r["speed_kmh"] == line_speed
            for p in r["pantographs"]
            for part in _parts(p)
        )
        if repeats > 1 and (lost or always_repeat):
            entry["repeats"] = _repeats(d, line_speed, repeats, source, device, progress)
            _mark_undecided(runs, line_speed, entry["repeats"])
        out_cases.append(entry)
    failed = [c["case"] for c in out_cases if any(not _passed(r) for r in c["runs"])]
    return {
        "design": source,
        "system": system,
        "system_name": table.systems[system].name,
        "line_speed_kmh": line_speed,
        "speeds_kmh": speeds,
        "spacings_m": list(spacings),
        "uplift": uplift,
        "criteria_file": table.path,
        "criteria_title": table.title,
        "spacing_source": table.spacing_source,
        "measurement_only": [
            {"id": r.id, "label": r.label, "limit": lim, "clause": r.clause}
            for r, lim in table.measurement_rules(system, line_speed)
        ],
        "table": table_rows(table),
        "cases": out_cases,
        "passed": not failed,
        "failed_cases": failed,
    }


def _parts(p: dict) -> list[dict]:
    """A pantograph's entry of a run, then its second analysis section's where it has one: each
    with its statistics and criteria rows."""
    return [p] + ([p["second"]] if "second" in p else [])


def _repeats(design, line_speed, repeats, source, device, progress) -> dict:
    """The case repeated under perturbations of its speed: each pantograph's spread table, and
    its second analysis section's where the design has one."""
    result = run_batch(design, {"speed_kmh": spread.speeds(line_speed, repeats)}, device=device, progress=progress)
    tol = spread.uncertainty(source, result.integrator, line_speed)
    second = design.run.second_analysis
    tol2 = spread.uncertainty(source, result.integrator, line_speed, second=True) if second else None
    out = {
        "repeats": repeats,
        "perturbation": spread.PERTURBATION,
        "uncertainty_from": tol and tol[1],
        "pantographs": [],
    }
    if second:
        out["second_uncertainty_from"] = tol2 and tol2[1]
    for q in range(result.npanto):
        t = spread.spread(spread.repeat_statistics(result, q), tol and tol[0])
        entry = {"pantograph": q + 1, "spread": t, "undecided": spread.undecided(t)}
        if second:
            t2 = spread.spread(spread.repeat_statistics(result, q, second), tol2 and tol2[0])
            entry["second"] = {"spread": t2, "undecided": spread.undecided(t2)}
        out["pantographs"].append(entry)
    return out


def _mark_undecided(runs: list[dict], line_speed: float, rep: dict) -> None:
    """Mark each criterion row of the line-speed run whose statistic one run does not decide."""
    for r in runs:
        if r["speed_kmh"] != line_speed:
            continue
        for p, s in zip(r["pantographs"], rep["pantographs"]):
            for part, sp in zip(_parts(p), _parts(s)):
                for row in part["criteria"]:
                    row["decided"] = row["statistic"] not in sp["undecided"]


def _limit_words(rule, table: CriteriaTable) -> str:
    if isinstance(rule.limit, float):
        return f"{rule.op} {rule.limit:g}"
    if rule.limit == "mean_force":
        curves = [
            f"{k}: {s.mean_force.f0:g} + {s.mean_force.c:g} v² N up to {s.mean_force.speed_max_kmh:g} km/h"
            for k, s in table.systems.items()
            if s.mean_force is not None
        ]
        return f"{rule.op} the system's curve ({'; '.join(curves)})"
    if rule.limit == "design":
        return f"{rule.op} {rule.factor:g} × {rule.design_field}"
    bands = [
        f"{b.value:g} {'above' if b.above else 'from'} {b.speed_kmh:g} km/h"
        + (f" ({', '.join(b.systems)})" if b.systems else "")
        for b in rule.limit
    ]
    return f"{rule.op} by speed: " + "; ".join(bands)


def table_rows(table: CriteriaTable) -> list[dict]:
    """Every criterion of the table in words (docs/acceptance.md)."""
    out = []
    for r in table.rules:
        unit = STATISTICS[r.statistic].unit if r.statistic in STATISTICS else "%"
        out.append(
            {
                "id": r.id,
                "label": r.label,
                "statistic": r.statistic,
                "limit": _limit_words(r, table),
                "unit": unit,
                "systems": list(r.systems) if r.systems else list(table.systems),
                "cases": list(r.cases),
                "method": r.method,
                "clause": r.clause,
                "source": r.source,
                "assumed": r.assumed,
                "binding": r.binding,
            }
        )
    spacing = "; ".join(
        f"{b.value:g} m {'above' if b.above else 'from'} {b.speed_kmh:g} km/h" for b in table.spacing_bands
    )
    out.append(
        {
            "id": "spacing",
            "label": "spacing of two pantographs the OCL is designed for",
            "statistic": "",
            "limit": spacing,
            "unit": "m",
            "systems": list(table.systems),
            "cases": ["multiple"],
            "method": "simulation",
            "clause": "ENE TSI 1301/2014 4.2.13",
            "source": table.spacing_source,
            "assumed": table.spacing_assumed,
            "binding": True,
        }
    )
    return out


def render_table(data: dict) -> str:
    """The criteria of an assessment's table: criterion, limit, unit, systems, cases, method,
    clause, source."""
    rows = [
        [
            r["label"] + (" (informative)" if not r["binding"] else ""),
            r["limit"],
            r["unit"] or "–",
            ", ".join(r["systems"]),
            ", ".join(r["cases"]),
            r["method"],
            r["clause"],
            "**assumed**: " + r["source"].removeprefix("assumed: ") if r["assumed"] else r["source"],
        ]
        for r in data["table"]
    ]
    return (
        markdown_table(["criterion", "limit", "unit", "systems", "cases", "assessed by", "clause", "source"], rows)
        + "\n"
    )


def _passed(run: dict) -> bool:
    """A run passes when it ran and no binding criterion failed for any pantograph."""
    return run["ran"] and not any(
        row["pass"] is False and row["binding"]
        for p in run["pantographs"]
        for part in _parts(p)
        for row in part["criteria"]
    )


def _run_entry(result, v, speed, table, system, line_speed, kind, design) -> dict:
    entry = {"speed_kmh": speed, "ran": bool(result.ran(v)), "message": result.messages.get(v, "")}
    entry["pantographs"] = []
    if not entry["ran"]:
        return entry
    # the criteria are taken at the line speed; a run at another speed is checked against them too
    resolved = table.resolve(system, line_speed, kind, design)
    second = design.run.second_analysis
    for q in range(result.npanto):
        r = result if result.npanto == 1 else result.pantograph(q)
        stats = en.run_statistics(r, v)
        stats["sigma_over_fm"] = sigma_over_fm(stats)
        p = {
            "pantograph": q + 1,
            "offset_m": float(design.train[q].offset),
            "uplift_N": float(design.train[q].uplift_at(speed)),
            "static_contact_force_N": float(r.static_contact_force[v]),
            "statistics": stats,
            "criteria": _criteria_rows(resolved, stats),
        }
        if second:  # e.g. an overlap: judged by the same criteria
            s2 = en.section_statistics(r, v, *second)
            s2["sigma_over_fm"] = sigma_over_fm(s2)
            p["second"] = {"range_m": list(second), "statistics": s2, "criteria": _criteria_rows(resolved, s2)}
        entry["pantographs"].append(p)
    return entry


def _criteria_rows(resolved, stats: dict) -> list[dict]:
    """Each resolved criterion checked on `stats`: value, limit, margin, pass."""
    rows = []
    for res in resolved:
        value = stats.get(res.rule.statistic)
        c = res.criterion
        rows.append(
            {
                "id": res.rule.id,
                "criterion": res.rule.label,
                "statistic": res.rule.statistic,
                "value": value,
                "limit": None if c is None else c.limit,
                "op": res.rule.op,
                "margin": None if c is None or value is None else c.margin(value),
                "pass": None if c is None or value is None else bool(c.passes(value)),
                "binding": res.rule.binding,
                "assumed": res.rule.assumed,
                "clause": res.rule.clause,
                "note": res.note,
            }
        )
    return rows


def _value(key: str, x) -> str:
    if x is None:
        return "–"
    s = STATISTICS.get(key)
    return f"{x:.{s.digits if s else 2}f}"


VERDICT = {True: "pass", False: "**fail**", None: "not assessed"}


def _criteria_table(parts: list[dict]) -> tuple[str, list[str]]:
    """The criteria table of one run over one section, a column group per pantograph (`parts`:
    each pantograph's entry for that section), and its notes."""
    cols = ["criterion", "limit"]
    for q, _ in enumerate(parts):
        tag = f"P{q + 1}" if len(parts) > 1 else ""
        cols += [f"{tag} value".strip(), f"{tag} margin".strip(), f"{tag} verdict".strip()]
    rows, notes = [], []
    for i, first in enumerate(parts[0]["criteria"]):
        key = first["statistic"]
        unit = STATISTICS[key].unit
        lim = "–" if first["limit"] is None else f"{first['op']} {_value(key, first['limit'])} {unit}".rstrip()
        mark = " (assumed)" if first["assumed"] else ""
        mark += "" if first["binding"] else " (informative)"
        row = [first["criterion"] + mark, lim]
        for p in parts:
            c = p["criteria"][i]
            margin = "–" if c["margin"] is None else _value(key, abs(c["margin"]) if c["margin"] == 0 else c["margin"])
            verdict = VERDICT[c["pass"]] + (" (not decided by one run)" if c.get("decided") is False else "")
            row += [_value(key, c["value"]), margin, verdict]
        rows.append(row)
        if first["note"] and first["note"] not in notes:
            notes.append(f"{first['criterion']}: not assessed, {first['note']}")
    return markdown_table(cols, rows), notes


def render_case(case: dict) -> str:
    """One table per case: criterion, limit, value, margin and verdict, a column group per
    pantograph; a second table over the design's second analysis section where it has one."""
    lines = []
    for run in case["runs"]:
        head = f"**{case['case']}, {run['speed_kmh']:g} km/h**"
        if not run["ran"]:
            lines += [head, "", f"did not run: {run['message']}", ""]
            continue
        pans = run["pantographs"]
        static = ", ".join(f"{p['static_contact_force_N']:.1f} N" for p in pans)
        verdict = "passes" if _passed(run) else "**fails**"
        lines += [head + f" (static contact force {static}): {verdict}", ""]
        second = [p["second"] for p in pans if "second" in p]
        if second:
            lines += ["over the analysis section:", ""]
        text, notes = _criteria_table(pans)
        lines += [text, ""] + [f"- {n}" for n in notes] + ([""] if notes else [])
        if second:
            a, b = second[0]["range_m"]
            text, notes = _criteria_table(second)
            lines += [f"over the second analysis section, {a:g} – {b:g} m:", "", text, ""]
            lines += [f"- {n}" for n in notes] + ([""] if notes else [])
    rep = case.get("repeats")
    if rep:
        lines.append(
            f"*{case['case']}: {rep['repeats']} runs, the speed off by k × {rep['perturbation']:g} relative "
            "(k = 0 … {0}); a pantograph lost contact, so one run's extremes are one draw of a distribution.*".format(
                rep["repeats"] - 1
            )
        )
        lines.append("")
        for p in rep["pantographs"]:
            lines += [f"P{p['pantograph']}:", "", spread.render(p["spread"], rep["uncertainty_from"])]
            if "second" in p:
                lines += [
                    f"P{p['pantograph']}, over the second analysis section:",
                    "",
                    spread.render(p["second"]["spread"], rep["second_uncertainty_from"]),
                ]
    return "\n".join(lines)


def render(data: dict) -> str:
    """The verdict of one assessment: its conditions, a table per case, and the criteria that
    need a measurement."""
    force = (
        "each pantograph's mean force on the system's curve"
        if data["uplift"] == "curve"
        else "the design's own pantographs"
    )
    out = [
        f"`{data['design']}` on {data['system_name']} at a line speed of {data['line_speed_kmh']:g} km/h "
        f"({force}; criteria: {data['criteria_title']}, `{data['criteria_file'].rsplit('/', 1)[-1]}`).",
        "",
    ]
    for c in data["cases"]:
        out.append(render_case(c))
    if data["measurement_only"]:
        out.append(
            "Checked by measurement only, not by this simulation: "
            + "; ".join(f"{m['label']} (limit {m['limit']:g}, {m['clause']})" for m in data["measurement_only"])
            + "."
        )
        out.append("")
    verdict = (
        "every binding criterion that could be assessed passes"
        if data["passed"]
        else "a binding criterion fails in: " + ", ".join(data["failed_cases"])
    )
    out.append(f"Verdict: {verdict}.")
    return "\n".join(out) + "\n"
