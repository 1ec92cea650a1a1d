"""Explicit central-difference driver (lumped HRZ mass), one thread per variant.

Leapfrog form: a_n = M^-1 (f(u_n, v_{n-1/2})) - alpha v_{n-1/2}; v_{n+1/2} = v_{n-1/2} + dt a_n;
u_{n+1} = u_n + dt v_{n+1/2}. Stiffness-proportional damping enters as K (u + beta v).
"""

import warp as wp

from .elements import beam_apply_stiffness, chain_apply, steady_arm_force
from .shared import add_contact_load, add_dropper_loads, contact_at, record_step, row
from .structs import STATUS_DIVERGED, Model, Params, Record, State

f64 = wp.float64


@wp.func
def beam_forces(m: Model, s: State, v: int, e: int, wire: int, EI: f64, T: f64, beta: f64):
    """Subtract K_e (u + beta v) of element e of `wire` from s.f[v]."""
    i0 = 4 * e + 2 * wire
    ue = wp.vec4d(s.u[v, i0] + beta * s.v[v, i0], s.u[v, i0 + 1] + beta * s.v[v, i0 + 1],
                  s.u[v, i0 + 4] + beta * s.v[v, i0 + 4], s.u[v, i0 + 5] + beta * s.v[v, i0 + 5])
    fe = beam_apply_stiffness(m.x[e + 1] - m.x[e], EI, T, ue)
    s.f[v, i0] = s.f[v, i0] - fe[0]
    s.f[v, i0 + 1] = s.f[v, i0 + 1] - fe[1]
    s.f[v, i0 + 4] = s.f[v, i0 + 4] - fe[2]
    s.f[v, i0 + 5] = s.f[v, i0 + 5] - fe[3]


@wp.kernel
def explicit_steps(m: Model, p: Params, s: State, r: Record, v0: int, step0: int, nsteps: int, dt: f64):
    """Advance variants v0 + tid by up to `nsteps` steps of size dt [s] from step `step0`."""
    v = v0 + wp.tid()
    if s.status[v] & STATUS_DIVERGED != 0:
        return
    nel = m.x.shape[0] - 1
    ndof = 4 * (nel + 1)
    ns = s.yp.shape[1]
    it = row(p.tension, v)
    T_cw = p.tension[it, 0]
    T_mw = p.tension[it, 1]
    ib = row(p.bending, v)
    EI_cw = p.bending[ib, 0]
    EI_mw = p.bending[ib, 1]
    im = row(p.lumped_mass, v)
    ipm = row(p.stage_m, v)
    ipk = row(p.stage_k, v)
    ipr = row(p.stage_r, v)
    speed = p.speed[v % p.speed.shape[0]]
    uplift = p.uplift[v % p.uplift.shape[0]]
    last = wp.min(step0 + nsteps, s.nsteps[v])
    for step in range(step0, last):
        xp = p.x0 + speed * f64(step) * dt
        for i in range(ndof):
            s.f[v, i] = f64(0.0)
        for e in range(nel):
            beam_forces(m, s, v, e, 0, EI_cw, T_cw, p.beta)
            beam_forces(m, s, v, e, 1, EI_mw, T_mw, p.beta)
        if p.k_sa > f64(0.0):
            for k in range(m.mast_node.shape[0]):
                i = 4 * m.mast_node[k]
                s.f[v, i] = s.f[v, i] + steady_arm_force(p.k_sa, s.u[v, i] + p.beta * s.v[v, i])
        add_dropper_loads(m, p, v, s.u, s.f, f64(0.0))
        fc = contact_at(m, p, s, v, s.u, xp)
        add_contact_load(m, s, v, s.f, xp, fc)
        # pantograph: the chain's springs and dampers, the contact force on the head, the
        # uplift on the last stage
        for k in range(ns):
            fk = -chain_apply(p.stage_k, ipk, s.yp, f64(1.0), s.vp, f64(0.0), v, k) \
                - chain_apply(p.stage_r, ipr, s.yp, f64(0.0), s.vp, f64(1.0), v, k)
            if k == 0:
                fk = fk - fc
            if k == ns - 1:
                fk = fk + uplift
            s.ap[v, k] = fk / p.stage_m[ipm, k]
        for k in range(ns):
            s.vp[v, k] = s.vp[v, k] + dt * s.ap[v, k]
            s.yp[v, k] = s.yp[v, k] + dt * s.vp[v, k]
        for i in range(ndof):
            if m.fixed[i] == 0:
                acc = s.f[v, i] / p.lumped_mass[im, i] - p.alpha * s.v[v, i]
                s.v[v, i] = s.v[v, i] + dt * acc
                s.u[v, i] = s.u[v, i] + dt * s.v[v, i]
        record_step(m, p, s, r, v, step, xp, fc)
        if s.status[v] & STATUS_DIVERGED != 0:
            return
