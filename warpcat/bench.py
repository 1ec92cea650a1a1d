"""``warpcat bench``: throughput of the Warp drivers by batch size, next to the SciPy reference.

Each measurement runs `steps` time steps of the reference case (speeds spread over the
batch) after a warm-up that compiles the kernels; rates are ratios within one run, so a
noisy machine shifts all of them together.
"""

from __future__ import annotations

import sys

import numpy as np

from .presets import preset
from .results import renders

MEMORY_BATCH = 1024
"""Batch size whose device memory the benchmark states."""


def bench(design=None, batches: list[int] | None = None, steps: int = 200, device: str = "cpu",
          reference: bool = True, out=sys.stdout) -> dict:
    """Print the table and return the results-file content (one row per integrator and batch)."""
    from .errors import DesignError
    from .reference import reference_run
    from .simulate import get_device, run_batch

    if not (isinstance(steps, int) and steps >= 1):
        raise DesignError("--steps", steps, "must be an integer >= 1")
    for nv in batches or []:
        if not (isinstance(nv, int) and nv >= 1):
            raise DesignError("--batches", nv, "each must be an integer >= 1")
    dev = get_device(device)
    if batches is None:
        batches = [1, 16, 256] + ([1024] if dev.is_cuda else [])
    design = design or preset("en50318-2002")
    rows = []
    base = None
    if reference:
        r = reference_run(design, max_steps=steps)
        base = steps / r.wall_s
        rows.append({"integrator": "scipy-reference (newmark)", "batch": 1, "dt_s": r.dt,
                     "elements": r.mesh.elements_between_droppers, "variant_steps_per_s": base,
                     "sim_s_per_wall_s": base * r.dt, "memory_MiB": float("nan")})
    for integ in ("newmark", "explicit"):
        run_batch(design, integrator=integ, max_steps=2, device=device)  # compile / load kernels
        for nv in batches:
            speeds = list(np.linspace(200.0, 300.0, nv)) if nv > 1 else [250.0]
            r = run_batch(design, {"speed_kmh": speeds}, integrator=integ, max_steps=steps, device=device)
            rate = nv * steps / r.wall_s
            rows.append({"integrator": integ, "batch": nv, "dt_s": r.dt,
                         "elements": r.mesh.elements_between_droppers, "variant_steps_per_s": rate,
                         "sim_s_per_wall_s": rate * r.dt, "memory_MiB": r.device_bytes / 2**20})
    memory = {}
    for integ in ("newmark", "explicit"):
        r = run_batch(design, {"speed_kmh": [250.0] * MEMORY_BATCH}, integrator=integ, max_steps=1, device=device)
        memory[integ] = r.device_bytes / 2**30
    for row in rows:
        row["vs_scipy"] = row["variant_steps_per_s"] * row["dt_s"] / (base * rows[0]["dt_s"]) if base else None
    data = {"device": f"{dev.alias} ({dev.name})", "steps": steps, "rows": rows,
            "memory_GiB": {"batch": MEMORY_BATCH, **memory}}
    print(render(data), file=out)
    return data


@renders("bench", "bench")
def render(data: dict) -> str:
    head = ["integrator", "batch", "elements", "dt [s]", "variant-steps/s", "sim s / wall s", "vs scipy",
            "memory MiB"]
    lines = [f"`warpcat bench` on {data['device']}, {data['steps']} steps per measurement:", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in data["rows"]:
        ratio = "–" if r.get("vs_scipy") is None else f"{r['vs_scipy']:.1f}"
        mem = "–" if r["memory_MiB"] != r["memory_MiB"] else f"{r['memory_MiB']:.1f}"
        lines.append(f"| {r['integrator']} | {r['batch']} | {r['elements']} | {r['dt_s']:.2e} | "
                     f"{r['variant_steps_per_s']:.0f} | {r['sim_s_per_wall_s']:.3f} | {ratio} | {mem} |")
    m = data["memory_GiB"]
    lines += ["", "vs scipy: simulated seconds per wall second relative to the SciPy reference (each "
                  "integrator on its own default mesh and step). Device memory of "
                  f"{m['batch']} variants of the reference run at 250 km/h: Newmark {m['newmark']:.2f} GiB, "
                  f"explicit {m['explicit']:.2f} GiB (the host copies made while setting up come on top)."]
    return "\n".join(lines)
