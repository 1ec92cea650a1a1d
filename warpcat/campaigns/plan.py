"""The plan of a campaign, shown before any work (`warpcat sweep`, `--plan`): how many variants,
grid points and samples, batch groups and chunks, how many chunks are already finished, and an
estimate of the wall time from this machine's own measured rate.

The estimate counts each variant's time steps (to where its answer is complete, as run_batch
stops it: warpcat.post.window) and multiplies by the time of one variant-step, taken from the chunks this directory has
already finished (their logged seconds), or else measured by a short calibration: one batch of
up to CALIBRATION_VARIANTS variants of the first chunk to be run, CALIBRATION_STEPS steps, on
all cores, after one variant has run 2 steps to load the kernels. The static solution of each
chunk is counted as measured in the calibration (per variant). Dask workers share the same
cores, so the estimate is the same with --workers; a remote cluster is faster by its size."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from warpcat.campaigns import files as cp
from warpcat.dynamics.batch import run_batch
from warpcat.dynamics.integrators import NewmarkIntegrator
from warpcat.errors import DesignError, SolveError
from warpcat.post.window import answer_steps

CALIBRATION_VARIANTS = 64
"""At most this many variants of the first chunk run in the calibration (a chunk's batch
size, up to this: a lone variant runs several times slower per variant-step)."""
CALIBRATION_STEPS = 400
CONFIRM_HOURS = 24.0
"""Estimates beyond this need --yes before the work starts."""


@dataclass
class CampaignPlan:
    variants: int
    grid_points: int
    samples_per_point: int
    groups: int
    """Batch groups: variants that share a mesh and an integrator."""
    chunks: int
    chunk_size: int
    done: int
    """Chunks already finished in the directory."""
    todo_variants: int
    variant_steps: float
    """Time steps of the variants still to run."""
    step_s: float | None
    """Seconds per variant-step (None: not estimated)."""
    prepare_s: float
    """Seconds of static solution per variant."""
    basis: str
    """How step_s was found."""
    line_steps: float = 0.0
    """The same, were every variant run to the line's end."""
    repeats: dict | None = None
    """[repeats] of the campaign (warpcat.campaigns.repeats), or None."""
    runs_per_variant: int = 1
    """Runs the estimate counts a variant (a calibrated estimate of [repeats] where = 'all'; a
    logged rate holds the repeats already)."""

    @property
    def estimate_s(self) -> float | None:
        if self.step_s is None:
            return None
        once = self.variant_steps * self.step_s + self.todo_variants * self.prepare_s
        return once * self.runs_per_variant

    def needs_confirmation(self) -> bool:
        est = self.estimate_s
        return est is not None and est > CONFIRM_HOURS * 3600.0

    def describe(self, name: str) -> str:
        est = self.estimate_s
        lines = [
            f"plan of {name}: {n(self.variants)} variants = {n(self.grid_points)} grid points x "
            f"{n(self.samples_per_point)} samples; {n(self.chunks)} chunks of up to {n(self.chunk_size)} variants "
            f"in {n(self.groups)} batch group(s); {n(self.done)} chunk(s) already finished",
        ]
        if est is None:
            lines.append(f"  estimated wall time: {self.basis or 'not estimated'}")
        else:
            lines.append(
                f"  estimated wall time: {duration(est)} for {n(self.todo_variants)} variants "
                f"({self.variant_steps:.3g} variant-steps at {1e6 * self.step_s:.3g} µs each"
                f"{self._saved()}, "
                f"{1e3 * self.prepare_s:.3g} ms of statics a variant; {self.basis})"
            )
        if self.repeats:
            r = self.repeats
            lines.append(
                f"  [repeats]: every variant runs {r['runs']} times (counted above)"
                if r["where"] == "all"
                else f"  [repeats]: each variant that loses contact runs {r['runs'] - 1} times more (counted above "
                "only in a rate logged here)"
            )
        return "\n".join(lines)

    def _saved(self) -> str:
        """How many steps stopping at the answer saves, as text."""
        if self.line_steps <= self.variant_steps:
            return ""
        return f", {100 * (1 - self.variant_steps / self.line_steps):.0f} % fewer than to the line's end"


def n(x: int) -> str:
    """An integer with its thousands apart."""
    return f"{x:,}".replace(",", " ")


def duration(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 3 * 86400:
        return f"{s / 3600:.1f} h"
    if s < 365 * 86400:
        return f"{s / 86400:.0f} days"
    return f"{s / (365.25 * 86400):.1f} years"


def variant_steps(camp: cp.Campaign, table: dict, ids: np.ndarray, dt: float, whole: bool = False) -> np.ndarray:
    """Time steps of each variant as run_batch counts them: to where its answer is complete
    (warpcat.post.window), or (`whole`) to the line's end."""
    d = camp.design
    speed = (
        table["run.speed_kmh"][ids].astype(float) if "run.speed_kmh" in table else np.full(len(ids), d.run.speed_kmh)
    )
    if whole:
        return d.run.steps(d.catenary, speed, dt, d.behind)
    return answer_steps(d.run, d.catenary, d.behind, speed, dt)


def from_log(out: Path) -> tuple[float, set[int]] | None:
    """(seconds, chunk indices) of the chunk runs this directory logged as done (log.jsonl)."""
    log = Path(out) / "log.jsonl"
    if not log.exists():
        return None
    secs, done = 0.0, set()
    for line in log.read_text().splitlines():
        try:
            e = json.loads(line)
        except json.JSONDecodeError:
            continue
        if e.get("status") == "done" and "chunk" in e:
            secs += float(e.get("seconds", 0.0))
            done.add(int(e["chunk"]))
    return (secs, done) if done else None


def calibrate(camp: cp.Campaign, table: dict, chunk: cp.Chunk, device: str = "cpu") -> tuple[float, float, float]:
    """(seconds per variant-step, seconds of statics per variant, time step) from a short run of
    the first variants of `chunk`."""
    sub = cp.Chunk(index=chunk.index, variants=chunk.variants[:CALIBRATION_VARIANTS])
    job = camp.job(sub, table, device)
    # load (or compile) the kernels first, not part of the rate: with the same variants, since the
    # packs they make (one group or mixed, lanes, pantographs) choose the kernel that runs; warmed
    # up on one variant, a train campaign compiled a second kernel inside the timed run and was
    # estimated at 1.36 ms a variant-step instead of 49 µs
    run_batch(job.design, job.overrides, device=device, max_steps=2)
    t0 = time.perf_counter()
    r = run_batch(job.design, job.overrides, device=device, max_steps=CALIBRATION_STEPS)
    total = time.perf_counter() - t0
    n = len(sub.variants)
    return r.wall_s / (n * CALIBRATION_STEPS), max(0.0, total - r.wall_s) / n, r.dt


def make_plan(
    camp: cp.Campaign,
    table: dict,
    chunks: list[cp.Chunk],
    todo: list[cp.Chunk],
    out: Path,
    *,
    estimate: bool = True,
    device: str = "cpu",
) -> CampaignPlan:
    todo_ids = np.concatenate([c.variants for c in todo]) if todo else np.zeros(0, dtype=np.int64)
    split = [i.path for i in camp.inputs if i.kernel is None]
    groups = len({tuple(cp._key(table[p][int(c.variants[0])]) for p in split) for c in chunks}) if chunks else 0
    plan = CampaignPlan(
        variants=camp.nvariant,
        grid_points=camp.grid_points,
        samples_per_point=camp.samples_per_point,
        groups=groups,
        chunks=len(chunks),
        chunk_size=camp.chunk,
        done=len(chunks) - len(todo),
        todo_variants=int(len(todo_ids)),
        variant_steps=0.0,
        step_s=None,
        prepare_s=0.0,
        basis="",
        repeats=camp.repeats,
    )
    if not estimate or not todo:
        if not todo:
            plan.step_s, plan.basis = 0.0, "nothing left to run"
        return plan
    logged = from_log(out)
    if logged is not None:
        by_index = {c.index: c for c in chunks}
        done = [by_index[i].variants for i in logged[1] if i in by_index]
        done_ids = np.concatenate(done) if done else np.zeros(0, dtype=np.int64)
        dt = camp.design.run.dt or NewmarkIntegrator.default_dt
        steps_done = float(variant_steps(camp, table, done_ids, dt).sum()) if len(done_ids) else 0.0
        if steps_done > 0:
            plan.step_s = logged[0] / steps_done
            plan.variant_steps = float(variant_steps(camp, table, todo_ids, dt).sum())
            plan.line_steps = float(variant_steps(camp, table, todo_ids, dt, whole=True).sum())
            plan.basis = f"rate of the {len(done)} chunk(s) run here, {logged[0]:.0f} s of chunk time in all"
            return plan
    try:
        step_s, prep_s, dt = calibrate(camp, table, todo[0], device)
    except (DesignError, SolveError) as e:  # the chunk's variants will be flagged when it runs
        plan.basis = f"not estimated: the calibration run failed ({e})"
        return plan
    plan.step_s, plan.prepare_s = step_s, prep_s
    if camp.repeats and camp.repeats["where"] == "all":
        plan.runs_per_variant = camp.repeats["runs"]
    plan.variant_steps = float(variant_steps(camp, table, todo_ids, dt).sum())
    plan.line_steps = float(variant_steps(camp, table, todo_ids, dt, whole=True).sum())
    n = min(CALIBRATION_VARIANTS, len(todo[0].variants))
    plan.basis = f"measured now: {n} variant(s) x {CALIBRATION_STEPS} steps of the first chunk, dt {dt:.3g} s"
    return plan
