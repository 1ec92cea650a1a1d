"""The Warp kernels against the float64 references on a preset (`warpcat refcheck`): the same
model, mesh, step and start, each pantograph's contact-force record compared over the first
`steps` steps of each integrator (Newmark at 0.25 ms, explicit at its stable step). Results
file refcheck-PRESET.json, docs block of the same
name."""

from __future__ import annotations

import time

import numpy as np

from warpcat.design.presets import preset
from warpcat.dynamics.batch import run_batch
from warpcat.dynamics.integrators import NAMES, SCHEMES
from warpcat.publish.tables import markdown_table
from warpcat.reference import REFERENCES

CHECK_DT = 2.5e-4
"""Step of the schemes whose step is chosen, not set by stability [s]."""
PRESETS = ("line-55m-double",)
"""Presets whose check the docs show."""


def check(name: str, steps: int = 16000, elements: int = 15, speed_kmh: float = 300.0, log=print) -> dict:
    """Largest difference of each pantograph's contact-force record, relative to its largest
    value, kernel against reference, for both integrators."""
    design = preset(name).validate()
    rows = []
    for integrator in NAMES:
        dt = CHECK_DT if SCHEMES[integrator].default_dt is not None else None  # else its stable step
        n_steps = steps
        t0 = time.perf_counter()
        w = run_batch(
            design, {"speed_kmh": [speed_kmh]}, integrator=integrator, elements=elements, dt=dt, max_steps=n_steps
        )
        r = REFERENCES[integrator](design, speed_kmh=speed_kmh, elements=elements, dt=dt, max_steps=n_steps)
        n = r.nrec(0)
        for q in range(w.npanto):
            a, b = w.pantograph(q).fc[0, :n], r.pantograph(q).fc[0, :n]
            diff = np.abs(a - b) / np.max(np.abs(b))
            first = max(1, int(round(1.0 / w.record_dt)))
            loss = np.flatnonzero(b <= 0.0)
            rows.append(
                {
                    "integrator": integrator,
                    "pantograph": q + 1,
                    "steps": int(n_steps),
                    "dt_s": float(w.dt),
                    "seconds_simulated": float(n_steps * w.dt),
                    "max_force_N": float(np.max(np.abs(b))),
                    "relative_difference": float(np.max(diff)),
                    "relative_difference_1s": float(np.max(diff[:first])),
                    "first_contact_loss_s": None if len(loss) == 0 else float((loss[0] + 0.5) * w.record_dt),
                    "ok": bool(w.ok(0) and r.ok(0)),
                }
            )
        log(f"refcheck {name} {integrator}: {time.perf_counter() - t0:.0f} s")
    return {"preset": name, "elements": elements, "speed_kmh": speed_kmh, "rows": rows}


def render(data: dict) -> str:
    lines = [
        f"`{data['preset']}` at {data['speed_kmh']:g} km/h, {data['elements']} elements between droppers, the "
        "kernels against the float64 references (`warpcat/reference/`) from the same static state: the largest "
        "difference of each pantograph's contact-force record relative to its largest value, over its first "
        "second and over the whole record. Once a pantograph loses contact, each loss and return amplifies the "
        "round-off by which the two differ, so the difference grows with the number of contact losses.",
        "",
    ]
    rows = [
        [
            r["integrator"],
            str(r["pantograph"]),
            f"{r['steps']} × {r['dt_s'] * 1e3:.4g} ms ({r['seconds_simulated']:.2f} s)",
            f"{r['max_force_N']:.1f}",
            "–" if r.get("first_contact_loss_s") is None else f"{r['first_contact_loss_s']:.2f} s",
            f"{r['relative_difference_1s']:.1e}",
            f"{r['relative_difference']:.1e}",
        ]
        for r in data["rows"]
    ]
    head = ["integrator", "pantograph", "steps", "largest force [N]", "first contact loss", "difference, 1 s", "whole"]
    lines.append(markdown_table(head, rows))
    return "\n".join(lines)
