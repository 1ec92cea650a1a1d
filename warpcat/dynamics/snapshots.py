"""Snapshots of the logged variants during step 3: what the kernels record beside the traces
for them (the wire geometry at a frame rate, the dropper elongations at every record sample)
and how run_batch hands it to a sink, chunk of steps by chunk of steps, so that memory does
not grow with the length of the run. The recorder side is kernels/common/recorder.py (snap_frame,
snap_droppers); the rerun sink is warpcat.viz.geometry."""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass, field

import numpy as np

from warpcat.dynamics.device_io import put_snapshot_buffers
from warpcat.errors import DesignError
from warpcat.kernels.common.structs import STATUS_DIVERGED


@dataclass
class VariantStatics:
    """What a sink needs to turn a logged variant's displacements into geometry and forces."""

    variant: int
    """Index in the batch."""
    y1: np.ndarray
    """Step-1 geometry [m, rad], shape (ndof,); the recorded displacements are from it."""
    e0: np.ndarray
    """Step-1 dropper elongations [m], shape (ndropper,)."""
    k_d: np.ndarray
    """Each dropper's stiffness [N/m], shape (ndropper,)."""
    speed_ms: float
    """Pantograph speed [m/s]."""
    nsteps: int
    """Steps the variant runs."""
    u2: np.ndarray
    """Step-2 displacement from step 1 [m, rad], shape (ndof,): the state at time 0."""
    y_panto: np.ndarray
    """Step-2 pantograph stage positions, head first, pantograph by pantograph [m], shape (nstage,)."""
    first: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    """Each pantograph's first stage and nstage last, shape (npanto + 1,); empty: one pantograph."""
    offsets: np.ndarray = field(default_factory=lambda: np.zeros(1))
    """Each pantograph's distance behind the first [m], shape (npanto,)."""

    def heads(self, nstage: int) -> list[slice]:
        """Each pantograph's stages in a stage array of nstage entries."""
        first = self.first if len(self.first) else np.array([0, nstage])
        return [slice(int(a), int(b)) for a, b in zip(first[:-1], first[1:])]


@dataclass
class Frames:
    """Geometry frames of one variant from one chunk of steps."""

    variant: int
    step: np.ndarray
    """Step after which each frame was taken, shape (nf,); its time is (step + 1) dt."""
    cw: np.ndarray
    """CW displacement from step 1 at every node [m], shape (nf, nnode)."""
    mw: np.ndarray
    """MW displacement from step 1 at every node [m], shape (nf, nnode)."""
    stages: np.ndarray
    """Pantograph stage positions [m], shape (nf, nstage)."""


@dataclass
class DropperSamples:
    """Dropper elongation changes of one variant at the record samples of one chunk."""

    variant: int
    sample: np.ndarray
    """Record sample index (the interval ending after step (sample + 1) every - 1), shape (ns,)."""
    s: np.ndarray
    """MW minus CW displacement at every dropper [m], shape (ns, ndropper); the elongation is
    e0 + s, the dropper is slack where it is <= 0."""


class SnapshotSink:
    """Receives the snapshots of a run; subclasses log them (warpcat.viz.geometry)."""

    def start(self, mesh, dt: float, record_dt: float, statics: list[VariantStatics], frame_every: int = 1) -> None:
        """Called once before the time loop (a geometry frame every frame_every steps of dt [s])."""

    def frames(self, frames: Frames) -> None:
        """Called after each chunk of steps, for each logged variant with frames in it."""

    def droppers(self, samples: DropperSamples) -> None:
        """Called after each chunk of steps, for each logged variant with samples in it."""

    def finish(self) -> None:
        """Called once after the time loop."""


@dataclass
class SnapshotRequest:
    """Which variants of a batch to snapshot, how often, and where the snapshots go."""

    variants: list[int]
    """Batch indices of the logged variants (a handful: every frame holds the whole line)."""
    sink: SnapshotSink
    fps: float = 25.0
    """Geometry frames per simulated second (rounded to a whole number of steps)."""

    def frame_steps(self, dt: float) -> int:
        if not (isinstance(self.fps, (int, float)) and np.isfinite(self.fps) and self.fps > 0):
            raise DesignError("rrd_fps", self.fps, "must be a number > 0 frames per simulated second")
        return max(1, int(round(1.0 / (self.fps * dt))))


class Drain:
    """The host side of the ring buffers of one run (built by run_batch): after a chunk of
    steps [s0, s0 + n) of some device slots, `after_chunk` copies the frames and samples of the
    logged variants among them out of the buffers and queues them; one logging thread hands
    them to the sink, so the time loop goes on while they are logged (the queue is bounded:
    memory stays a few chunks deep). Thread-safe: the CPU workers drain their own packs."""

    QUEUE_CHUNKS = 8

    def __init__(
        self,
        request: SnapshotRequest,
        record,
        state,
        logged_slots: np.ndarray,
        statics: list[VariantStatics],
        every: int,
        frame_every: int,
        mesh,
    ):
        self.request, self.record, self.state, self.statics = request, record, state, statics
        self.mesh = mesh
        self.logged_slots = logged_slots
        self.every, self.frame_every = every, frame_every
        self.queue: queue.Queue = queue.Queue(maxsize=self.QUEUE_CHUNKS * max(1, len(statics)))
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._log, daemon=True, name="warpcat-snapshots")
        self.thread.start()

    def start(self, dt: float, record_dt: float) -> None:
        """Start the sink: called once before the time loop (dt, record_dt [s])."""
        self.request.sink.start(self.mesh, dt, record_dt, self.statics, self.frame_every)

    def _log(self) -> None:
        sink = self.request.sink
        while True:
            item = self.queue.get()
            if item is None:
                return
            if self.error is not None:
                continue  # keep emptying the queue so the time loop never blocks
            try:
                if isinstance(item, Frames):
                    sink.frames(item)
                else:
                    sink.droppers(item)
            except BaseException as e:  # raised from finish()
                self.error = e

    def after_chunk(self, slot0: int, slot1: int, s0: int, n: int) -> None:
        for k, slot in enumerate(self.logged_slots):
            if not slot0 <= slot < slot1:
                continue
            st = self.statics[k]
            end = min(s0 + n, st.nsteps)
            if end <= s0 or self.state.status.numpy()[slot] & STATUS_DIVERGED:
                continue  # a diverged variant's buffers stop at its divergence; it is flagged
            frames = _indices(s0, end, self.frame_every)
            samples = _indices(s0, end, self.every)
            if len(frames):  # fancy indexing copies out of the ring buffers
                w = self.record.snap_w.numpy()[k][frames % self.record.snap_w.shape[1]]
                nn = w.shape[1] // 2
                yp = self.record.snap_yp.numpy()[k][frames % self.record.snap_yp.shape[1]]
                self.queue.put(
                    Frames(
                        variant=st.variant,
                        step=(frames + 1) * self.frame_every - 1,
                        cw=w[:, :nn],
                        mw=w[:, nn:],
                        stages=yp,
                    )
                )
            if len(samples):
                d = self.record.snap_drop.numpy()[k][samples % self.record.snap_drop.shape[1]]
                self.queue.put(DropperSamples(variant=st.variant, sample=samples, s=d))

    def finish(self) -> None:
        """Wait for the queued snapshots to be logged, then finish the sink."""
        self.queue.put(None)
        self.thread.join()
        if self.error is not None:
            raise self.error
        self.request.sink.finish()


def _indices(s0: int, s1: int, every: int) -> np.ndarray:
    """Indices j of the events at steps (j + 1) every - 1 inside [s0, s1)."""
    return np.arange(-(-(s0 + 1) // every) - 1, (s1 // every), dtype=np.int64) if s1 > s0 else np.zeros(0, np.int64)


def buffer_length(chunk: int, every: int) -> int:
    """Ring-buffer length for events every `every` steps over a chunk of `chunk` steps."""
    return chunk // every + 2


def snapshot_statics(request: SnapshotRequest | None, prep, plan) -> list:
    """The VariantStatics of the requested variants that run ([] without a request), taken
    before the step-2 displacements go to the device (they are the frames at time 0); `prep`:
    the batch's Prepared, `plan` its StepPlan."""
    if request is None:
        return []
    run_ok, nsteps, speeds = plan.run_ok, plan.nsteps, plan.speeds
    nv = len(run_ok)
    bad = [v for v in request.variants if not (isinstance(v, (int, np.integer)) and 0 <= v < nv)]
    if bad:
        raise DesignError("snapshots.variants", bad[0], f"must be variant indices 0..{nv - 1}")
    out = []
    for v in dict.fromkeys(int(v) for v in request.variants):
        if not run_ok[v]:
            continue
        state = prep.states[v]
        out.append(
            VariantStatics(
                variant=v,
                y1=prep.y1[prep.step1[v]],
                e0=prep.e0[prep.step1[v]],
                k_d=np.asarray(prep.group[prep.groups[v]].data.k_d),
                speed_ms=float(speeds[v]) / 3.6,
                nsteps=int(nsteps[v]),
                u2=state.u2.copy(),
                y_panto=np.array(state.y_panto, dtype=np.float64),
                first=prep.first,
                offsets=prep.offsets,
            )
        )
    return out


def attach_snapshots(
    request: SnapshotRequest | None,
    statics: list[VariantStatics],
    prep,
    plan,
    batch,
    chunk: int,
) -> Drain | None:
    """Have the recorder's snapshot buffers sized for the requested variants (`statics`, from
    snapshot_statics; warpcat.dynamics.device_io.put_snapshot_buffers) and return the Drain
    that hands them to the request's sink (None: no request). `prep`: the batch's Prepared,
    `plan` its StepPlan, `batch` its DeviceBatch."""
    if request is None:
        return None
    dt, every = plan.dt, plan.every
    rec, st, mesh = batch.record, batch.state, prep.mesh
    frame_every = request.frame_steps(dt)
    slot = batch.slots.slot_of(len(prep.step1))
    table = np.full(batch.slots.nslot, -1, dtype=np.int32)
    for k, s in enumerate(statics):
        table[slot[s.variant]] = k
    put_snapshot_buffers(
        batch,
        table,
        frame_every if statics else 0,
        max(1, len(statics)),
        buffer_length(chunk, frame_every),
        buffer_length(chunk, every),
    )
    logged = np.array([slot[s.variant] for s in statics], dtype=int)
    return Drain(request, rec, st, logged, statics, every, frame_every, mesh)
