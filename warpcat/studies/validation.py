"""EN 50318:2002 Validation 1 of a design: both speeds in one batch, the results file and
its README table."""

from __future__ import annotations

from warpcat.post import en50318 as en
from warpcat.post.en50318 import SPEEDS
from warpcat.post.row import ranges, row
from warpcat.publish.results import fmt
from warpcat.publish.tables import markdown_table


def validation_data(result, source: str) -> dict:
    """The results-file content of a validation batch (one variant per speed): a row each
    (warpcat.post.row) with its ranges."""
    rows = []
    for v in range(result.nvariant):
        r = row(result, v)
        bad = None if result.bad_step is None or result.bad_step[v] < 0 else int(result.bad_step[v])
        r["ranges"] = None if r["mean_N"] is None else ranges(r, r["speed_kmh"])
        r["first_unconverged_step"] = bad
        rows.append(r)
    return {
        "format": 2,
        "design": source,
        "integrator": result.integrator,
        "dt_s": result.dt,
        "elements_between_droppers": result.mesh.elements_between_droppers,
        "ndof": result.mesh.ndof,
        "step3_wall_s": result.wall_s,
        "rows": rows,
        "paper_250": en.PAPER_250 if source == "en50318-2002" else None,
    }


def statistics_of(r: dict) -> dict | None:
    """The statistics of a validation row (format 2: in the row; format 1: under 'stats')."""
    if "stats" in r:
        return r["stats"]
    return None if r.get("mean_N") is None else {k: r[k] for k, _, _ in en.QUANTITIES}


def _table(data: dict) -> str:
    rows = {r["speed_kmh"]: r for r in data["rows"]}
    speeds = [s for s in SPEEDS if s in rows and statistics_of(rows[s]) is not None]
    paper = data.get("paper_250")
    head = ["quantity"]
    for s in speeds:
        head += [f"range {s:g}", f"warpcat {s:g}"] + (["paper 250"] if s == 250 and paper else [])
    body = []
    for key, label, unit in en.QUANTITIES:
        cells = [f"{label} [{unit}]"]
        for s in speeds:
            lo, hi, ok = rows[s]["ranges"][key]
            val = fmt(statistics_of(rows[s])[key])
            cells += [f"{fmt(lo, 0)} – {fmt(hi, 0)}" if lo != hi else fmt(lo, 0), f"{val} ✓" if ok else f"**{val} ✗**"]
            if s == 250 and paper:
                p_ok = lo - 1e-9 <= paper[key] <= hi + 1e-9
                cells.append(fmt(paper[key]) + ("" if p_ok else " ✗"))
        body.append(cells)
    lines = [markdown_table(head, body)]
    counts = [
        f"{sum(rows[s]['ranges'][k][2] for k, _, _ in en.QUANTITIES)} of {len(en.QUANTITIES)} inside at {s:g} km/h"
        for s in speeds
    ]
    flags = [
        f"variant at {r['speed_kmh']:g} km/h flagged: {r.get('message', r.get('flag'))}"
        for r in data["rows"]
        if (not r["ok"] if "ok" in r else r["status"] != "ok")  # format 1 had 'ok'
    ]
    lines += [
        "",
        f"{data['integrator']}, {data['elements_between_droppers']} elements between droppers, "
        f"dt = {data['dt_s'] * 1e3:.4g} ms: " + ", ".join(counts) + ".",
    ]
    lines += flags
    return "\n".join(lines)


def render_newmark(data: dict) -> str:
    return _table(data)


def render_explicit(data: dict) -> str:
    return _table(data)
