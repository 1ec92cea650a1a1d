"""What a rerun recording costs (`warpcat bench --rerun-cost`): the reference run at 250 km/h
with no recording, with the traces only, with the traces and the wire geometry (default frame
rate and window) and with the geometry of the whole line; wall time against the plain run and
the recording's size. Results file rerun-cost.json, README block rerun-cost."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from warpcat.design.presets import preset
from warpcat.dynamics.batch import run_batch
from warpcat.publish.results import fmt
from warpcat.publish.tables import markdown_table
from warpcat.viz.geometry import GeometrySettings, wire_frame
from warpcat.viz.recording import Recording

CASES = (
    ("none", False, None),
    ("traces", False, 150.0),
    ("geometry, 150 m window", True, 150.0),
    ("geometry, whole line", True, 0.0),
)
"""(name, geometry logged, window [m]; None: no recording)."""


def measure(design=None, repeats: int = 3, log=print) -> dict:
    """Best of `repeats` of each case: run_batch set-up + time loop + logging + flush [s] and the
    file size [bytes]."""
    design = design or preset("en50318-2002")
    x0, _ = design.span_range()
    ov = {"speed_kmh": [250.0]}
    run_batch(design, ov, max_steps=2)  # compile
    best: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(repeats):  # the cases in turn, so that the machine's drift hits them alike
            for name, geometry, window in CASES:
                path = Path(tmp) / f"r{rep}.rrd"
                t0 = time.perf_counter()
                rec = snaps = None
                if window is not None:
                    rec = Recording(
                        {0: "250_kmh"}, path=path, settings=GeometrySettings(window_m=window), design=design
                    )
                    snaps = rec.snapshots(x0) if geometry else None
                r = run_batch(design, ov, snapshots=snaps)
                if rec is not None:
                    rec.log_result(r)
                    rec.close()
                total = time.perf_counter() - t0
                if name not in best or total < best[name]["total_s"]:
                    best[name] = {
                        "case": name,
                        "total_s": total,
                        "loop_s": r.wall_s,
                        "prepare_s": r.prepare_s,
                        "bytes": path.stat().st_size if rec is not None else 0,
                        "frames": snaps.sink.frames_logged if snaps is not None else 0,
                    }
                log(f"rerun cost: {name}: {total:.2f} s")
    rows = [best[name] for name, _, _ in CASES]
    base = rows[0]["total_s"]
    for row in rows:
        row["overhead_pct"] = 100.0 * (row["total_s"] - base) / base
    return {
        "design": "en50318-2002",
        "speed_kmh": 250.0,
        "fps": GeometrySettings().fps,
        "vscale": wire_frame(GeometrySettings(), design.catenary.encumbrance, design.catenary.length).vscale,
        "repeats": repeats,
        "rows": rows,
    }


def render(data: dict) -> str:
    lines = [
        f"Reference run at {data['speed_kmh']:g} km/h (Newmark defaults, one variant), best of "
        f"{data['repeats']}; geometry at {data['fps']:g} frames per simulated second. Total: set-up, time loop, "
        "logging and writing the file.",
        "",
    ]
    rows = []
    for r in data["rows"]:
        over = "–" if r["case"] == "none" else f"{fmt(r['overhead_pct'], 1)} %"
        size = "–" if r["case"] == "none" else f"{r['bytes'] / 1e6:.1f}"
        rows.append([f"{r['case']}", f"{r['total_s']:.2f}", over, f"{r['frames'] or '–'}", size])
    lines.append(markdown_table(["recording", "total s", "overhead", "frames", "size MB"], rows))
    return "\n".join(lines)
