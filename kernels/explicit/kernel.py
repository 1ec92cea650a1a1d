"""Explicit central-difference driver (lumped HRZ mass), one thread per pack of `lanes`
variants of one matrix group.

Leapfrog form: a_n = M^-1 (f(u_n, v_{n-1/2})) - alpha v_{n-1/2}; v_{n+1/2} = v_{n-1/2} + dt a_n;
u_{n+1} = u_n + dt v_{n+1/2}. Stiffness-proportional damping enters as K (u + beta v).

One pass over the mesh per step, node by node, shared by the lanes of a pack: the beam and
steady-arm forces of the node's four rows from the six nonzero entries of each assembled band
row of K (the wires are coupled only by the droppers, so a row of wire c acts on c's
deflection and rotation at the nodes before, at and after it) on a sliding window of the old
state, the droppers' (computed from the old state before the pass) at their node, and the
node updated as soon as its forces are complete. The contact force of each lane (also from
the old state before the pass) acts on the four dofs of that lane's element; since the update
is linear in the force it is added after the pass, lane by lane: v += dt F / m, u += dt^2 F / m.
"""

import functools

import warp as wp

from ..common.elements import (
    chain_apply,
    chain_reaches,
    contact_force,
    dropper_tension_change,
    hermite,
    irregularity,
    locate,
    locate_in,
)
from ..common.lanes import lane_add, lane_get, wire_row
from ..common.recorder import record_contact, record_step
from ..common.structs import CPU_OPTIONS, STATUS_DIVERGED, Model, Params, Record, State

f64 = wp.float64


@functools.cache
def explicit_kernel(lanes: int, damped: bool = True, sections: int = 1):
    """The explicit kernel and its pack-state struct for packs of `lanes` variants; `damped`
    False (alpha = beta = 0) drops the Rayleigh terms: the pass reads no velocity ahead of its
    row and multiplies none by 1 - dt alpha (the same result: u + 0 v == u, 1 v == v).
    `sections`: the line's tension sections; each pantograph has a contact with each section's
    CW (contact k: pantograph k // sections on section k % sections), its head pushed down by
    their sum; a contact whose section does not reach the pantograph carries nothing."""
    vec = wp.types.vector(length=lanes, dtype=f64)

    @wp.struct
    class Pack:
        """Catenary state of the packs, neighbouring variants side by side in a vector."""

        u: wp.array2d(dtype=vec)
        """Displacement from step 1 [m, rad], shape (npack, ndof + 5) (five zero rows past the
        end, so the pass needs no end test)."""
        v: wp.array2d(dtype=vec)
        """Velocity (at the half step) [m/s, rad/s], shape (npack, ndof + 5)."""
        e0: wp.array2d(dtype=vec)
        """Step-1 dropper elongations of the lanes [m], shape (npack, ndropper)."""
        group: wp.array(dtype=int)
        """Matrix group of each pack (all its lanes share it), shape (npack,)."""
        nsteps: wp.array(dtype=int)
        """Steps of the pack's longest run, shape (npack,)."""
        fc: wp.array2d(dtype=f64)
        """Work: each lane's force of each contact in the step [N], shape (nslot, npanto nsection)."""
        fd: wp.array2d(dtype=vec)
        """Work: slot 0 zero, slot d + 1 dropper d's force change of the step [N], shape
        (npack, 1 + ndropper)."""
        gain: wp.array2d(dtype=f64)
        """dt / m_i, the step over the HRZ-lumped diagonal mass incl. point masses [s/kg,
        s/(kg m^2)], 0 on the held dofs, shape (ngroup, ndof)."""
        stiffness: wp.array3d(dtype=f64)
        """The nonzero band entries of each row of K (beam and steady arm): on row i of wire c at
        node n, the entries of the deflection and rotation of c at nodes n - 1, n, n + 1 [N/m, N,
        N m] (the wires are coupled only by the droppers), shape (ngroup, ndof, 6)."""
        drop_slot: wp.array(dtype=int)
        """1 + the dropper at each node, 0 where none, shape (nnode,)."""

    @wp.func
    def dropper_change(kd: f64, e0: vec, s: vec) -> vec:
        """The dropper law's force change (elements.dropper_tension_change), lane by lane."""
        out = vec()
        for l in range(lanes):
            out[l] = dropper_tension_change(kd, e0[l], s[l])
        return out

    @wp.func
    def window(ps: Pack, pk: int, i: int, beta: f64) -> vec:
        """The state the stiffness acts on at row i: u + beta v (u when undamped)."""
        if wp.static(damped):
            return ps.u[pk, i] + beta * ps.v[pk, i]
        return ps.u[pk, i]

    @wp.func
    def advance(p: Params, ps: Pack, pk: int, grp: int, i: int, f: vec, decay: f64, dt: f64):
        """Row i from its force f: v += dt (f / m - alpha v) as (1 - dt alpha) v + (dt / m) f (two
        operations after the force; the held dofs have dt / m = 0, so they stay at rest), u += dt v."""
        vi = ps.v[pk, i]
        if wp.static(damped):
            vi = decay * vi
        vi = vi + ps.gain[grp, i] * f
        ps.v[pk, i] = vi
        ps.u[pk, i] = ps.u[pk, i] + dt * vi

    @wp.func
    def cw_height(m: Model, p: Params, ps: Pack, pk: int, l: int, v: int, e: int, n: wp.vec4d) -> f64:
        """CW height (step 1 plus displacement) at the shapes n of element e, lane l."""
        i0 = 4 * e
        iy = p.s1[v]
        return (
            n[0] * (p.y1[iy, i0] + lane_get(ps.u, pk, i0, l))
            + n[1] * (p.y1[iy, i0 + 1] + lane_get(ps.u, pk, i0 + 1, l))
            + n[2] * (p.y1[iy, i0 + 4] + lane_get(ps.u, pk, i0 + 4, l))
            + n[3] * (p.y1[iy, i0 + 5] + lane_get(ps.u, pk, i0 + 5, l))
        )

    @wp.kernel(module="unique", enable_backward=False, module_options=CPU_OPTIONS)
    def explicit_steps(
        m: Model, p: Params, s: State, ps: Pack, r: Record, pack0: int, step0: int, nsteps: int, dt: f64
    ):
        """Advance packs pack0 + tid by up to `nsteps` steps of size dt [s] from step `step0`."""
        pk = pack0 + wp.tid()
        grp = ps.group[pk]
        nnode = m.x.shape[0]
        npanto = m.panto_offset.shape[0]
        beta = p.beta
        decay = f64(1.0) - dt * p.alpha
        zero = vec()
        last = wp.min(step0 + nsteps, ps.nsteps[pk])
        for step in range(step0, last):
            # contact force of every lane and pantograph from the old state
            for l in range(lanes):
                v = pk * lanes + l
                speed = p.speed[v % p.speed.shape[0]]
                if wp.static(sections == 1):  # a contact a pantograph, always on the line's wire
                    for q in range(npanto):
                        xp = (p.x0 - m.panto_offset[q]) + speed * f64(step) * dt
                        e = locate(m.x, s.elem[v, q], xp)
                        s.elem[v, q] = e
                        h = m.x[e + 1] - m.x[e]
                        n = hermite((xp - m.x[e]) / h, h)
                        cw = cw_height(m, p, ps, pk, l, v, e, n) + irregularity(p.irr, v % p.irr.shape[0], xp)
                        ps.fc[v, q] = contact_force(p.k_c[v % p.k_c.shape[0], q], s.yp[v, m.panto_first[q]] - cw)
                else:
                    for k in range(npanto * wp.static(sections)):  # contact k: pantograph q on section c
                        q = k // wp.static(sections)
                        c = k % wp.static(sections)
                        xp = (p.x0 - m.panto_offset[q]) + speed * f64(step) * dt
                        fk = f64(0.0)
                        if chain_reaches(m.x, m.chain_first, c, xp) != 0:
                            e = locate_in(m.x, s.elem[v, k], xp, m.chain_first[c + 1] - 2)
                            s.elem[v, k] = e
                            h = m.x[e + 1] - m.x[e]
                            n = hermite((xp - m.x[e]) / h, h)
                            cw = cw_height(m, p, ps, pk, l, v, e, n) + irregularity(p.irr, v % p.irr.shape[0], xp)
                            fk = contact_force(p.k_c[v % p.k_c.shape[0], q], s.yp[v, m.panto_first[q]] - cw)
                        ps.fc[v, k] = fk
            # the droppers' force changes from the old state (their rows are still unvisited): slot
            # d + 1 of fd, added to the CW row of their node and taken from its MW row
            for d in range(m.dropper_node.shape[0]):
                node = m.dropper_node[d]
                el = ps.u[pk, 4 * node + 2] - ps.u[pk, 4 * node]
                ps.fd[pk, d + 1] = dropper_change(p.k_d[grp, d], ps.e0[pk, d], el)
            # one pass, node by node: the beam and steady-arm force of each of the node's four rows
            # (CW w, CW rotation, MW w, MW rotation) from the old z = u + beta v of the same wire at
            # the nodes before (a), at (b) and after (c) it, plus the dropper at the node (slot 0 of fd
            # is zero); the node updated as soon as its forces are complete. The while loop (not
            # range()) lets the compiler drop the arrays' negative-index wrap.
            cwa = zero
            cta = zero
            mwa = zero
            mta = zero
            cwb = window(ps, pk, 0, beta)
            ctb = window(ps, pk, 1, beta)
            mwb = window(ps, pk, 2, beta)
            mtb = window(ps, pk, 3, beta)
            node = int(0)
            while node < nnode:
                i = 4 * node
                cwc = window(ps, pk, i + 4, beta)  # zero rows past the end
                ctc = window(ps, pk, i + 5, beta)
                mwc = window(ps, pk, i + 6, beta)
                mtc = window(ps, pk, i + 7, beta)
                fd = ps.fd[pk, ps.drop_slot[node]]
                advance(p, ps, pk, grp, i, fd - wire_row(ps.stiffness, grp, i, cwa, cta, cwb, ctb, cwc, ctc), decay, dt)
                advance(
                    p, ps, pk, grp, i + 1, -wire_row(ps.stiffness, grp, i + 1, cwa, cta, cwb, ctb, cwc, ctc), decay, dt
                )
                advance(
                    p,
                    ps,
                    pk,
                    grp,
                    i + 2,
                    -wire_row(ps.stiffness, grp, i + 2, mwa, mta, mwb, mtb, mwc, mtc) - fd,
                    decay,
                    dt,
                )
                advance(
                    p, ps, pk, grp, i + 3, -wire_row(ps.stiffness, grp, i + 3, mwa, mta, mwb, mtb, mwc, mtc), decay, dt
                )
                cwa = cwb
                cta = ctb
                mwa = mwb
                mta = mtb
                cwb = cwc
                ctb = ctc
                mwb = mwc
                mtb = mtc
                node += 1
            # lane by lane: each contact on the catenary and its head, the pantographs, the recorder
            for l in range(lanes):
                v = pk * lanes + l
                speed = p.speed[v % p.speed.shape[0]]
                for k in range(npanto * wp.static(sections)):
                    fc = ps.fc[v, k]
                    e = s.elem[v, k]
                    if fc != f64(0.0):
                        h = m.x[e + 1] - m.x[e]
                        xp = (p.x0 - m.panto_offset[k // wp.static(sections)]) + speed * f64(step) * dt
                        n = hermite((xp - m.x[e]) / h, h)
                        for j in range(4):
                            i = 4 * e + j + 2 * (j // 2)
                            if m.fixed[i] == 0:
                                dv = ps.gain[grp, i] * fc * n[j]
                                lane_add(ps.v, pk, i, l, dv)
                                lane_add(ps.u, pk, i, l, dt * dv)
                if step < s.nsteps[v] and (s.status[v] & STATUS_DIVERGED) == 0:
                    ipm = v % p.stage_m.shape[0]
                    ipk = v % p.stage_k.shape[0]
                    ipr = v % p.stage_r.shape[0]
                    iu = v % p.uplift.shape[0]
                    for q in range(npanto):
                        k0 = m.panto_first[q]
                        k1 = m.panto_first[q + 1]
                        for k in range(k0, k1):
                            fk = -chain_apply(
                                p.stage_k, ipk, s.yp, f64(1.0), s.vp, f64(0.0), v, k, k0, k1
                            ) - chain_apply(p.stage_r, ipr, s.yp, f64(0.0), s.vp, f64(1.0), v, k, k0, k1)
                            if k == k0:
                                for c in range(wp.static(sections)):
                                    fk = fk - ps.fc[v, q * wp.static(sections) + c]
                            if k == k1 - 1:
                                fk = fk + p.uplift[iu, q]
                            s.ap[v, k] = fk / p.stage_m[ipm, k]
                    for k in range(s.yp.shape[1]):
                        s.vp[v, k] = s.vp[v, k] + dt * s.ap[v, k]
                        s.yp[v, k] = s.yp[v, k] + dt * s.vp[v, k]
                    for q in range(npanto):
                        xq = (p.x0 - m.panto_offset[q]) + speed * f64(step) * dt
                        fq = ps.fc[v, q * wp.static(sections)]
                        for c in range(1, wp.static(sections)):
                            fq = fq + ps.fc[v, q * wp.static(sections) + c]
                        if wp.static(sections > 1):
                            j = step // r.every
                            if j < r.wire.shape[2]:
                                for c in range(wp.static(sections)):
                                    kq = q * wp.static(sections) + c
                                    r.wire[v, kq, j] = r.wire[v, kq, j] + ps.fc[v, kq]
                        record_contact(p, s, v, q, xq, fq)
                    record_step(m, s, r, ps.u, pk, l, v, step)

    return vec, Pack, explicit_steps
