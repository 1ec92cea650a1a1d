"""Logging of recorded traces to a rerun recording (.rrd). rerun is imported lazily."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .en50318 import lowpass


def log_batch(result, path: str | Path, labels: list[str] | None = None,
              tables: list[str] | None = None) -> Path:
    """Write every variant's contact force (raw and filtered), pantograph stage positions and
    mast uplift to `path`, on two timelines: time [s] and pantograph position [mm]."""
    import rerun as rr

    path = Path(path)
    rec = rr.RecordingStream("warpcat")
    rec.save(str(path))
    run = result.design.run
    for v in range(result.nvariant):
        name = labels[v] if labels else f"variant_{v}"
        n = result.nrec(v)
        if n == 0 or not result.ran(v):
            continue
        t = (np.arange(n) + 0.5) * result.record_dt
        x_mm = np.rint(result.sample_x(v) * 1000.0).astype(np.int64)
        idx = [rr.TimeColumn("time", duration=t), rr.TimeColumn("position_mm", sequence=x_mm)]
        fc = result.fc[v, :n]
        rr.send_columns(f"{name}/contact_force_N/raw", indexes=idx,
                        columns=rr.Scalars.columns(scalars=fc), recording=rec)
        rr.send_columns(f"{name}/contact_force_N/filtered", indexes=idx,
                        columns=rr.Scalars.columns(scalars=lowpass(fc, 1.0 / result.record_dt, run.filter_hz)),
                        recording=rec)
        for k in range(result.panto.shape[2]):
            rr.send_columns(f"{name}/pantograph_m/stage_{k}", indexes=idx,
                            columns=rr.Scalars.columns(scalars=result.panto[v, :n, k].astype(np.float64)),
                            recording=rec)
        for k in range(result.mast.shape[2]):
            rr.send_columns(f"{name}/cw_at_mast_m/mast_{k}", indexes=idx,
                            columns=rr.Scalars.columns(scalars=result.mast[v, :n, k].astype(np.float64)),
                            recording=rec)
        if tables and v < len(tables):
            rec.log(f"{name}/validation", rr.TextDocument(tables[v]), static=True)
    rec.flush()
    return path
