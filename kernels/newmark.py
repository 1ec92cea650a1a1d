"""Newmark average-acceleration driver (beta 1/4, gamma 1/2, consistent mass), one thread
per variant.

Each step solves (K + K_d + a0 M + a1 C) u = rhs + c(u) + f_c(u, y_head), where K_d is the
stiffness of all droppers taut (factored once per variant) and c(u) the correction for the
droppers that are slack. The pantograph chain is solved alongside with k_c on its head.
The two nonlinearities are resolved by fixed-point iteration. An iterate is accepted when
(1) no vertical displacement of the catenary or the pantograph changed by more than
`tol_w` [m], (2) no rotation by more than `tol_th` [rad] and (3) the residual of the step's
equations at the iterate, i.e. the out-of-balance force of the droppers and the contact
(what the nonlinear forces at the iterate differ from those it was solved with), is below
`tol_f` [N]. A step that reaches `max_iter` keeps its last iterate, sets
STATUS_NOT_CONVERGED and records its index in s.bad_step.
"""

import warp as wp

from .banded import ldlt_backward_update, ldlt_forward
from .elements import (beam_apply_mass, beam_apply_stiffness, chain_apply, chain_diagonal, chain_upper,
                       dropper_tension_change, steady_arm_force)
from .shared import add_contact_load, add_dropper_loads, contact_at, record_step, row
from .structs import STATUS_DIVERGED, STATUS_NOT_CONVERGED, Model, Params, Record, State

f64 = wp.float64


@wp.func
def element_rhs(m: Model, s: State, v: int, e: int, wire: int, rho: f64, EI: f64, T: f64,
                cm_u: f64, cm_v: f64, ck_u: f64, ck_v: f64):
    """Add M_e (cm_u u + cm_v v + a) + K_e (ck_u u + ck_v v) of element e of `wire` to s.f[v]."""
    i0 = 4 * e + 2 * wire
    h = m.x[e + 1] - m.x[e]
    xm = wp.vec4d(cm_u * s.u[v, i0] + cm_v * s.v[v, i0] + s.a[v, i0],
                  cm_u * s.u[v, i0 + 1] + cm_v * s.v[v, i0 + 1] + s.a[v, i0 + 1],
                  cm_u * s.u[v, i0 + 4] + cm_v * s.v[v, i0 + 4] + s.a[v, i0 + 4],
                  cm_u * s.u[v, i0 + 5] + cm_v * s.v[v, i0 + 5] + s.a[v, i0 + 5])
    fe = beam_apply_mass(h, rho, xm)
    if ck_u != f64(0.0) or ck_v != f64(0.0):
        xk = wp.vec4d(ck_u * s.u[v, i0] + ck_v * s.v[v, i0], ck_u * s.u[v, i0 + 1] + ck_v * s.v[v, i0 + 1],
                      ck_u * s.u[v, i0 + 4] + ck_v * s.v[v, i0 + 4], ck_u * s.u[v, i0 + 5] + ck_v * s.v[v, i0 + 5])
        fe = fe + beam_apply_stiffness(h, EI, T, xk)
    s.f[v, i0] = s.f[v, i0] + fe[0]
    s.f[v, i0 + 1] = s.f[v, i0 + 1] + fe[1]
    s.f[v, i0 + 4] = s.f[v, i0 + 4] + fe[2]
    s.f[v, i0 + 5] = s.f[v, i0 + 5] + fe[3]


@wp.func
def pantograph_solve(p: Params, s: State, v: int, a0: f64, a1: f64, a2: f64, kc: f64, fc: f64,
                     uplift: f64) -> f64:
    """New pantograph positions for contact force fc (evaluated at the current head position):
    tridiagonal Newmark system (a0 M + K + a1 C of the chain, kc on the head). Writes
    s.pw[v, 3 ns + k]; returns the largest change of position [m]."""
    ns = s.yp.shape[1]
    im = row(p.stage_m, v)
    ik = row(p.stage_k, v)
    ir = row(p.stage_r, v)
    # pw layout: [0, ns) diagonal, [ns, 2ns) super-diagonal, [2ns, 3ns) rhs, [3ns, 4ns) result
    for k in range(ns):
        d = a0 * p.stage_m[im, k] + chain_diagonal(p.stage_k, ik, k) + a1 * chain_diagonal(p.stage_r, ir, k)
        rhs = p.stage_m[im, k] * (a0 * s.yp[v, k] + a2 * s.vp[v, k] + s.ap[v, k]) \
            + chain_apply(p.stage_r, ir, s.yp, a1, s.vp, f64(1.0), v, k)
        if k == 0:
            d = d + kc
            rhs = rhs + kc * s.pw[v, 3 * ns] - fc
        if k == ns - 1:
            rhs = rhs + uplift
        s.pw[v, k] = d
        if k + 1 < ns:
            s.pw[v, ns + k] = chain_upper(p.stage_k, ik, k) + a1 * chain_upper(p.stage_r, ir, k)
        s.pw[v, 2 * ns + k] = rhs
    # Thomas algorithm (symmetric tridiagonal), result into [3ns, 4ns)
    for k in range(1, ns):
        w = s.pw[v, ns + k - 1] / s.pw[v, k - 1]
        s.pw[v, k] = s.pw[v, k] - w * s.pw[v, ns + k - 1]
        s.pw[v, 2 * ns + k] = s.pw[v, 2 * ns + k] - w * s.pw[v, 2 * ns + k - 1]
    change = f64(0.0)
    nxt = f64(0.0)
    for kk in range(ns):
        k = ns - 1 - kk
        y = s.pw[v, 2 * ns + k]
        if k + 1 < ns:
            y = y - s.pw[v, ns + k] * nxt
        y = y / s.pw[v, k]
        change = wp.max(change, wp.abs(y - s.pw[v, 3 * ns + k]))
        s.pw[v, 3 * ns + k] = y
        nxt = y
    return change


@wp.func
def dropper_residual(m: Model, p: Params, v: int, x: wp.array2d(dtype=f64), q: wp.array2d(dtype=f64),
                     k_lin: f64) -> f64:
    """Largest difference [N] between the droppers' nonlinear load at displacement x and the
    one in q (written by add_dropper_loads for the previous iterate): the droppers' part of the
    residual. Read at the MW dofs, which the contact load never touches."""
    kd = p.k_d[v % p.k_d.shape[0]]
    ie = row(p.e0, v)
    worst = f64(0.0)
    for d in range(m.dropper_node.shape[0]):
        i = 4 * m.dropper_node[d]
        el = x[v, i + 2] - x[v, i]
        df = dropper_tension_change(kd, p.e0[ie, d], el) - k_lin * el
        worst = wp.max(worst, wp.abs(df + q[v, i + 2]))
    return worst


@wp.func
def clear_loads(m: Model, s: State, v: int, q: wp.array2d(dtype=f64)):
    """Zero the dofs that add_dropper_loads and add_contact_load wrote to."""
    for d in range(m.dropper_node.shape[0]):
        i = 4 * m.dropper_node[d]
        q[v, i] = f64(0.0)
        q[v, i + 2] = f64(0.0)
    i0 = 4 * s.elem[v]
    q[v, i0] = f64(0.0)
    q[v, i0 + 1] = f64(0.0)
    q[v, i0 + 4] = f64(0.0)
    q[v, i0 + 5] = f64(0.0)


@wp.func
def contact_at_iterate(m: Model, p: Params, s: State, v: int, xp: f64) -> f64:
    """Contact force [N] of the current iterate: catenary s.w, head position s.pw[v, 3 ns]."""
    ns = s.yp.shape[1]
    y_head = s.yp[v, 0]
    s.yp[v, 0] = s.pw[v, 3 * ns]
    fc = contact_at(m, p, s, v, s.w, xp)
    s.yp[v, 0] = y_head
    return fc


@wp.kernel
def newmark_steps(m: Model, p: Params, s: State, r: Record, band: wp.array3d(dtype=f64),
                  g: wp.array2d(dtype=f64), q: wp.array2d(dtype=f64), v0: int, step0: int, nsteps: int,
                  dt: f64, tol_w: f64, tol_th: f64, tol_f: f64, max_iter: int):
    """Advance variants v0 + tid by up to `nsteps` Newmark steps of size dt [s].

    Work arrays: g holds L^-1 of the right-hand side, q the iteration's dropper and contact
    loads (zero elsewhere, cleared after use). Tolerances: tol_w [m], tol_th [rad], tol_f [N]."""
    v = v0 + wp.tid()
    if s.status[v] & STATUS_DIVERGED != 0:
        return
    nel = m.x.shape[0] - 1
    ndof = 4 * (nel + 1)
    ns = s.yp.shape[1]
    it = row(p.tension, v)
    ir = row(p.density, v)
    ib = row(p.bending, v)
    ipm = row(p.point_mass, v)
    fb = v % band.shape[0]
    speed = p.speed[v % p.speed.shape[0]]
    uplift = p.uplift[v % p.uplift.shape[0]]
    kc = p.k_c[v % p.k_c.shape[0]]
    kd = p.k_d[v % p.k_d.shape[0]]
    a0 = f64(4.0) / (dt * dt)
    a1 = f64(2.0) / dt
    a2 = f64(4.0) / dt
    # rhs = M (a0 u + a2 v + a) + C (a1 u + v), C = alpha M + beta K
    cm_u = a0 + p.alpha * a1
    cm_v = a2 + p.alpha
    ck_u = p.beta * a1
    ck_v = p.beta
    last = wp.min(step0 + nsteps, s.nsteps[v])
    for step in range(step0, last):
        xp = p.x0 + speed * f64(step + 1) * dt
        for i in range(ndof):
            s.f[v, i] = p.point_mass[ipm, i] * (cm_u * s.u[v, i] + cm_v * s.v[v, i] + s.a[v, i])
            s.w[v, i] = s.u[v, i] + dt * s.v[v, i] + f64(0.25) * dt * dt * s.a[v, i]
        for e in range(nel):
            element_rhs(m, s, v, e, 0, p.density[ir, 0], p.bending[ib, 0], p.tension[it, 0], cm_u, cm_v, ck_u, ck_v)
            element_rhs(m, s, v, e, 1, p.density[ir, 1], p.bending[ib, 1], p.tension[it, 1], cm_u, cm_v, ck_u, ck_v)
        if p.k_sa > f64(0.0) and p.beta > f64(0.0):  # the restraint's share of C = beta K
            for k in range(m.mast_node.shape[0]):
                i = 4 * m.mast_node[k]
                s.f[v, i] = s.f[v, i] - steady_arm_force(p.k_sa, ck_u * s.u[v, i] + ck_v * s.v[v, i])
        for k in range(m.fixed_dof.shape[0]):
            s.f[v, m.fixed_dof[k]] = f64(0.0)
        for k in range(ns):
            s.pw[v, 3 * ns + k] = s.yp[v, k] + dt * s.vp[v, k] + f64(0.25) * dt * dt * s.ap[v, k]
        niter = int(0)
        converged = int(0)
        while niter < max_iter and converged == 0:
            niter += 1
            fc_cat = contact_at_iterate(m, p, s, v, xp)
            add_dropper_loads(m, p, v, s.w, q, kd)
            add_contact_load(m, s, v, q, xp, fc_cat)
            ldlt_forward(band, fb, s.f, q, g, v)
            change = ldlt_backward_update(band, fb, g, s.w, v)
            # pantograph with the contact force of the updated catenary
            fc_pan = contact_at_iterate(m, p, s, v, xp)
            head_old = s.pw[v, 3 * ns]
            change_p = pantograph_solve(p, s, v, a0, a1, a2, kc, fc_pan, uplift)
            # residual at the new iterate: its nonlinear forces against those it was solved with
            # (the catenary with fc_cat, the head with fc_pan linearised by kc about head_old)
            fc_new = contact_at_iterate(m, p, s, v, xp)
            res_head = fc_new - fc_pan - kc * (s.pw[v, 3 * ns] - head_old)
            res = wp.max(dropper_residual(m, p, v, s.w, q, kd),
                         wp.max(wp.abs(fc_new - fc_cat), wp.abs(res_head)))
            clear_loads(m, s, v, q)
            if wp.max(change[0], change_p) <= tol_w and change[1] <= tol_th and res <= tol_f:
                converged = 1
        if converged == 0:
            s.status[v] = s.status[v] | STATUS_NOT_CONVERGED
            if s.bad_step[v] < 0:
                s.bad_step[v] = step
        s.max_iter[v] = wp.max(s.max_iter[v], niter)
        for i in range(ndof):
            du = s.w[v, i] - s.u[v, i]
            an = a0 * (du - dt * s.v[v, i]) - s.a[v, i]
            s.v[v, i] = a1 * du - s.v[v, i]
            s.a[v, i] = an
            s.u[v, i] = s.w[v, i]
        for k in range(ns):
            dy = s.pw[v, 3 * ns + k] - s.yp[v, k]
            an = a0 * (dy - dt * s.vp[v, k]) - s.ap[v, k]
            s.vp[v, k] = a1 * dy - s.vp[v, k]
            s.ap[v, k] = an
            s.yp[v, k] = s.pw[v, 3 * ns + k]
        fc = contact_at(m, p, s, v, s.u, xp)
        record_step(m, p, s, r, v, step, xp, fc)
        if s.status[v] & STATUS_DIVERGED != 0:
            return
