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
from warpcat.design.spec import INTEGRATORS, Design, check_elements
from warpcat.design.variants import make_variants
from warpcat.device import get_device, init_warp
from warpcat.dynamics.device_io import DeviceBatch, put_batch
from warpcat.dynamics.explicit import ExplicitIntegrator
from warpcat.dynamics.integrator import Integrator
from warpcat.dynamics.layout import PAD, Layout, make_layout
from warpcat.dynamics.newmark import NewmarkIntegrator
from warpcat.dynamics.prepare import Prepared, prepare
from warpcat.dynamics.result import BatchResult, not_converged_message
from warpcat.dynamics.snapshots import attach_snapshots, snapshot_statics
from warpcat.errors import DesignError
from warpcat.kernels import structs as ks
from warpcat.post.en50318 import analysis_masts

SCHEMES: dict[str, type[Integrator]] = {"newmark": NewmarkIntegrator, "explicit": ExplicitIntegrator}
"""The time integrators of step 3, by the name in run.integrator (design.spec.INTEGRATORS)."""
MAST_CHOICES = ("all", "analysis")
"""run_batch(masts=...): the CW recorded at every mast, or at the analysis section's only."""


@dataclass
class Options:
    """The run_batch options, checked."""

    integrator: str
    dt: float | None
    elements: int | None
    threads: int
    lanes: int | None
    mixed: bool | None
    masts: str
    max_steps: int | None


@dataclass
class Plan:
    """What the host decided before the device sees the batch."""

    dt: float
    """Time step [s]."""
    every: int
    """Steps per record sample."""
    speeds: np.ndarray
    """Speed of each variant [km/h], shape (nv,)."""
    status: np.ndarray
    """STATUS_INVALID for the variants that cannot run, shape (nv,)."""
    messages: dict[int, str]
    """Why each of those cannot."""
    nsteps: np.ndarray
    """Steps of each variant (0: not run), shape (nv,)."""
    nrec: int
    """Record samples per slot (for the whole run, even when max_steps cuts it short)."""
    fc_static: np.ndarray
    """Step-2 contact force of each variant [N], shape (nv,)."""
    mast_ids: np.ndarray
    """Masts recorded (index into mesh.mast_nodes)."""
    layout: Layout

    @property
    def run_ok(self) -> np.ndarray:
        return self.status == 0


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
    """
    init_warp()
    t_prep = time.perf_counter()
    opts = _check(design, integrator, dt, elements, threads, lanes, mixed, masts, max_steps)
    scheme = SCHEMES[opts.integrator](design)
    prep = _prepare(design, overrides, opts, device)
    plan = _plan(prep, scheme, opts)
    dev = get_device(device)
    logged = snapshot_statics(snapshots, prep, plan.run_ok, plan.nsteps, plan.speeds)  # before put_batch frees u2
    batch = put_batch(
        prep,
        plan.layout,
        plan.status,
        plan.nsteps,
        plan.nrec,
        plan.every,
        plan.mast_ids,
        scheme.param_tables(prep, plan.dt),
        dev,
    )
    scheme.allocate(prep, batch, plan.run_ok, plan.dt)
    prepare_s = time.perf_counter() - t_prep
    device_bytes = batch.nbytes(*scheme.extra)
    chunk = _chunk(plan)
    drain = attach_snapshots(snapshots, logged, prep, batch, plan.dt, plan.every, chunk)
    wall = _integrate(scheme, batch, plan, chunk, opts.threads, progress, drain)
    result = _collect(prep, scheme, batch, plan, keep_state)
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
    integrator = integrator or design.run.integrator
    check_choice("integrator", integrator, INTEGRATORS)
    return Options(
        integrator=integrator,
        dt=dt,
        elements=elements,
        threads=threads,
        lanes=lanes,
        mixed=mixed,
        masts=masts,
        max_steps=max_steps,
    )


def _prepare(design: Design, overrides: dict | None, opts: Options, device: str) -> Prepared:
    """The variants and the shared tables (matrix groups, step-1 and step-2 rows); a
    DesignError when no variant can run."""
    run = design.run
    mesh_n = opts.elements if opts.elements is not None else run.elements_between_droppers
    nd_per_line = design.catenary.layout().n_droppers
    variants = make_variants(design, nd_per_line, overrides)
    prep = prepare(design, variants, opts.integrator, mesh_n, device)
    if len(prep.runnable()) == 0:
        why = prep.error(0)
        raise DesignError("variants", f"<all {variants.nvariant}>", f"no variant can run; first reason: {why}")
    return prep


def _plan(prep: Prepared, scheme: Integrator, opts: Options) -> Plan:
    """The step, the variants that cannot run (flagged, the batch goes on), the steps and
    samples of each, and the packs."""
    design, run, variants = prep.design, prep.design.run, prep.variants
    dt, too_fast = scheme.choose_dt(prep, opts.dt if opts.dt is not None else run.dt)
    every = max(1, int(round(run.record_dt / dt)))
    nv = variants.nvariant
    mast_ids = np.arange(len(prep.mesh.mast_nodes)) if opts.masts == "all" else analysis_masts(prep.mesh, design)
    x0, x1 = design.span_range()
    status = np.zeros(nv, dtype=np.int32)
    messages: dict[int, str] = {}
    for v in range(nv):
        why = prep.error(v) or too_fast.get(v)
        if why:
            status[v] |= ks.STATUS_INVALID
            messages[v] = why
    speeds = np.array([variants.get("speed_kmh", v) for v in range(nv)])
    run_ok = status == 0
    nsteps = np.where(run_ok, run.steps(design.catenary, speeds, dt, design.behind), 0).astype(np.int32)
    npanto = len(design.train)
    fc_static = np.array(
        [prep.state(v).contact_force if run_ok[v] else np.full(npanto, np.nan) for v in range(nv)]
    ).reshape(nv, npanto)
    nrec = max(1, int(nsteps.max()) // every)
    if opts.max_steps is not None:
        nsteps = np.minimum(nsteps, opts.max_steps).astype(np.int32)
    lanes, mixed = scheme.packing(prep, run_ok, opts.lanes, opts.mixed)
    return Plan(
        dt=dt,
        every=every,
        speeds=speeds,
        status=status,
        messages=messages,
        nsteps=nsteps,
        nrec=nrec,
        fc_static=fc_static,
        mast_ids=mast_ids,
        layout=make_layout(prep.groups, run_ok, lanes, mixed),
    )


def _chunk(plan: Plan) -> int:
    """Steps per launch: about 40 launches a run, at least 200 steps."""
    total = int(plan.nsteps.max())
    return max(1, min(total, max(200, total // 40)))


def _integrate(scheme: Integrator, batch: DeviceBatch, plan: Plan, chunk: int, threads: int, progress, drain) -> float:
    """Step 3, chunk of steps by chunk of steps; on a CPU the packs split over `threads` Python
    threads (a launch runs on one core and releases the GIL). Returns the wall time [s]."""
    dev, lanes, units = batch.device, batch.layout.lanes, batch.layout.npack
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
                    scheme.launch(batch, int(bounds[k]), int(bounds[k + 1] - bounds[k]), s0, chunk)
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
            scheme.launch(batch, 0, units, s0, chunk)
            wp.synchronize_device(dev)
            if drain is not None:
                drain.after_chunk(0, batch.layout.nslot, s0, chunk)
            report(min(1.0, (s0 + chunk) / total))
    wp.synchronize_device(dev)
    if drain is not None:
        drain.finish()
    return time.perf_counter() - t0


def _collect(prep: Prepared, scheme: Integrator, batch: DeviceBatch, plan: Plan, keep_state: bool) -> BatchResult:
    """The traces and flags of every batch variant from its first slot (a variant with none
    gets zeros and its STATUS_INVALID flag)."""
    lay, st, rec, run = batch.layout, batch.state, batch.record, prep.design.run
    nv, ndof = len(plan.status), prep.mesh.ndof
    slot = lay.slot_of(nv)
    take, blank = np.maximum(slot, 0), slot < 0
    status = np.where(blank, plan.status, st.status.numpy()[take]).astype(np.int32)
    bad_step = np.where(blank, -1, st.bad_step.numpy()[take])

    def gather(a):
        if not blank.any() and np.array_equal(take, np.arange(len(take))):
            return a[: len(take)]  # the recorder's own array (on a CPU: no copy of the traces)
        out = a[take]
        out[blank] = 0
        return out

    u_end = None
    if keep_state:
        pu = scheme.pack.u.numpy().reshape(lay.npack, ndof + PAD, lay.lanes)
        u_end = np.where(blank[:, None], 0.0, pu[take // lay.lanes, :ndof, take % lay.lanes])
    messages = dict(plan.messages)
    x0, _ = prep.design.span_range()
    for v in np.flatnonzero(status & ks.STATUS_DIVERGED):
        messages.setdefault(int(v), f"diverged (NaN or displacement above {ks.DIVERGENCE_LIMIT} m)")
    for v in np.flatnonzero(status & ks.STATUS_NOT_CONVERGED):
        messages.setdefault(int(v), not_converged_message(run, int(bad_step[v]), plan.dt, x0, plan.speeds[v]))
    fc = gather(rec.fc.numpy())
    n_analysis, n_loss = gather(st.n_analysis.numpy()), gather(st.n_loss.numpy())
    train = None
    if fc.shape[1] > 1:
        train = {"fc": fc, "n_analysis": n_analysis, "n_loss": n_loss, "static_contact_force": plan.fc_static}
    return BatchResult(
        design=prep.design,
        mesh=prep.mesh,
        integrator=scheme.name,
        dt=plan.dt,
        record_dt=plan.every * plan.dt,
        speed_kmh=plan.speeds,
        nsteps=plan.nsteps,
        fc=fc[:, 0],
        panto=gather(rec.panto.numpy()),
        mast=gather(rec.mast.numpy()),
        n_analysis=n_analysis[:, 0],
        n_loss=n_loss[:, 0],
        max_iterations=gather(st.max_iter.numpy()),
        status=status,
        messages=messages,
        static_contact_force=plan.fc_static[:, 0],
        train=train,
        bad_step=bad_step,
        packing=lay.packing,
        u_end=u_end,
        masts=plan.mast_ids,
    )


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
