"""The one place where the batch's host data becomes device arrays: the shared Model, the
per-variant Params, the State and the Record of a batch (``warpcat.kernels.common.structs``) with its
snapshot buffers, in the slots of its plan. Each integrator adds its own pack state
(``Integrator.allocate``, beside its kernel)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from warpcat.dynamics.plan import StepPlan
from warpcat.dynamics.prepare import Prepared
from warpcat.dynamics.slots import PAD, Slots
from warpcat.fem.mesh import Mesh
from warpcat.kernels.common import structs as ks


@dataclass
class DeviceBatch:
    """A batch on its device."""

    device: object
    """The Warp device."""
    slots: Slots
    model: ks.Model
    params: ks.Params
    state: ks.State
    record: ks.Record
    pack_group: wp.array
    """Matrix group of each pack (of its first lane), shape (npack,)."""
    pack_steps: wp.array
    """Steps of each pack's longest run, shape (npack,)."""

    def nbytes(self, *extra) -> int:
        """Memory of the batch's device arrays, with those of `extra` structs [bytes]."""
        return sum(struct_bytes(x) for x in (self.model, self.params, self.state, self.record) + extra)


def struct_bytes(struct) -> int:
    """Bytes held by the arrays of a Warp struct instance."""
    return sum(a.capacity for a in vars(struct).values() if isinstance(a, wp.array))


def put_model(mesh: Mesh, first: np.ndarray, offsets: np.ndarray, device) -> ks.Model:
    """The shared Model struct of a batch on `device`: the mesh and the train's stage order
    (`first`: each pantograph's first stage and the stage count last) and offsets [m]."""
    dm = ks.Model()
    dm.panto_first = wp.array(first.astype(np.int32), dtype=int, device=device)
    dm.panto_offset = wp.array(offsets, dtype=wp.float64, device=device)
    fixed = np.zeros(mesh.ndof, dtype=np.int32)
    fixed[mesh.fixed_dofs] = 1
    dm.x = wp.array(mesh.x, dtype=wp.float64, device=device)
    dm.dropper_node = wp.array(mesh.dropper_nodes.astype(np.int32), dtype=int, device=device)
    dm.mast_node = wp.array(mesh.mast_nodes.astype(np.int32), dtype=int, device=device)
    dm.fixed = wp.array(fixed, dtype=int, device=device)
    dm.chain_first = wp.array(mesh.chain_starts.astype(np.int32), dtype=int, device=device)
    return dm


def put_params(prep: Prepared, order: np.ndarray, device) -> ks.Params:
    """Parameters of the device variants `order` (indices into the batch; a variant may appear
    more than once, to fill a pack): tables by matrix group and step-1 row, the rest with a
    leading dimension of 1 (shared) or one row per device slot."""
    var, design = prep.variants, prep.design
    order = np.asarray(order, dtype=int)

    def arr(a, dtype=wp.float64):
        return wp.array(np.ascontiguousarray(a), dtype=dtype, device=device)

    def per_variant(name):
        a = var.values[name]
        return a if a.shape[0] == 1 else a[order]

    p = ks.Params()
    p.group = arr(np.maximum(prep.groups[order], 0).astype(np.int32), int)
    p.s1 = arr(np.maximum(prep.step1[order], 0).astype(np.int32), int)
    p.speed = arr(per_variant("speed_kmh") / 3.6)
    p.k_d = arr(np.array([g.data.k_d for g in prep.group]))  # (ngroup, ndropper)
    p.e0 = arr(prep.e0)
    # step-1 heights and slopes of every step-1 row (read at the contact point only): on a CPU
    # the host's array itself, not a second copy of it
    p.y1 = wp.array(prep.y1, dtype=wp.float64, device=device, copy=not wp.get_device(device).is_cpu)
    p.stage_m = arr(per_variant("stage_mass"))
    p.stage_k = arr(per_variant("stage_stiffness"))
    p.stage_r = arr(per_variant("stage_damping"))
    p.uplift = arr(per_variant("uplift_force"))
    p.k_c = arr(per_variant("contact_stiffness"))
    p.irr = arr(per_variant("irregularity"))
    p.alpha = wp.float64(design.catenary.damping.alpha)
    p.beta = wp.float64(design.catenary.damping.beta)
    a0, a1 = prep.analysis
    p.x0, p.a_start, p.a_end = wp.float64(prep.x0), wp.float64(a0), wp.float64(a1)
    return p


def put_state(prep: Prepared, plan: StepPlan, device) -> ks.State:
    """Pantograph state (at rest in its step-2 position), status and counters of every slot
    (plan.status: of every batch variant; 0: it runs)."""
    order, nslot, status = plan.slots.order, plan.slots.nslot, plan.status
    mesh, offsets, x0 = prep.mesh, prep.offsets, prep.x0
    ns = int(prep.first[-1])
    npanto = len(offsets)
    yp0 = np.zeros((nslot, ns))
    for k, v in enumerate(order):
        if status[v] == 0:
            yp0[k] = prep.states[v].y_panto
    st = ks.State()
    st.yp = wp.array(yp0, dtype=wp.float64, device=device)
    st.vp = wp.zeros((nslot, ns), dtype=wp.float64, device=device)
    st.ap = wp.zeros((nslot, ns), dtype=wp.float64, device=device)
    st.pw = wp.zeros((nslot, 4 * ns), dtype=wp.float64, device=device)
    st.nsteps = wp.array(plan.nsteps[order], dtype=int, device=device)
    elem = np.array([mesh.element_at(x0 - o, c) for o in offsets for c in range(mesh.nchain)], dtype=np.int32)
    st.elem = wp.array(np.tile(elem, (nslot, 1)), dtype=int, device=device)
    st.status = wp.array(status[order], dtype=int, device=device)
    st.fc_sum = wp.zeros((nslot, npanto), dtype=wp.float64, device=device)
    st.n_analysis = wp.zeros((nslot, npanto), dtype=int, device=device)
    st.n_loss = wp.zeros((nslot, npanto), dtype=int, device=device)
    return st


def put_record(
    mesh: Mesh, nslot: int, nrec: int, npanto: int, nstage: int, every: int, mast_ids: np.ndarray, device
) -> ks.Record:
    """The recorder of `nslot` slots, `nrec` samples of `every` steps each, for a train of
    `npanto` pantographs with `nstage` stages in all; no snapshots (a SnapshotRequest sizes them:
    warpcat.dynamics.snapshots.attach)."""
    rec = ks.Record()
    rec.every = every
    rec.fc = wp.zeros((nslot, npanto, nrec), dtype=wp.float64, device=device)
    rec.panto = wp.zeros((nslot, nrec, nstage), dtype=wp.float32, device=device)
    rec.mast = wp.zeros((nslot, nrec, len(mast_ids)), dtype=wp.float32, device=device)
    rec.mast_node = wp.array(mesh.mast_nodes[mast_ids].astype(np.int32), dtype=int, device=device)
    wires = (nslot, npanto * mesh.nchain, nrec) if mesh.nchain > 1 else (1, 1, 1)
    rec.wire = wp.zeros(wires, dtype=wp.float64, device=device)
    rec.snap_every = 0
    rec.snap_slot = wp.array(np.array([-1], dtype=np.int32), dtype=int, device=device)
    rec.snap_w = rec.snap_yp = rec.snap_drop = wp.zeros((1, 1, 1), dtype=wp.float64, device=device)
    return rec


def put_snapshot_buffers(
    batch: DeviceBatch, table: np.ndarray, frame_every: int, nlog: int, nframe: int, nsample: int
) -> None:
    """The recorder's snapshot ring buffers: `table` [slot] is the logged row of each slot
    (-1: none), `nlog` rows (at least 1), `nframe` geometry frames taken every `frame_every`
    steps (0: none) and `nsample` dropper samples per row."""
    rec, dev, nnode = batch.record, batch.device, batch.model.x.shape[0]
    ndropper, nstage = batch.model.dropper_node.shape[0], batch.state.yp.shape[1]
    rec.snap_every = frame_every
    rec.snap_slot = wp.array(table, dtype=int, device=dev)
    rec.snap_w = wp.zeros((nlog, nframe, 2 * nnode), dtype=wp.float64, device=dev)
    rec.snap_yp = wp.zeros((nlog, nframe, nstage), dtype=wp.float64, device=dev)
    rec.snap_drop = wp.zeros((nlog, nsample, ndropper), dtype=wp.float64, device=dev)


def put_displacements(prep: Prepared, layout: Slots, run_ok: np.ndarray, vec, device) -> wp.array:
    """The step-2 states in the packed layout (rows past the end stay zero), written in place
    on a CPU; each variant's own copy is dropped once packed (10 000 variants: 0.9 to 1.8 GB
    that would otherwise be held twice, or three times)."""
    npack, lanes, ndof = layout.npack, layout.lanes, prep.mesh.ndof
    device = wp.get_device(device)
    u = wp.zeros((npack, ndof + PAD), dtype=vec, device=device) if device.is_cpu else None
    host = u.numpy() if u is not None else np.zeros((npack, ndof + PAD, lanes))
    for k, v in enumerate(layout.order):
        if run_ok[v]:
            host[k // lanes, :ndof, k % lanes] = prep.states[v].u2
    prep.release_displacements()
    return u if u is not None else wp.array(host, dtype=vec, device=device)


def put_batch(prep: Prepared, plan: StepPlan, device) -> DeviceBatch:
    """Model, Params, State and Record of a prepared batch on `device`, in the plan's slots."""
    slots = plan.slots
    order, lanes, first = slots.order, slots.lanes, prep.first

    def ints(a):
        return wp.array(a.astype(np.int32), dtype=int, device=device)

    return DeviceBatch(
        device=device,
        slots=slots,
        model=put_model(prep.mesh, first, prep.offsets, device),
        params=put_params(prep, order, device),
        state=put_state(prep, plan, device),
        record=put_record(
            prep.mesh, slots.nslot, plan.nrec, len(first) - 1, int(first[-1]), plan.every, plan.mast_ids, device
        ),
        pack_group=ints(np.maximum(prep.groups[order[::lanes]], 0)),
        pack_steps=ints(plan.nsteps[order].reshape(slots.npack, lanes).max(axis=1)),
    )
