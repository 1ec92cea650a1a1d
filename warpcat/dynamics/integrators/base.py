"""What every time integrator of step 3 provides (docs/model.md §5.4). One class per scheme,
its host code beside the call of its kernel (``kernels/<name>/kernel.py``), chosen once by name
(``warpcat.dynamics.integrators.SCHEMES``)."""

from __future__ import annotations

import numpy as np

from warpcat.dynamics.device_io import DeviceBatch
from warpcat.dynamics.prepare import Prepared
from warpcat.dynamics.slots import LANES
from warpcat.errors import DesignError


class Integrator:
    """Step 3 of a batch with one scheme. The batch run calls, in order: choose_dt, packing,
    allocate, then launch once per chunk of steps, then counters."""

    name: str = ""
    """The name in run.integrator."""
    kernel_factory = None
    """The kernel folder's factory (``kernels/<name>/kernel.py``): (lane vector type, Pack struct,
    kernel) for a batch's packing; a staticmethod."""
    default_elements: int = 0
    """Elements between droppers when neither the design nor the run gives them, from the
    mesh-convergence study (docs/convergence.md)."""
    default_dt: float | None = None
    """Time step [s] when none is given (None: the scheme chooses it, e.g. its stable step)."""

    @staticmethod
    def mixes(design) -> bool:
        """Whether this scheme can run packs whose lanes hold different matrix groups for
        `design` (run_batch(mixed=True)); none by default."""
        return False

    def __init__(self, design):
        damping = design.catenary.damping
        self.stiffness_damped = damping.beta != 0
        self.damped = damping.beta != 0 or damping.alpha != 0
        self.pack = None
        """The scheme's pack state (its kernel's Pack struct; Pack.u: the packed catenary
        displacement, shape (npack, ndof + PAD)), set by allocate."""
        self.extra: list = []
        """The integrator's own device structs (their memory counts in BatchResult.device_bytes)."""

    def choose_dt(self, prep: Prepared, requested: float | None) -> tuple[float, dict[int, str]]:
        """Time step of the batch [s] and the variants that cannot run with it (why)."""
        raise NotImplementedError

    def packing(self, prep: Prepared, run_ok: np.ndarray, lanes: int | None, mixed: bool | None) -> tuple[int, bool]:
        """(variants per pack, mixed packs) for the batch; the run_batch options `lanes` and
        `mixed` override the choice where the scheme allows."""
        if mixed:
            raise DesignError("mixed", mixed, "mixed packs are for the Newmark integrator with damping.beta = 0")
        return (LANES if lanes is None else lanes), False

    def allocate(self, prep: Prepared, plan, batch: DeviceBatch) -> None:
        """The scheme's own device arrays (its io: pack state, tables) and kernel for the batch
        on its device; `plan`: the batch's StepPlan."""
        raise NotImplementedError

    def launch(self, batch: DeviceBatch, pack0: int, count: int, step0: int, nsteps: int) -> None:
        """Advance packs pack0 .. pack0 + count - 1 by up to nsteps steps from step0."""
        raise NotImplementedError

    def counters(self, nslot: int) -> tuple[np.ndarray, np.ndarray]:
        """(most iterations of any step, first unconverged step or -1) of every device slot,
        shape (nslot,) each; a scheme without iterations: zeros and -1."""
        return np.zeros(nslot, dtype=np.int32), np.full(nslot, -1, dtype=np.int32)
