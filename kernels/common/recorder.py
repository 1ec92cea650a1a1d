"""The recorder, shared by the explicit and Newmark drivers: each step's contact force into the
per-interval means, the pantograph and the CW at every mast at the end of an interval, and the
divergence check; for the logged variants (Record.snap_slot), the wire geometry at every
frame and the dropper elongations at every sample, into ring buffers the host drains after
each chunk of steps."""

from typing import Any

import warp as wp

from .structs import DIVERGENCE_LIMIT, STATUS_DIVERGED, Model, Params, Record, State

f64 = wp.float64


@wp.func
def snap_frame(m: Model, s: State, r: Record, u: Any, pk: int, l: int, v: int, j: int):
    """Frame j of variant v (lane l of pack pk) when it is logged: the CW and MW displacement at
    every node and the pantograph stages."""
    k = r.snap_slot[v % r.snap_slot.shape[0]]
    if k >= 0:
        b = j % r.snap_w.shape[1]
        nn = m.x.shape[0]
        for i in range(nn):
            r.snap_w[k, b, i] = u[pk, 4 * i][l]
            r.snap_w[k, b, nn + i] = u[pk, 4 * i + 2][l]
        for q in range(s.yp.shape[1]):
            r.snap_yp[k, b, q] = s.yp[v, q]


@wp.func
def snap_droppers(m: Model, r: Record, u: Any, pk: int, l: int, v: int, j: int):
    """Sample j of the dropper elongation changes of variant v when it is logged."""
    if r.snap_every > 0:
        k = r.snap_slot[v % r.snap_slot.shape[0]]
        if k >= 0:
            b = j % r.snap_drop.shape[1]
            for d in range(m.dropper_node.shape[0]):
                node = m.dropper_node[d]
                r.snap_drop[k, b, d] = u[pk, 4 * node + 2][l] - u[pk, 4 * node][l]


@wp.func
def record_contact(p: Params, s: State, v: int, q: int, xq: f64, fc: f64):
    """Accumulate the contact force fc [N] of pantograph q of variant v at xq [m] in this step."""
    s.fc_sum[v, q] = s.fc_sum[v, q] + fc
    if xq >= p.a_start and xq <= p.a_end:
        s.n_analysis[v, q] = s.n_analysis[v, q] + 1
        if fc <= f64(0.0):
            s.n_loss[v, q] = s.n_loss[v, q] + 1


@wp.func
def record_step(m: Model, s: State, r: Record, u: Any, pk: int, l: int, v: int, step: int):
    """After every pantograph's record_contact of variant v's step (lane l of pack pk of the
    packed displacement u): at the end of an interval write the sample. Sets STATUS_DIVERGED
    when a head or the CW under it is not finite or too far away."""
    if r.snap_every > 0:
        if (step + 1) % r.snap_every == 0:
            snap_frame(m, s, r, u, pk, l, v, (step + 1) // r.snap_every - 1)
    if (step + 1) % r.every == 0:
        j = (step + 1) // r.every - 1
        npanto = s.fc_sum.shape[1]
        if j < r.fc.shape[2]:
            for q in range(npanto):
                r.fc[v, q, j] = s.fc_sum[v, q] / f64(r.every)
            for k in range(s.yp.shape[1]):
                r.panto[v, j, k] = wp.float32(s.yp[v, k])
            for k in range(r.mast_node.shape[0]):
                r.mast[v, j, k] = wp.float32(u[pk, 4 * r.mast_node[k]][l])
        for q in range(npanto):
            s.fc_sum[v, q] = f64(0.0)
        snap_droppers(m, r, u, pk, l, v, (step + 1) // r.every - 1)
        sections = s.elem.shape[1] // npanto
        for q in range(npanto):
            y = wp.abs(s.yp[v, m.panto_first[q]]) + wp.abs(u[pk, 4 * s.elem[v, q * sections]][l])
            if not wp.isfinite(y) or y > f64(DIVERGENCE_LIMIT):
                s.status[v] = s.status[v] | STATUS_DIVERGED
