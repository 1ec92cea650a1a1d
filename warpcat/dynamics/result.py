"""What a batch run returns: the recorded traces, the statics and the status flags of every
variant (docs/model.md §5.4 on the flags)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from warpcat.design.spec import Design
from warpcat.errors import SolveError
from warpcat.fem.mesh import Mesh
from warpcat.kernels.common import structs as ks
from warpcat.post.window import answer_steps


@dataclass
class BatchResult:
    """Recorded traces and flags of a batch run."""

    design: Design
    mesh: Mesh
    integrator: str
    dt: float
    """Time step [s]."""
    record_dt: float
    """Interval of the recorded samples [s] (a whole number of steps)."""
    speed_kmh: np.ndarray
    """Speed of each variant [km/h], shape (nv,)."""
    nsteps: np.ndarray
    """Steps run by each variant, shape (nv,)."""
    fc: np.ndarray
    """Contact force (of the first pantograph) averaged over each record interval [N], shape
    (nv, nrec)."""
    panto: np.ndarray
    """Pantograph stage positions [m], shape (nv, nrec, nstage): every stage of the train, head
    first, pantograph by pantograph."""
    mast: np.ndarray
    """CW displacement from step 1 at the recorded masts [m], shape (nv, nrec, len(masts))."""
    n_analysis: np.ndarray
    """Steps with the (first) pantograph inside the analysis section, shape (nv,)."""
    n_loss: np.ndarray
    """Of those, steps with its contact force zero, shape (nv,)."""
    max_iterations: np.ndarray
    """Newmark: most sweeps of any step (the reference: active-set passes; 0 for explicit),
    shape (nv,)."""
    status: np.ndarray
    """STATUS_* flags of warpcat.kernels.common.structs, shape (nv,)."""
    messages: dict[int, str] = field(default_factory=dict)
    """Variant -> why it was flagged."""
    static_contact_force: np.ndarray | None = None
    """Step-2 contact force of each variant [N], shape (nv,)."""
    line_steps: np.ndarray | None = None
    """Steps each variant would take to the line's end, shape (nv,) (None: not known)."""
    wall_s: float = 0.0
    """Wall time of the time loop [s]."""
    prepare_s: float = 0.0
    """Wall time of the statics and set-up [s]."""
    device_bytes: int = 0
    """Memory of the batch's device arrays [bytes]."""
    packing: str = ""
    """How the variants ran: 'scalar' (a variant a thread), 'group' (packs of one matrix group)
    or 'mixed' (packs of several groups)."""
    bad_step: np.ndarray | None = None
    """Newmark: first step of each variant that ended unconverged (-1: none), shape (nv,)."""
    u_end: np.ndarray | None = None
    """With run_batch(keep_state=True): catenary displacement from step 1 after the last step
    [m, rad], shape (nv, ndof)."""
    masts: np.ndarray | None = None
    """The mast (0 .. n_spans, index into mesh.mast_nodes) of each column of `mast`; None: all."""
    train: dict | None = None
    """A train of several pantographs: 'fc' (nv, npanto, nrec), 'n_analysis' and 'n_loss'
    (nv, npanto), 'static_contact_force' (nv, npanto) of every pantograph; None: one."""
    offset: float = 0.0
    """Distance of this result's pantograph behind the first [m] (pantograph(q))."""
    wires: np.ndarray | None = None
    """A line of several tension sections: each pantograph's contact force on each section's
    contact wire, averaged over each record interval [N], shape (nv, npanto, nsection, nrec)
    (their sum over the sections is `fc`); None: one section."""

    def __post_init__(self):
        if self.masts is None:
            self.masts = np.arange(len(self.mesh.mast_nodes))

    @property
    def npanto(self) -> int:
        return len(self.design.train)

    def pantograph(self, q: int) -> BatchResult:
        """The result as seen from pantograph q (0: the first): its contact force, counters,
        static force and position; `panto` and the masts stay the whole train's."""
        if q == 0 and self.train is None:
            return self
        t = self.train
        return replace(
            self,
            fc=t["fc"][:, q],
            n_analysis=t["n_analysis"][:, q],
            n_loss=t["n_loss"][:, q],
            static_contact_force=t["static_contact_force"][:, q],
            offset=float(self.design.train[q].offset),
        )

    @property
    def nvariant(self) -> int:
        return len(self.status)

    def nrec(self, v: int) -> int:
        """Recorded samples of variant v."""
        return int(self.nsteps[v] // round(self.record_dt / self.dt))

    def answer_nrec(self, v: int) -> int:
        """Recorded samples of variant v that the statistics take: those up to the step where its
        answer is complete (warpcat.post.window), the same whether the run stopped there or
        went on to the line's end."""
        every, d = round(self.record_dt / self.dt), self.design
        return min(
            self.nrec(v), int(answer_steps(d.run, d.catenary, d.behind, float(self.speed_kmh[v]), self.dt)) // every
        )

    def sample_x(self, v: int) -> np.ndarray:
        """Position of this result's pantograph at the middle of each sample interval of variant
        v [m]."""
        x0, _ = self.design.span_range()
        t = (np.arange(self.nrec(v)) + 0.5) * self.record_dt
        return (x0 - self.offset) + self.speed_kmh[v] / 3.6 * t

    def ran(self, v: int) -> bool:
        """Variant v was run to its end and has a trace (it may still be flagged not converged)."""
        return (self.status[v] & (ks.STATUS_DIVERGED | ks.STATUS_INVALID)) == 0

    def ok(self, v: int) -> bool:
        """Variant v ran to its end with no flag: every Newmark step met its tolerances."""
        return self.status[v] == 0

    def flagged(self) -> dict[int, str]:
        """Variant -> why it is not ok, for every variant that is not."""
        return {
            v: self.messages.get(v, f"status {int(self.status[v])}") for v in range(self.nvariant) if not self.ok(v)
        }

    def require_ok(self, what: str) -> None:
        """Raise SolveError naming the first flagged variant (for studies, which must not
        report statistics of a flagged run)."""
        bad = self.flagged()
        if bad:
            v, why = next(iter(bad.items()))
            raise SolveError(f"{what}: variant {v} ({self.speed_kmh[v]:g} km/h) is flagged: {why}")


def train_result(
    *, fc: np.ndarray, n_analysis: np.ndarray, n_loss: np.ndarray, static_contact_force: np.ndarray, **fields
) -> BatchResult:
    """A BatchResult from records of every pantograph: `fc` (nv, npanto, nrec), `n_analysis`,
    `n_loss` and `static_contact_force` (nv, npanto); the top-level fields are the first
    pantograph's, and a train of several keeps them all in BatchResult.train. `fields`: the
    other BatchResult fields. The batch run and both references assemble their results here."""
    train = None
    if fc.shape[1] > 1:
        train = {"fc": fc, "n_analysis": n_analysis, "n_loss": n_loss, "static_contact_force": static_contact_force}
    return BatchResult(
        fc=fc[:, 0],
        n_analysis=n_analysis[:, 0],
        n_loss=n_loss[:, 0],
        static_contact_force=static_contact_force[:, 0],
        train=train,
        **fields,
    )


def not_converged_message(run, step: int, dt: float, x0: float, speed_kmh: float) -> str:
    """Why a Newmark variant is flagged: the first step that reached max_iterations."""
    t = (step + 1) * dt
    return (
        f"Newmark iteration not converged at step {step} (t = {t:.4f} s, x = {x0 + speed_kmh / 3.6 * t:.2f} m): "
        f"{run.max_iterations} sweeps did not meet the tolerances {run.displacement_tolerance:g} m, "
        f"{run.force_tolerance:g} N (run.max_iterations, run.*_tolerance); that step kept its last iterate"
    )
