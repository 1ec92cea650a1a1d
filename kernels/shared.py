"""Pieces of a time step common to the explicit and Newmark drivers."""

import warp as wp

from .elements import contact_force, dropper_tension_change, hermite, locate
from .structs import DIVERGENCE_LIMIT, STATUS_DIVERGED, Model, Params, Record, State

f64 = wp.float64


@wp.func
def row(a: wp.array2d(dtype=f64), v: int) -> int:
    """Row of a per-variant parameter array for variant v (shared when it has one row)."""
    return v % a.shape[0]


@wp.func
def contact_at(m: Model, p: Params, s: State, v: int, x: wp.array2d(dtype=f64), xp: f64) -> f64:
    """Contact force [N] with the CW displacement `x` (nv, ndof) and head position s.yp[v, 0];
    also moves s.elem[v] to the element under xp."""
    e = locate(m.x, s.elem[v], xp)
    s.elem[v] = e
    h = m.x[e + 1] - m.x[e]
    n = hermite((xp - m.x[e]) / h, h)
    iy = p.s1[v]
    i0 = 4 * e
    y_cw = n[0] * (p.y1[iy, i0] + x[v, i0]) + n[1] * (p.y1[iy, i0 + 1] + x[v, i0 + 1]) \
        + n[2] * (p.y1[iy, i0 + 4] + x[v, i0 + 4]) + n[3] * (p.y1[iy, i0 + 5] + x[v, i0 + 5])
    return contact_force(p.k_c[v % p.k_c.shape[0]], s.yp[v, 0] - y_cw)


@wp.func
def add_contact_load(m: Model, s: State, v: int, out: wp.array2d(dtype=f64), xp: f64, fc: f64):
    """Add the contact force fc [N], pushing the CW up at xp, to out[v] (element s.elem[v]);
    nothing lands on held dofs."""
    e = s.elem[v]
    h = m.x[e + 1] - m.x[e]
    n = hermite((xp - m.x[e]) / h, h)
    i0 = 4 * e
    for j in range(4):
        i = i0 + j + 2 * (j // 2)
        if m.fixed[i] == 0:
            out[v, i] = out[v, i] + fc * n[j]


@wp.func
def add_dropper_loads(m: Model, p: Params, v: int, x: wp.array2d(dtype=f64),
                      out: wp.array2d(dtype=f64), k_lin: f64):
    """Add dropper forces for displacement x to out[v]: the tension change minus k_lin times
    the elongation (k_lin = 0: the full force; k_lin = k_d: the part not in the Newmark matrix)."""
    kd = p.k_d[p.group[v]]
    ie = p.s1[v]
    for d in range(m.dropper_node.shape[0]):
        i = 4 * m.dropper_node[d]
        el = x[v, i + 2] - x[v, i]
        df = dropper_tension_change(kd, p.e0[ie, d], el) - k_lin * el
        out[v, i] = out[v, i] + df
        out[v, i + 2] = out[v, i + 2] - df


@wp.func
def record_step(m: Model, p: Params, s: State, r: Record, v: int, step: int, xp: f64, fc: f64):
    """Accumulate the contact force of a step; at the end of an interval write the sample.
    Sets STATUS_DIVERGED when the head or the CW under it is not finite or too far away."""
    s.fc_sum[v] = s.fc_sum[v] + fc
    if xp >= p.a_start and xp <= p.a_end:
        s.n_analysis[v] = s.n_analysis[v] + 1
        if fc <= f64(0.0):
            s.n_loss[v] = s.n_loss[v] + 1
    if (step + 1) % r.every == 0:
        j = (step + 1) // r.every - 1
        if j < r.fc.shape[1]:
            r.fc[v, j] = s.fc_sum[v] / f64(r.every)
            for k in range(s.yp.shape[1]):
                r.panto[v, j, k] = wp.float32(s.yp[v, k])
            for k in range(m.mast_node.shape[0]):
                r.mast[v, j, k] = wp.float32(s.u[v, 4 * m.mast_node[k]])
        s.fc_sum[v] = f64(0.0)
        y = wp.abs(s.yp[v, 0]) + wp.abs(s.u[v, 4 * s.elem[v]])
        if not wp.isfinite(y) or y > f64(DIVERGENCE_LIMIT):
            s.status[v] = s.status[v] | STATUS_DIVERGED
