"""``warpcat bench``: throughput of the Warp drivers by batch size, next to the SciPy reference.

Each measurement runs `steps` time steps of the reference case (speeds spread over the
batch) after a warm-up that compiles the kernels; rates are ratios within one run, so a
noisy machine shifts all of them together.
"""

from __future__ import annotations

import sys

import numpy as np

from .presets import preset


def bench(design=None, batches: list[int] | None = None, steps: int = 200, device: str = "cpu",
          reference: bool = True, out=sys.stdout) -> list[dict]:
    """Print and return one row per (integrator, batch size)."""
    from .reference import reference_run
    from .simulate import get_device, run_batch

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
    print(f"warpcat bench on {dev.alias} ({dev.name}), {steps} steps per measurement", file=out)
    head = (f"{'integrator':27s} {'batch':>6s} {'elements':>8s} {'dt [s]':>9s} {'variant-steps/s':>16s} "
            f"{'sim s / wall s':>15s} {'vs scipy':>9s} {'memory MiB':>11s}")
    print(head, file=out)
    print("-" * len(head), file=out)
    for row in rows:
        ratio = row["variant_steps_per_s"] * row["dt_s"] / (base * rows[0]["dt_s"]) if base else float("nan")
        print(f"{row['integrator']:27s} {row['batch']:6d} {row['elements']:8d} {row['dt_s']:9.2e} "
              f"{row['variant_steps_per_s']:16.1f} {row['sim_s_per_wall_s']:15.4f} {ratio:9.1f} "
              f"{row['memory_MiB']:11.1f}", file=out)
    print("vs scipy: simulated seconds per wall second relative to the SciPy reference "
          "(each integrator on its own default mesh and step)", file=out)
    return rows
