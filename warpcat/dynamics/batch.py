"""Batched three-step simulation (docs/model.md §5): ``run_batch`` reads as its stages —
check the options, prepare the shared tables on the host, plan the step and the packs, put the
batch on the device, integrate step 3 with the chosen scheme, collect the traces."""

from __future__ import annotations

import os
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np
import warp as wp

from warpcat.checks import check_choice, check_count, check_positive
from warpcat.design.spec import Design, check_elements
from warpcat.design.variants import make_variants
from warpcat.device import get_device, init_warp
from warpcat.dynamics.device_io import DeviceBatch, put_batch
from warpcat.dynamics.integrators import Integrator, scheme
from warpcat.dynamics.plan import StepPlan, make_plan
from warpcat.dynamics.prepare import Prepared, prepare
from warpcat.dynamics.result import BatchResult, not_converged_message, train_result
from warpcat.dynamics.slots import PAD
from warpcat.dynamics.snapshots import attach_snapshots, snapshot_statics
from warpcat.errors import DesignError
from warpcat.kernels.common import structs as ks
from warpcat.statics.own_droppers import with_own_droppers

MAST_CHOICES = ("all", "analysis")
"""run_batch(masts=...): the CW recorded at every mast, or at the analysis section's only."""


@dataclass
class Options:
    """The run_batch options, checked."""

    integrator: type[Integrator]
    dt: float | None
    """The requested step [s] (None: the scheme's)."""
    elements: int
    """Elements between droppers (the run's, the design's, else the integrator's default)."""
    threads: int
    lanes: int | None
    mixed: bool | None
    masts: str
    max_steps: int | None


def run_batch(
    design: Design,
    overrides: dict | None = None,
    *,
    integrator: str | None = None,
    dt: float | None = None,
    elements: int | None = None,
    device: str = "cpu",
    threads: int | None = None,
    progress=False,
    max_steps: int | None = None,
    lanes: int | None = None,
    mixed: bool | None = None,
    snapshots=None,
    keep_state: bool = False,
    masts: str = "all",
    whole: bool | None = None,
) -> BatchResult:
    """Run all variants of a batch through steps 1-3 and return the recorded traces.

    `overrides` maps parameter names of warpcat.design.variants.PARAMETERS to one value per
    variant. `progress`: True prints the share of step 3 done on stderr; a function is called
    with it (0..1) instead. `max_steps` caps the steps of every variant (benchmarks).
    `threads`: CPU threads (default all cores). `lanes`: variants per pack; `mixed`: packs may
    hold several matrix groups (Newmark, undamped). Default: chosen by the integrator
    (Integrator.packing); every choice does the same arithmetic per variant, so a variant's
    result does not depend on its batch. `snapshots` (warpcat.dynamics.snapshots
    .SnapshotRequest): variants whose wire geometry and dropper elongations the kernels also
    record, handed to its sink after every chunk of steps. `keep_state`: return each variant's
    final catenary displacement (BatchResult.u_end). `masts`: 'all' records the CW at every
    mast; 'analysis' only at those of the analysis section, which is all the statistics need.
    `whole`: run every variant to the line's end; otherwise a variant stops once its answer is
    complete (warpcat.post.window: the statistics are the same either way, bitwise). Default:
    whole when `snapshots` are recorded, else not.
    """
    init_warp()
    t_prep = time.perf_counter()
    design = with_own_droppers(design)  # each dropper's EA / L and mass, where the design gives EA or a density
    opts = _check(design, integrator, dt, elements, threads, lanes, mixed, masts, max_steps)
    prep = _prepare(design, overrides, opts, device)
    step = opts.integrator(design)
    whole = snapshots is not None if whole is None else whole
    plan = make_plan(prep, step, opts.dt, opts.masts, opts.max_steps, opts.lanes, opts.mixed, whole)
    logged = snapshot_statics(snapshots, prep, plan)  # before the device takes the step-2 states
    batch = put_batch(prep, plan, get_device(device))
    step.allocate(prep, plan, batch)
    prepare_s = time.perf_counter() - t_prep
    device_bytes = batch.nbytes(*step.extra)
    chunk = _chunk(plan)
    drain = attach_snapshots(snapshots, logged, prep, plan, batch, chunk)
    wall = _integrate(step, batch, plan, chunk, opts.threads, progress, drain)
    result = _collect(prep, step, batch, plan, keep_state)
    result.wall_s, result.prepare_s, result.device_bytes = wall, prepare_s, device_bytes
    return result


def _check(design: Design, integrator, dt, elements, threads, lanes, mixed, masts, max_steps) -> Options:
    """The options checked against their ranges (a DesignError names the option)."""
    design.validate()
    check_elements("elements", elements)
    threads = (os.cpu_count() or 1) if threads is None else threads
    if lanes is not None:
        check_count("lanes", lanes)
    check_count("threads", threads)
    check_choice("masts", masts, MAST_CHOICES)
    if max_steps is not None:
        check_count("max_steps", max_steps)
    if dt is not None:
        check_positive("dt", dt, "s")
    cls = scheme(integrator, "integrator") if integrator else scheme(design.run.integrator)
    run = design.run
    return Options(
        integrator=cls,
        dt=dt if dt is not None else run.dt,
        elements=next(n for n in (elements, run.elements_between_droppers, cls.default_elements) if n is not None),
        threads=threads,
        lanes=lanes,
        mixed=mixed,
        masts=masts,
        max_steps=max_steps,
    )


def _prepare(design: Design, overrides: dict | None, opts: Options, device: str) -> Prepared:
    """The variants and the shared tables (matrix groups, step-1 and step-2 rows); a
    DesignError when no variant can run."""
    variants = make_variants(design, design.catenary.line().n_droppers, overrides)
    prep = prepare(design, variants, opts.integrator.name, opts.elements, device)
    if len(prep.runnable()) == 0:
        why = prep.errors[0]
        raise DesignError("variants", f"<all {variants.nvariant}>", f"no variant can run; first reason: {why}")
    return prep


def _chunk(plan: StepPlan) -> int:
    """Steps per launch: about 40 launches a run, at least 200 steps."""
    total = int(plan.nsteps.max())
    return max(1, min(total, max(200, total // 40)))


def _integrate(
    step: Integrator, batch: DeviceBatch, plan: StepPlan, chunk: int, threads: int, progress, drain
) -> float:
    """Step 3, chunk of steps by chunk of steps; on a CPU the packs split over `threads` Python
    threads (a launch runs on one core and releases the GIL). Returns the wall time [s]."""
    dev, lanes, units = batch.device, batch.slots.lanes, batch.slots.npack
    total = int(plan.nsteps.max())
    if drain is not None:
        drain.start(plan.dt, plan.every * plan.dt)
    report = progress if callable(progress) else _progress_printer(progress)
    t0 = time.perf_counter()
    if dev.is_cpu and threads > 1 and units > 1:
        bounds = np.linspace(0, units, min(threads, units) + 1).astype(int)
        errors: list[BaseException] = []

        def worker(k):
            try:
                for s0 in range(0, total, chunk):
                    step.launch(batch, int(bounds[k]), int(bounds[k + 1] - bounds[k]), s0, chunk)
                    if drain is not None:
                        drain.after_chunk(int(bounds[k]) * lanes, int(bounds[k + 1]) * lanes, s0, chunk)
                    if k == 0:
                        report(min(1.0, (s0 + chunk) / total))
            except BaseException as e:  # surfaced after join
                errors.append(e)

        pool = [threading.Thread(target=worker, args=(k,), daemon=True) for k in range(len(bounds) - 1)]
        for t in pool:
            t.start()
        for t in pool:
            t.join()
        if errors:
            raise errors[0]
    else:
        for s0 in range(0, total, chunk):
            step.launch(batch, 0, units, s0, chunk)
            wp.synchronize_device(dev)
            if drain is not None:
                drain.after_chunk(0, batch.slots.nslot, s0, chunk)
            report(min(1.0, (s0 + chunk) / total))
    wp.synchronize_device(dev)
    if drain is not None:
        drain.finish()
    return time.perf_counter() - t0


def _collect(prep: Prepared, step: Integrator, batch: DeviceBatch, plan: StepPlan, keep_state: bool) -> BatchResult:
    """The traces and flags of every batch variant from its first slot (a variant with none
    gets zeros and its STATUS_INVALID flag)."""
    lay, st, rec, run = batch.slots, batch.state, batch.record, prep.design.run
    nv, ndof = len(plan.status), prep.mesh.ndof
    slot = lay.slot_of(nv)
    take, blank = np.maximum(slot, 0), slot < 0
    status = np.where(blank, plan.status, st.status.numpy()[take]).astype(np.int32)
    max_iter, bad_step = step.counters(lay.nslot)
    bad_step = np.where(blank, -1, bad_step[take])

    def gather(a):
        if not blank.any() and np.array_equal(take, np.arange(len(take))):
            return a[: len(take)]  # the recorder's own array (on a CPU: no copy of the traces)
        out = a[take]
        out[blank] = 0
        return out

    u_end = None
    if keep_state:
        pu = step.pack.u.numpy().reshape(lay.npack, ndof + PAD, lay.lanes)
        u_end = np.where(blank[:, None], 0.0, pu[take // lay.lanes, :ndof, take % lay.lanes])
    messages = dict(plan.messages)
    for v in np.flatnonzero(status & ks.STATUS_DIVERGED):
        messages.setdefault(int(v), f"diverged (NaN or displacement above {ks.DIVERGENCE_LIMIT} m)")
    for v in np.flatnonzero(status & ks.STATUS_NOT_CONVERGED):
        messages.setdefault(int(v), not_converged_message(run, int(bad_step[v]), plan.dt, prep.x0, plan.speeds[v]))
    out = train_result(
        fc=gather(rec.fc.numpy()),
        n_analysis=gather(st.n_analysis.numpy()),
        n_loss=gather(st.n_loss.numpy()),
        static_contact_force=plan.fc_static,
        design=prep.design,
        mesh=prep.mesh,
        integrator=step.name,
        dt=plan.dt,
        record_dt=plan.every * plan.dt,
        speed_kmh=plan.speeds,
        nsteps=plan.nsteps,
        line_steps=plan.line_steps,
        panto=gather(rec.panto.numpy()),
        mast=gather(rec.mast.numpy()),
        max_iterations=gather(max_iter),
        status=status,
        messages=messages,
        bad_step=bad_step,
        packing=lay.packing,
        u_end=u_end,
        masts=plan.mast_ids,
    )
    if prep.mesh.nchain > 1:  # each contact's force summed over its interval, by pantograph and section
        w = gather(rec.wire.numpy()) / plan.every
        out.wires = w.reshape(nv, -1, prep.mesh.nchain, w.shape[-1])
    return out


def _progress_printer(enabled: bool):
    """Progress on stderr: a live line on a terminal, a line per quarter otherwise."""
    tty = sys.stderr.isatty()
    state = {"last": -100}

    def report(frac: float):
        if not enabled:
            return
        pct = int(100 * frac)
        if pct >= state["last"] + (5 if tty else 25) or frac >= 1.0:
            state["last"] = pct
            if tty:
                print(
                    f"\r  step 3 (transient): {pct:3d} %", end="" if frac < 1.0 else "\n", file=sys.stderr, flush=True
                )
            else:
                print(f"  step 3 (transient): {pct:3d} %", file=sys.stderr, flush=True)

    return report
