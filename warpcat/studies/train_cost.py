"""What a longer line and a second pantograph cost (`warpcat bench --train-cost`): Newmark
variant-steps per second of the reference line (10 spans, one pantograph), line-55m (20 spans,
one) and line-55m-double (20 spans, two), each a batch of the same speeds spread over
250-300 km/h, `steps` steps after a warm-up, best of `repeats` taken in turn. Results file
train-cost.json, docs block train-cost."""

from __future__ import annotations

import numpy as np

from warpcat.design.presets import preset
from warpcat.dynamics.batch import run_batch
from warpcat.publish.tables import markdown_table

CASES = ("en50318-2002", "line-55m", "line-55m-double", "section-55m")
BASE = "en50318-2002"
TARGET = 2.2
"""The cost per variant-step of line-55m-double may be at most this times the reference line's."""
SECTIONS_TARGET = 1.3
"""The cost per variant-step and degree of freedom of section-55m may be at most this times
line-55m's."""
WHOLE_BATCH = 8
"""Variants of the whole runs that measure section-55m through its overlap against line-55m."""


def measure(batch: int = 64, steps: int = 400, repeats: int = 3, log=print) -> dict:
    """Best variant-steps per second of each case, with its dofs, droppers and contacts."""
    speeds = list(np.linspace(250.0, 300.0, batch))
    designs = {name: preset(name) for name in CASES}
    for d in designs.values():  # compile and warm every kernel first
        run_batch(d, {"speed_kmh": speeds[:8]}, max_steps=20, masts="analysis")
    best: dict[str, dict] = {}
    for _ in range(repeats):
        for name, d in designs.items():
            r = run_batch(d, {"speed_kmh": speeds}, max_steps=steps, masts="analysis")
            rate = batch * steps / r.wall_s
            log(f"train cost: {name}: {rate:.0f} variant-steps/s")
            if name not in best or rate > best[name]["rate"]:
                best[name] = {
                    "case": name,
                    "rate": rate,
                    "ndof": int(r.mesh.ndof),
                    "droppers": int(len(r.mesh.dropper_nodes)),
                    "pantographs": int(r.npanto),
                    "stages": int(r.panto.shape[2]),
                    "packing": r.packing,
                }
    rows = [best[n] for n in CASES]
    base = best[BASE]
    for row in rows:
        row["cost_ratio"] = base["rate"] / row["rate"]
        row["dof_ratio"] = row["ndof"] / base["ndof"]
    return {
        "batch": batch,
        "steps": steps,
        "repeats": repeats,
        "target": TARGET,
        "rows": rows,
        "sections": sections_cost(designs["line-55m"], designs["section-55m"], best, log),
    }


def sections_cost(line, sections, best: dict, log=print) -> dict:
    """section-55m's cost per variant-step and dof against line-55m's: over the first steps (one
    wire in reach, from `best`) and over whole runs to where each answer is complete (section-55m's
    through its overlap, where the head meets two wires), WHOLE_BATCH speeds each."""
    speeds = list(np.linspace(250.0, 300.0, WHOLE_BATCH))
    whole = {}
    for name, d in (("line-55m", line), ("section-55m", sections)):
        r = run_batch(d, {"speed_kmh": speeds}, masts="analysis")
        whole[name] = {
            "rate": float(np.sum(r.nsteps) / r.wall_s),
            "steps": int(np.sum(r.nsteps)),
            "ndof": int(r.mesh.ndof),
        }
        log(f"train cost: {name} whole runs: {whole[name]['rate']:.0f} variant-steps/s")

    def per_dof(a: dict, b: dict) -> float:
        """b's cost per variant-step and dof over a's."""
        return (a["rate"] / b["rate"]) / (b["ndof"] / a["ndof"])

    return {
        "target": SECTIONS_TARGET,
        "whole_batch": WHOLE_BATCH,
        "first_steps": per_dof(best["line-55m"], best["section-55m"]),
        "whole": whole,
        "whole_runs": per_dof(whole["line-55m"], whole["section-55m"]),
    }


def _grouped(n: int) -> str:
    """n with thin groups of three digits: 1 234 567."""
    return f"{n:,}".replace(",", " ")


def render(data: dict) -> str:
    lines = [
        f"Newmark defaults, a batch of {data['batch']} variants at 250–300 km/h, {data['steps']} steps after a "
        f"warm-up, best of {data['repeats']} taken in turn; cost per variant-step relative to the reference "
        f"line (target for line-55m-double: at most {data['target']:g}×).",
        "",
    ]
    rows = [
        [
            f"`{r['case']}`",
            f"{r['ndof']}",
            f"{r['droppers']}",
            f"{r['pantographs']} ({r['stages']} stages)",
            f"{r['rate']:,.0f}".replace(",", " "),
            f"{r['dof_ratio']:.2f}",
            f"{r['cost_ratio']:.2f}",
        ]
        for r in data["rows"]
    ]
    lines.append(
        markdown_table(
            ["design", "dofs", "droppers", "pantographs", "variant-steps/s", "dofs ×", "cost per variant-step ×"],
            rows,
        )
    )
    sec = data.get("sections")
    if sec:
        w = sec["whole"]
        lines += [
            "",
            f"`section-55m` against `line-55m`, cost per variant-step and degree of freedom (target at most "
            f"{sec['target']:g}×): {sec['first_steps']:.2f}× over the steps above (the first section alone in "
            f"reach), {sec['whole_runs']:.2f}× over whole runs of {sec['whole_batch']} speeds to where each answer "
            f"is complete (section-55m's through the overlap; {_grouped(w['section-55m']['steps'])} against "
            f"{_grouped(w['line-55m']['steps'])} variant-steps).",
        ]
    return "\n".join(lines)
