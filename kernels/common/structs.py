"""Device-side data of a batch: the shared mesh, per-variant parameters, the state and
the recorder.

What variants share comes from tables indexed per variant, by what it depends on: matrix
groups (``Params.group[v]``: tensions, densities, dropper stiffness, masses, damping, dt)
hold the dropper stiffness (and, in each integrator's own structs, its matrices: the
explicit gains and stiffness rows, the Newmark factor); step-1 states
(``Params.s1[v]``: a matrix group plus the dropper lengths) hold the geometry and the
dropper elongations. The remaining per-variant parameters (speed, pantograph, contact) have
a leading dimension of 1 (shared) or nslot and are read as ``p[v % p.shape[0]]``.

Every per-variant array is indexed by device slot v (nslot = npack * lanes, see
warpcat.dynamics.slots): a slot holds one batch variant, and a short pack repeats its last
variant in the slots that fill it."""

import warp as wp

f64 = wp.float64

_CPU_FLAGS = (
    "-march=native -mprefer-vector-width=512 -mllvm=-inline-threshold=9000 -mllvm=-inline-cold-callsite-threshold=3000"
)
CPU_OPTIONS = {"optimization_level": 3, "cpu_compiler_flags": _CPU_FLAGS}
"""Module options of the drivers: -O3 and 512-bit vectors (a pack of 8 float64 lanes), multiply
and add not fused: with fused multiply-adds the compiler paired products and sums differently
in a pack's vector code, the scalar kernel and the mixed packs' lane-by-lane products, so a
variant's result depended on its pack (a test checks that every lane and the scalar kernel do
the same arithmetic)."""

STATUS_DIVERGED = 1
"""A displacement became NaN or exceeded DIVERGENCE_LIMIT."""
STATUS_NOT_CONVERGED = 2
"""Newmark: a step reached max_iterations without meeting the tolerances."""
STATUS_INVALID = 4
"""The variant's input was refused; it was not run."""
DIVERGENCE_LIMIT = 10.0
"""Largest believable displacement [m]."""


@wp.struct
class Model:
    """What all variants of a batch share: the mesh topology and node maps."""

    x: wp.array(dtype=f64)
    """Node positions [m], shape (nnode,)."""
    dropper_node: wp.array(dtype=int)
    """Node of each dropper, shape (ndropper,)."""
    mast_node: wp.array(dtype=int)
    """Node of each mast, shape (nmast,)."""
    fixed: wp.array(dtype=int)
    """1 for dofs held at their static value, shape (ndof,)."""
    panto_first: wp.array(dtype=int)
    """Index of each pantograph's first stage in the stage arrays, and nstage last, shape
    (npanto + 1,)."""
    panto_offset: wp.array(dtype=f64)
    """Each pantograph's distance behind the first [m], shape (npanto,)."""
    chain_first: wp.array(dtype=int)
    """First node of each tension section's chain and nnode last, shape (nsection + 1,)."""


@wp.struct
class Params:
    group: wp.array(dtype=int)
    """Matrix group of each variant, shape (nslot,)."""
    s1: wp.array(dtype=int)
    """Step-1 state of each variant, shape (nslot,)."""
    speed: wp.array(dtype=f64)
    """Pantograph speed [m/s], shape (1 or nslot,)."""
    k_d: wp.array2d(dtype=f64)
    """Each dropper's stiffness [N/m], shape (ngroup, ndropper)."""
    e0: wp.array2d(dtype=f64)
    """Step-1 dropper elongation [m] (< 0: slack), shape (nstep1, ndropper)."""
    y1: wp.array2d(dtype=f64)
    """Step-1 geometry [m, rad], shape (nstep1, ndof)."""
    stage_m: wp.array2d(dtype=f64)
    """Pantograph stage masses [kg], head first, pantograph by pantograph (Model.panto_first),
    shape (1 or nslot, nstage)."""
    stage_k: wp.array2d(dtype=f64)
    """Pantograph stage springs [N/m], shape (1 or nslot, nstage)."""
    stage_r: wp.array2d(dtype=f64)
    """Pantograph stage dampers [N s/m], shape (1 or nslot, nstage)."""
    uplift: wp.array2d(dtype=f64)
    """Static uplift on each pantograph's lowest stage [N], shape (1 or nslot, npanto)."""
    k_c: wp.array2d(dtype=f64)
    """Contact stiffness of each pantograph [N/m], shape (1 or nslot, npanto)."""
    irr: wp.array3d(dtype=f64)
    """Contact-wire irregularity: (amplitude [m], wavenumber [rad/m], phase [rad]) of each
    cosine, shape (1 or nslot, K, 3) (elements.irregularity)."""
    alpha: f64
    """Rayleigh mass coefficient [1/s]."""
    beta: f64
    """Rayleigh stiffness coefficient [s]."""
    x0: f64
    """Start position of the first pantograph [m]."""
    a_start: f64
    """Analysis section start [m]."""
    a_end: f64
    """Analysis section end [m]."""


@wp.struct
class State:
    yp: wp.array2d(dtype=f64)
    """Pantograph stage positions (absolute) [m], shape (nslot, nstage)."""
    vp: wp.array2d(dtype=f64)
    """Pantograph stage velocities [m/s], shape (nslot, nstage)."""
    ap: wp.array2d(dtype=f64)
    """Pantograph stage accelerations [m/s^2], shape (nslot, nstage)."""
    pw: wp.array2d(dtype=f64)
    """Work array for the pantograph solves, 4 entries a stage, shape (nslot, 4 nstage)."""
    nsteps: wp.array(dtype=int)
    """Steps of each variant's run, shape (nslot,)."""
    elem: wp.array2d(dtype=int)
    """Element under each contact, the first node of its element (contact k: pantograph
    k // nsection on section k % nsection's CW), shape (nslot, npanto nsection)."""
    status: wp.array(dtype=int)
    """STATUS_* bit flags, shape (nslot,)."""
    fc_sum: wp.array2d(dtype=f64)
    """Contact force of each pantograph summed over the current recording interval [N], shape
    (nslot, npanto)."""
    n_analysis: wp.array2d(dtype=int)
    """Steps with each pantograph in the analysis section, shape (nslot, npanto)."""
    n_loss: wp.array2d(dtype=int)
    """Of those, steps with its contact force zero, shape (nslot, npanto)."""


@wp.struct
class Record:
    every: int
    """Steps per recorded sample."""
    fc: wp.array3d(dtype=f64)
    """Contact force of each pantograph averaged over each sample interval [N], shape (nslot,
    npanto, nrec)."""
    panto: wp.array3d(dtype=wp.float32)
    """Pantograph stage positions at the end of each interval [m], shape (nslot, nrec, nstage)."""
    mast: wp.array3d(dtype=wp.float32)
    """CW displacement from step 1 at the recorded masts [m], shape (nslot, nrec, len(mast_node))."""
    mast_node: wp.array(dtype=int)
    """Node of each recorded mast, shape (nmast recorded,)."""
    wire: wp.array3d(dtype=f64)
    """A line of several sections: the force of each contact (State.elem) averaged over each
    sample interval [N], shape (nslot, npanto nsection, nrec); (1, 1, 1) on one section."""
    snap_every: int
    """Steps per geometry frame of the logged variants (0: none logged)."""
    snap_slot: wp.array(dtype=int)
    """Logged index of each device slot (-1: not logged), shape (nslot,), or (1,) = [-1]."""
    snap_w: wp.array3d(dtype=f64)
    """Geometry frames, ring buffer over frame index j (the state after step (j + 1) snap_every - 1):
    CW then MW displacement from step 1 at every node [m], shape (nlog, nbuf, 2 nnode)."""
    snap_yp: wp.array3d(dtype=f64)
    """Pantograph stage positions at each frame [m], shape (nlog, nbuf, nstage)."""
    snap_drop: wp.array3d(dtype=f64)
    """Dropper elongation change MW - CW displacement at every dropper at the end of each record
    interval, ring buffer over the sample index [m], shape (nlog, nbuf_drop, ndropper)."""
