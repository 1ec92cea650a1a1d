"""Newmark average-acceleration driver (beta 1/4, gamma 1/2, consistent mass), one thread
per pack of `lanes` variants of one matrix group.

The state is two vectors: the displacement u_n and its increment d_n = u_n - u_(n-1). For
average acceleration the Newmark recursion is the three-level form (docs/model.md §5.4.2)

    A (u_(n+1) + 2 u_n + u_(n-1)) = 4 a0 M u_n + 2 a1 C (u_n + u_(n-1)) + F_(n+1) + 2 F_n + F_(n-1),

A = K + K_d + a0 M + a1 C, K_d the stiffness of all droppers taut, F_k = sum_j c_j q_j + f_c n
the nonlinear loads of step k: c_j the correction of dropper j when it is slack (load vector
q_j = e_cw - e_mw at its node), f_c the contact force and n the CW shape vector at the
pantograph. Velocity and acceleration drop out; a step reads u (and d when damped) once and
writes u and d once. The linear part is one pass over the mesh each way, shared by the lanes
of a pack:

1. right-hand side r = M (cm_u u + cm_d d) + K_C (ck_u u + ck_d d) from the assembled rows of
   M and K, node by node (each row's six entries on its own wire's dofs at the nodes before,
   at and after its node: the wires are coupled only by the droppers), fused with the forward
   substitution y = L^-1 r (the factor has the full band: A holds the taut droppers);
2. backward substitution w0 = L^-T D^-1 y, fused with u_(n+1) = w0 - 3 u_n + d_n,
   d_(n+1) = w0 - 4 u_n + d_n (the prediction with no nonlinear load).

The nonlinear part lives on a small set of unknowns, resolved lane by lane. The loads of
steps n and n-1 enter through their responses: each dropper's response t_j = A^-1 q_j is
stored on a window of nodes per matrix group, with the couplings G_ij = q_i^T t_j between
droppers, and the contact's response z = A^-1 n is solved on a window with the factor each
step and kept for two steps. Their influence on the wires is local (the matrix is dominated
by a0 M, so A^-1 decays geometrically away from a load), so the windows are short. Then
dropper by dropper and then the contact, each unknown of step n+1 is solved exactly on its
piecewise-linear law given the others (nonsmooth Gauss-Seidel, which contracts by k G ~ 1e-3
per sweep). A sweep is accepted when no force changed by more than `tol_f` [N] and no
displacement it moves at its own dofs by more than `tol_w` [m]. Then sum_j c_j t_j + f_c z
is added to u and d on the windows. A step that reaches `max_iter` sweeps keeps its last
iterate, sets STATUS_NOT_CONVERGED and records its index in Pack.bad_step.

At step 0 the run is at rest in the step-2 equilibrium: u_(-1) = u_0 and F_(-1) = F_0, the
static corrections and contact forces, which is Newmark's start from v = a = 0.
"""

import functools

import warp as wp

from ..common.elements import (
    chain_apply,
    chain_diagonal,
    chain_reaches,
    chain_upper,
    contact_force,
    dropper_correction_solve,
    hermite,
    irregularity,
    locate_in,
)
from ..common.lanes import lane_add, lane_get, wire_row, wire_row_lanes
from ..common.recorder import record_contact, record_step
from ..common.structs import CPU_OPTIONS, STATUS_DIVERGED, STATUS_NOT_CONVERGED, Model, Params, Record, State

f64 = wp.float64


@wp.struct
class Influence:
    """Per matrix group: the factor and the local responses of the droppers."""

    band: wp.array3d(dtype=f64)
    """LDL^T factor of K + K_d + a0 M + a1 C: band[g, i, 0] = 1/D_i, band[g, i, j] = L[i, i - j];
    five zero rows past the end, shape (ngroup, ndof + 5, 6)."""
    window: wp.array(dtype=int)
    """Half-width W of the group's response windows [nodes], shape (ngroup,)."""
    t: wp.array3d(dtype=f64)
    """t_j = A^-1 q_j on nodes node_j - W .. node_j + W (4 dofs each) [m/N],
    shape (ngroup, ndropper, >= 4 (2 W + 1))."""
    reach: wp.array(dtype=int)
    """Droppers i with |i - j| <= R can couple: G has 2 R + 1 diagonals, shape (ngroup,)."""
    g: wp.array3d(dtype=f64)
    """G[g, j, k] = q_(j - R + k)^T t_j [m/N], shape (ngroup, ndropper, >= 2 R + 1)."""
    mass: wp.array3d(dtype=f64)
    """The distinct wire rows of the consistent mass with the point masses: the six entries of
    row i of group g on its wire's dofs at the nodes before, at and after its node
    (influence.wire_rows) are mass[g, mass_row[g, i]], zero rows on the held dofs [kg, kg m,
    kg m^2], shape (ngroup, distinct rows, 6) (influence.row_table)."""
    mass_row: wp.array2d(dtype=int)
    """Index of each dof's mass row in `mass`, shape (ngroup, ndof)."""
    stiffness: wp.array3d(dtype=f64)
    """The same for K (beam and steady arm, for C = alpha M + beta K) [N/m, N, N m], shape
    (ngroup, distinct rows, 6), or (1, 1, 6) when beta = 0."""
    stiffness_row: wp.array2d(dtype=int)
    """Index of each dof's stiffness row in `stiffness`, shape (ngroup, ndof) or (1, 1)."""


@wp.func
def first_dropper(m: Model, node: int) -> int:
    """Index of the first dropper at `node` or beyond (nd if none): binary search of the
    droppers' nodes, which ascend."""
    lo = int(0)
    hi = m.dropper_node.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if m.dropper_node[mid] < node:
            lo = mid + 1
        else:
            hi = mid
    return lo


MIXED_FACTOR = 1
"""Mixed packs whose lanes share the mass matrix (their groups differ in tension or dropper
stiffness only): each lane's own factor, the pack group's mass rows."""
MIXED_ALL = 2
"""Mixed packs: each lane's own factor and mass rows."""


@functools.cache
def newmark_kernel(lanes: int, damped: bool = False, mixed: int = 0, pantographs: int = 1, sections: int = 1):
    """The Newmark kernel and its pack-state struct for packs of `lanes` variants; `damped`:
    with the stiffness-proportional damping term (beta > 0) in the right-hand side; `mixed`
    (MIXED_FACTOR, MIXED_ALL): the lanes of a pack may belong to different matrix groups, so
    the passes read each lane's own factor (and mass rows) from the pack's interleaved copies
    (Pack.band, Pack.mass) instead of the group's shared ones (the same arithmetic per lane;
    undamped only). `pantographs`: the train's size, a constant of the kernel, so that the
    local solve's loops over the contacts compile to straight code (with the count read at run
    time, one pantograph ran 18 % slower than this). `sections`: the line's tension sections;
    each pantograph has a contact with each section's CW (contact k: pantograph k // sections,
    section k % sections), resolved as an unknown of its own, and its head moves under their
    sum; a contact whose section does not reach the pantograph carries nothing."""
    vec = wp.types.vector(length=lanes, dtype=f64)
    contacts = pantographs * sections
    if mixed and damped:
        raise ValueError("mixed packs are built for undamped (beta = 0) designs only")
    own_mass = mixed == MIXED_ALL

    @wp.struct
    class Pack:
        """Catenary state of the packs, neighbouring variants side by side in a vector."""

        u: wp.array2d(dtype=vec)
        """Displacement from step 1 [m, rad], shape (npack, ndof + 5) (five zero rows past the
        end, so the passes need no end test)."""
        d: wp.array2d(dtype=vec)
        """Increment of the last step, u_n - u_(n-1) [m, rad], shape (npack, ndof + 5)."""
        y: wp.array2d(dtype=vec)
        """Work: the forward-substituted right-hand side y = L^-1 r, shape (npack, ndof + 5)."""
        group: wp.array(dtype=int)
        """Matrix group of each pack (all its lanes share it unless mixed), shape (npack,)."""
        lane_group: wp.array(dtype=int)
        """Matrix group of each lane, shape (npack * lanes,)."""
        band: wp.array3d(dtype=vec)
        """Mixed packs: each lane's factor rows (as Influence.band), shape (npack, ndof + 5, 6);
        otherwise (1, 1, 1)."""
        mass: wp.array3d(dtype=vec)
        """MIXED_ALL: each lane's mass wire rows (as Influence.mass), shape (npack, ndof, 6);
        otherwise (1, 1, 1)."""
        nsteps: wp.array(dtype=int)
        """Steps of the pack's longest run, shape (npack,)."""
        s0: wp.array2d(dtype=f64)
        """Work: dropper elongations at w0 [m], shape (nslot, ndropper)."""
        c: wp.array2d(dtype=f64)
        """Dropper corrections [N] of the last two steps: step k's at (k % 2) ndropper + j,
        shape (nslot, 2 ndropper)."""
        h: wp.array2d(dtype=f64)
        """Work: n_q^T t_j, the CW under contact q per unit c_j [m/N], at q ndropper + j,
        shape (nslot, ncontact ndropper) (ncontact = npanto nsection; one section: a contact a
        pantograph)."""
        z: wp.array2d(dtype=f64)
        """Each contact's window, 3 nz entries a contact: the forward values, then the responses
        z = A^-1 n of the last two steps (step k's at (1 + k % 2) nz); shape (nslot, ncontact 3 nz)."""
        hf: wp.array2d(dtype=f64)
        """Each contact's force [N] and its window's first dof over the last two steps: step k's
        at 4 q + 2 (k % 2), shape (nslot, 4 ncontact)."""
        pc: wp.array2d(dtype=f64)
        """Work, 7 a contact: n^T z (its own), the CW there with no contact and dropper
        corrections, its pantograph's head with no contact force, the head per unit contact
        force, the contact force, the window's first dof (-1: its section out of reach), the
        wire's irregularity r(x) there; shape (nslot, 7 ncontact)."""
        gq: wp.array2d(dtype=f64)
        """Work: n_q^T z_r, the CW under contact q per unit force of contact r (0 where their
        windows do not meet), at q ncontact + r, shape (nslot, ncontact^2)."""
        near: wp.array2d(dtype=int)
        """Work: the droppers whose windows hold contact q's element (the only ones with
        n_q^T t_j != 0), indices near[2 q] .. near[2 q + 1] - 1, shape (nslot, 2 ncontact)."""
        stale: wp.array2d(dtype=int)
        """Work: 1 where a dropper's inputs (its neighbours' corrections, the contact forces
        that reach it) changed since the sweep last solved it, shape (nslot, ndropper)."""
        max_iter: wp.array(dtype=int)
        """Most sweeps any step needed, shape (nslot,)."""
        bad_step: wp.array(dtype=int)
        """First step that reached max_iterations unconverged (-1: none), shape (nslot,)."""

    @wp.func
    def take_row(ps: Pack, pk: int, i: int, cm_u: f64, cm_d: f64) -> vec:
        """z_i = cm_u u + cm_d d of row i; d is read only when cm_d != 0 (mass-proportional
        damping), so an undamped step reads one state vector in this pass."""
        if cm_d != f64(0.0):
            return cm_u * ps.u[pk, i] + cm_d * ps.d[pk, i]
        return cm_u * ps.u[pk, i]

    @wp.func
    def mass_row(
        f: Influence, ps: Pack, grp: int, pk: int, i: int, aw: vec, at: vec, bw: vec, bt: vec, cw: vec, ct: vec
    ) -> vec:
        """sum_j M_ij z_j of row i on its wire's six dofs (wire_row): the group's distinct rows, or
        each lane's own (MIXED_ALL)."""
        if wp.static(own_mass):
            return wire_row_lanes(ps.mass, pk, i, aw, at, bw, bt, cw, ct)
        return wire_row(f.mass, grp, f.mass_row[grp, i], aw, at, bw, bt, cw, ct)

    @wp.func
    def forward_row(
        f: Influence, ps: Pack, grp: int, pk: int, i: int, ri: vec, y1: vec, y2: vec, y3: vec, y4: vec, y5: vec
    ) -> vec:
        """y_i = r_i - sum_j L[i, i - j] y_(i-j): the group's factor, or each lane's (mixed);
        summed as a tree, so the rows' chains overlap instead of queueing on one accumulator."""
        if wp.static(mixed != 0):
            older = (wp.cw_mul(ps.band[pk, i, 5], y5) + wp.cw_mul(ps.band[pk, i, 4], y4)) + (
                wp.cw_mul(ps.band[pk, i, 3], y3) + wp.cw_mul(ps.band[pk, i, 2], y2)
            )
            return (ri - older) - wp.cw_mul(ps.band[pk, i, 1], y1)
        older = (f.band[grp, i, 5] * y5 + f.band[grp, i, 4] * y4) + (f.band[grp, i, 3] * y3 + f.band[grp, i, 2] * y2)
        return (ri - older) - f.band[grp, i, 1] * y1

    @wp.func
    def splat(x: f64) -> vec:
        out = vec()
        for l in range(lanes):
            out[l] = x
        return out

    @wp.func
    def contact_shape(m: Model, e: int, xp: f64) -> wp.vec4d:
        """Hermite shapes of the CW at xp in element e, zero on held dofs."""
        h = m.x[e + 1] - m.x[e]
        n = hermite((xp - m.x[e]) / h, h)
        for j in range(4):
            if m.fixed[4 * e + j + 2 * (j // 2)] != 0:
                n[j] = f64(0.0)
        return n

    @wp.func
    def cw_at(m: Model, p: Params, ps: Pack, pk: int, l: int, v: int, e: int, n: wp.vec4d, step1: int, xq: f64) -> f64:
        """n^T u [+ N^T y1 when step1 = 1] at element e of lane l, xq in it: N the element's
        shapes at xq whole on a line of several sections (at a held end of a wire too, where n has
        zeros: its step-1 height counts; its displacement is zero); on one section N = n (the
        pantograph never runs in the line's end elements)."""
        i0 = 4 * e
        out = (
            n[0] * lane_get(ps.u, pk, i0, l)
            + n[1] * lane_get(ps.u, pk, i0 + 1, l)
            + n[2] * lane_get(ps.u, pk, i0 + 4, l)
            + n[3] * lane_get(ps.u, pk, i0 + 5, l)
        )
        if step1 == 1:
            iy = p.s1[v]
            nf = n
            if wp.static(sections > 1):  # an anchor's element may lie under the head
                h = m.x[e + 1] - m.x[e]
                nf = hermite((xq - m.x[e]) / h, h)
            out = (
                out
                + nf[0] * p.y1[iy, i0]
                + nf[1] * p.y1[iy, i0 + 1]
                + nf[2] * p.y1[iy, i0 + 4]
                + nf[3] * p.y1[iy, i0 + 5]
            )
        return out

    @wp.func
    def pantograph_free(p: Params, s: State, v: int, a0: f64, a1: f64, a2: f64, uplift: f64, k0: int, k1: int):
        """Tridiagonal Newmark system of the chain (a0 M + K + a1 C) of the pantograph whose
        stages are k0 .. k1 - 1, in its 4 ns entries of s.pw from b = 4 k0 (ns = k1 - k0): the
        positions with no contact force into s.pw[v, b + 2 ns + k], the response to a unit
        downward force on the head into s.pw[v, b + 3 ns + k] (so y = free - f_c response).
        [b, b + 2 ns): factor."""
        ns = k1 - k0
        b = 4 * k0
        im = v % p.stage_m.shape[0]
        ik = v % p.stage_k.shape[0]
        ir = v % p.stage_r.shape[0]
        for kk in range(ns):
            k = k0 + kk
            d = a0 * p.stage_m[im, k] + chain_diagonal(p.stage_k, ik, k, k0) + a1 * chain_diagonal(p.stage_r, ir, k, k0)
            rhs = p.stage_m[im, k] * (a0 * s.yp[v, k] + a2 * s.vp[v, k] + s.ap[v, k]) + chain_apply(
                p.stage_r, ir, s.yp, a1, s.vp, f64(1.0), v, k, k0, k1
            )
            if kk == ns - 1:
                rhs = rhs + uplift
            s.pw[v, b + kk] = d
            if kk + 1 < ns:
                s.pw[v, b + ns + kk] = chain_upper(p.stage_k, ik, k) + a1 * chain_upper(p.stage_r, ir, k)
            s.pw[v, b + 2 * ns + kk] = rhs
            s.pw[v, b + 3 * ns + kk] = f64(0.0)
        s.pw[v, b + 3 * ns] = f64(1.0)
        for k in range(1, ns):
            w = s.pw[v, b + ns + k - 1] / s.pw[v, b + k - 1]
            s.pw[v, b + k] = s.pw[v, b + k] - w * s.pw[v, b + ns + k - 1]
            s.pw[v, b + 2 * ns + k] = s.pw[v, b + 2 * ns + k] - w * s.pw[v, b + 2 * ns + k - 1]
            s.pw[v, b + 3 * ns + k] = s.pw[v, b + 3 * ns + k] - w * s.pw[v, b + 3 * ns + k - 1]
        for kk in range(ns):
            k = ns - 1 - kk
            y = s.pw[v, b + 2 * ns + k]
            r = s.pw[v, b + 3 * ns + k]
            if k + 1 < ns:
                y = y - s.pw[v, b + ns + k] * s.pw[v, b + 2 * ns + k + 1]
                r = r - s.pw[v, b + ns + k] * s.pw[v, b + 3 * ns + k + 1]
            s.pw[v, b + 2 * ns + k] = y / s.pw[v, b + k]
            s.pw[v, b + 3 * ns + k] = r / s.pw[v, b + k]

    @wp.func
    def contact_window(
        m: Model, f: Influence, ps: Pack, grp: int, v: int, e: int, n: wp.vec4d, zo: int, zf: int
    ) -> int:
        """z = A^-1 n on dofs [rb, rt] into ps.z[v, zf + r - rb] (forward values in
        [zo, zo + nz)); returns rb."""
        ndof = 4 * m.x.shape[0]
        nz = 8 * f.window[grp] + 16
        rb = wp.max(0, 4 * (e - f.window[grp] - 1))
        rt = wp.min(ndof - 1, rb + nz - 1)
        r0 = 4 * e
        for r in range(rb, rt + 1):
            acc = f64(0.0)
            if r >= r0:
                k = r - r0
                if k == 0:
                    acc = n[0]
                elif k == 1:
                    acc = n[1]
                elif k == 4:
                    acc = n[2]
                elif k == 5:
                    acc = n[3]
                for mm in range(1, 6):
                    if r - mm >= r0:
                        acc = acc - f.band[grp, r, mm] * ps.z[v, zo + r - mm - rb]
            ps.z[v, zo + r - rb] = acc
        for rr in range(rt - rb + 1):
            r = rt - rr
            acc = ps.z[v, zo + r - rb] * f.band[grp, r, 0]
            for mm in range(1, 6):
                if r + mm <= rt:
                    acc = acc - f.band[grp, r + mm, mm] * ps.z[v, zf + r + mm - rb]
            ps.z[v, zf + r - rb] = acc
        return rb

    @wp.func
    def add_response(ps: Pack, pk: int, l: int, r: int, dw: f64):
        """Add dw to row r of lane l's displacement and of its increment (a load's response
        moves the step's end, not its start)."""
        lane_add(ps.u, pk, r, l, dw)
        lane_add(ps.d, pk, r, l, dw)

    @wp.func
    def add_dropper(m: Model, f: Influence, ps: Pack, grp: int, pk: int, l: int, d: int, coef: f64):
        """coef t_d: dropper d's response to a load pair of coef [N]."""
        ndof = 4 * m.x.shape[0]
        W = f.window[grp]
        base = 4 * (m.dropper_node[d] - W)
        for k in range(4 * (2 * W + 1)):
            r = base + k
            if r >= 0 and r < ndof:
                add_response(ps, pk, l, r, coef * f.t[grp, d, k])

    @wp.func
    def add_contact(m: Model, f: Influence, ps: Pack, grp: int, pk: int, l: int, v: int, zf: int, rb: int, coef: f64):
        """coef z: the response to a contact force of coef [N] on the window from dof rb whose
        values start at ps.z[v, zf]."""
        ndof = 4 * m.x.shape[0]
        rt = wp.min(ndof - 1, rb + 8 * f.window[grp] + 15)
        for r in range(rb, rt + 1):
            add_response(ps, pk, l, r, coef * ps.z[v, zf + r - rb])

    @wp.func
    def start_loads(m: Model, p: Params, f: Influence, s: State, ps: Pack, pk: int, l: int, v: int):
        """Step 0: the step-2 equilibrium's dropper corrections and contact forces (with their
        responses) as the loads of steps 0 and -1, so that the first step is Newmark's from rest."""
        grp = ps.lane_group[v]
        ncon = wp.static(contacts)
        nd = m.dropper_node.shape[0]
        ikc = v % p.k_c.shape[0]
        ie = p.s1[v]
        zs = ps.z.shape[1] // ncon
        zmax = zs // 3
        for d in range(nd):
            node = m.dropper_node[d]
            el = lane_get(ps.u, pk, 4 * node + 2, l) - lane_get(ps.u, pk, 4 * node, l)
            c0 = dropper_correction_solve(p.k_d[grp, d], p.e0[ie, d], el, f64(0.0))
            ps.c[v, d] = c0
            ps.c[v, nd + d] = c0
        nz = 8 * f.window[grp] + 16
        for q in range(ncon):  # contact q: pantograph qp on section c
            qp = q // wp.static(sections)
            c = q % wp.static(sections)
            xq = p.x0 - m.panto_offset[qp]
            fc = f64(0.0)
            rb = int(0)
            if chain_reaches(m.x, m.chain_first, c, xq) != 0:
                e = locate_in(m.x, s.elem[v, q], xq, m.chain_first[c + 1] - 2)
                n = contact_shape(m, e, xq)
                cw = cw_at(m, p, ps, pk, l, v, e, n, 1, xq) + irregularity(p.irr, v % p.irr.shape[0], xq)
                fc = contact_force(p.k_c[ikc, qp], s.yp[v, m.panto_first[qp]] - cw)
                zo = q * zs
                rb = contact_window(m, f, ps, grp, v, e, n, zo, zo + zmax)
                for k in range(nz):
                    ps.z[v, zo + 2 * zmax + k] = ps.z[v, zo + zmax + k]
            for k in range(2):
                ps.hf[v, 4 * q + 2 * k] = fc
                ps.hf[v, 4 * q + 2 * k + 1] = f64(rb)

    @wp.func
    def resolve(
        m: Model,
        p: Params,
        f: Influence,
        s: State,
        ps: Pack,
        pk: int,
        l: int,
        v: int,
        xp: f64,
        a0: f64,
        a1: f64,
        a2: f64,
        tol_w: f64,
        tol_f: f64,
        max_iter: int,
        step: int,
    ) -> int:
        """Step `step` + 1 of lane l, the first pantograph at xp (see the module docstring): the
        loads of steps `step` (twice) and `step` - 1 on the prediction, then the droppers and the
        contacts at the step's end; applies their responses to (u, d) and the pantograph updates.
        Returns the sweeps (negative when not converged)."""
        grp = ps.lane_group[v]
        npanto = wp.static(pantographs)
        ncon = wp.static(contacts)
        nsec = wp.static(sections)
        nd = m.dropper_node.shape[0]
        ndof = 4 * m.x.shape[0]
        W = f.window[grp]
        reach = f.reach[grp]
        nwin = 4 * (2 * W + 1)
        ikc = v % p.k_c.shape[0]
        ie = p.s1[v]
        iu = v % p.uplift.shape[0]
        nz = 8 * W + 16
        zs = ps.z.shape[1] // ncon
        zmax = zs // 3
        now = nd * (step % 2)  # this step's loads (the last two steps': now and new)
        new = nd * ((step + 1) % 2)
        znew = zmax * (1 + (step + 1) % 2)
        # 2 F_n + F_(n-1) through their responses; then the new step's loads replace F_(n-1)
        for d in range(nd):
            coef = f64(2.0) * ps.c[v, now + d] + ps.c[v, new + d]
            if coef != f64(0.0):
                add_dropper(m, f, ps, grp, pk, l, d, coef)
        for q in range(ncon):
            for k in range(2):
                slot = (step + k) % 2
                coef = f64(2 - k) * ps.hf[v, 4 * q + 2 * slot]
                if coef != f64(0.0):
                    rb_k = int(ps.hf[v, 4 * q + 2 * slot + 1])
                    add_contact(m, f, ps, grp, pk, l, v, q * zs + zmax * (1 + slot), rb_k, coef)
        for d in range(nd):
            node = m.dropper_node[d]
            ps.s0[v, d] = lane_get(ps.u, pk, 4 * node + 2, l) - lane_get(ps.u, pk, 4 * node, l)
            ps.c[v, new + d] = f64(0.0)
        for q in range(npanto):
            pantograph_free(p, s, v, a0, a1, a2, p.uplift[iu, q], m.panto_first[q], m.panto_first[q + 1])
        for q in range(ncon):  # contact q: pantograph qp on section c
            qp = q // nsec
            c = q % nsec
            k0 = m.panto_first[qp]
            ns = m.panto_first[qp + 1] - k0
            xq = xp - m.panto_offset[qp]
            on = int(1)  # the contact's section reaches the pantograph
            if wp.static(sections > 1):
                on = chain_reaches(m.x, m.chain_first, c, xq)
            if on == 0:
                # out of this section's reach: no force, no window (rb -1), no droppers near
                for k in range(7):
                    ps.pc[v, 7 * q + k] = f64(0.0)
                ps.pc[v, 7 * q + 5] = f64(-1.0)
                ps.near[v, 2 * q] = 0
                ps.near[v, 2 * q + 1] = 0
            else:
                e = locate_in(m.x, s.elem[v, q], xq, m.chain_first[c + 1] - 2)
                s.elem[v, q] = e
                n = contact_shape(m, e, xq)
                zo = q * zs
                zf = zo + znew
                rb = contact_window(m, f, ps, grp, v, e, n, zo, zf)
                i0 = 4 * e
                ps.pc[v, 7 * q] = (
                    n[0] * ps.z[v, zf + i0 - rb]
                    + n[1] * ps.z[v, zf + i0 + 1 - rb]
                    + n[2] * ps.z[v, zf + i0 + 4 - rb]
                    + n[3] * ps.z[v, zf + i0 + 5 - rb]
                )
                r_q = irregularity(p.irr, v % p.irr.shape[0], xq)
                ps.pc[v, 7 * q + 6] = r_q  # the record at the step's end meets the wire at the same xq
                ps.pc[v, 7 * q + 1] = cw_at(m, p, ps, pk, l, v, e, n, 1, xq) + r_q
                ps.pc[v, 7 * q + 2] = s.pw[v, 4 * k0 + 2 * ns]
                ps.pc[v, 7 * q + 3] = s.pw[v, 4 * k0 + 3 * ns]
                ps.pc[v, 7 * q + 4] = f64(0.0)
                ps.pc[v, 7 * q + 5] = f64(rb)
                # t_j holds e's four dofs for nodes e - W + 1 .. e + W (droppers sorted by node)
                lo = first_dropper(m, e - W + 1)
                hi = first_dropper(m, e + W + 1)
                ps.near[v, 2 * q] = lo
                ps.near[v, 2 * q + 1] = hi
                for d in range(lo, hi):
                    node = m.dropper_node[d]
                    hd = f64(0.0)
                    off = 4 * (e - node + W)
                    if off >= 0 and off + 5 < nwin:
                        hd = (
                            n[0] * f.t[grp, d, off]
                            + n[1] * f.t[grp, d, off + 1]
                            + n[2] * f.t[grp, d, off + 4]
                            + n[3] * f.t[grp, d, off + 5]
                        )
                    ps.h[v, q * nd + d] = hd
        # the contacts' couplings where one's window holds another's element
        for q in range(ncon):
            for r in range(ncon):
                g = f64(0.0)
                if r != q and (
                    wp.static(sections == 1) or (ps.pc[v, 7 * q + 5] >= f64(0.0) and ps.pc[v, 7 * r + 5] >= f64(0.0))
                ):
                    e = s.elem[v, q]
                    n = contact_shape(m, e, xp - m.panto_offset[q // nsec])
                    rb = int(ps.pc[v, 7 * r + 5])
                    rt = wp.min(ndof - 1, rb + nz - 1)
                    i0 = 4 * e
                    if i0 >= rb and i0 + 5 <= rt:
                        zo = r * zs + znew - rb
                        g = (
                            n[0] * ps.z[v, zo + i0]
                            + n[1] * ps.z[v, zo + i0 + 1]
                            + n[2] * ps.z[v, zo + i0 + 4]
                            + n[3] * ps.z[v, zo + i0 + 5]
                        )
                ps.gq[v, q * ncon + r] = g
        for d in range(nd):
            ps.stale[v, d] = 1
        # Each sweep solves only the droppers whose inputs changed since it last solved them: the
        # others would give the same correction again, so the sweeps are those of solving all
        sweeps = int(0)
        done = int(0)
        while sweeps < max_iter and done == 0:
            sweeps += 1
            worst_f = f64(0.0)
            worst_w = f64(0.0)
            for d in range(nd):
                if ps.stale[v, d] != 0:
                    ps.stale[v, d] = 0
                    s_rest = ps.s0[v, d]
                    for q in range(ncon):
                        if d >= ps.near[v, 2 * q] and d < ps.near[v, 2 * q + 1]:
                            s_rest = s_rest - ps.h[v, q * nd + d] * ps.pc[v, 7 * q + 4]
                    for k in range(2 * reach + 1):
                        i = d - reach + k
                        if i >= 0 and i < nd and i != d:
                            s_rest = s_rest - f.g[grp, d, k] * ps.c[v, new + i]
                    gdd = f.g[grp, d, reach]
                    c_new = dropper_correction_solve(p.k_d[grp, d], p.e0[ie, d], s_rest, gdd)
                    if c_new != ps.c[v, new + d]:
                        dc = wp.abs(c_new - ps.c[v, new + d])
                        worst_f = wp.max(worst_f, dc)
                        worst_w = wp.max(worst_w, gdd * dc)
                        ps.c[v, new + d] = c_new
                        for k in range(2 * reach + 1):
                            i = d - reach + k
                            if i >= 0 and i < nd and i != d:
                                ps.stale[v, i] = 1
            for q in range(ncon):
                if wp.static(sections == 1) or ps.pc[v, 7 * q + 5] >= f64(0.0):
                    cw = ps.pc[v, 7 * q + 1]
                    for d in range(ps.near[v, 2 * q], ps.near[v, 2 * q + 1]):
                        cw = cw + ps.h[v, q * nd + d] * ps.c[v, new + d]
                    for r in range(ncon):
                        if r != q:
                            cw = cw + ps.gq[v, q * ncon + r] * ps.pc[v, 7 * r + 4]
                    kc = p.k_c[ikc, q // nsec]
                    head = ps.pc[v, 7 * q + 2]
                    if wp.static(sections > 1):  # the head also moves under its other wires' forces
                        for c in range(nsec):
                            r = (q // nsec) * nsec + c
                            if r != q:
                                head = head - ps.pc[v, 7 * q + 3] * ps.pc[v, 7 * r + 4]
                    comply = ps.pc[v, 7 * q + 3] + ps.pc[v, 7 * q]
                    fc_new = contact_force(kc, head - cw) / (f64(1.0) + kc * comply)
                    if fc_new != ps.pc[v, 7 * q + 4]:
                        dfc = wp.abs(fc_new - ps.pc[v, 7 * q + 4])
                        worst_f = wp.max(worst_f, dfc)
                        worst_w = wp.max(worst_w, comply * dfc)
                        ps.pc[v, 7 * q + 4] = fc_new
                        for d in range(ps.near[v, 2 * q], ps.near[v, 2 * q + 1]):
                            ps.stale[v, d] = 1
            if worst_f <= tol_f and worst_w <= tol_w:
                done = 1
        # sum_j c_j t_j + sum_q fc_q z_q of the new step on (u, d)
        for d in range(nd):
            cd = ps.c[v, new + d]
            if cd != f64(0.0):
                add_dropper(m, f, ps, grp, pk, l, d, cd)
        dt = f64(2.0) / a1
        for q in range(ncon):
            fc = ps.pc[v, 7 * q + 4]
            rb = wp.max(int(ps.pc[v, 7 * q + 5]), 0)
            if fc != f64(0.0):
                add_contact(m, f, ps, grp, pk, l, v, q * zs + znew, rb, fc)
            ps.hf[v, 4 * q + 2 * ((step + 1) % 2)] = fc
            ps.hf[v, 4 * q + 2 * ((step + 1) % 2) + 1] = f64(rb)
        for q in range(npanto):
            fc = ps.pc[v, 7 * q * nsec + 4]
            for c in range(1, nsec):
                fc = fc + ps.pc[v, 7 * (q * nsec + c) + 4]
            k0 = m.panto_first[q]
            ns = m.panto_first[q + 1] - k0
            b = 4 * k0
            for kk in range(ns):
                k = k0 + kk
                y = s.pw[v, b + 2 * ns + kk] - fc * s.pw[v, b + 3 * ns + kk]
                dy = y - s.yp[v, k]
                an = a0 * (dy - dt * s.vp[v, k]) - s.ap[v, k]
                s.vp[v, k] = a1 * dy - s.vp[v, k]
                s.ap[v, k] = an
                s.yp[v, k] = y
        if done == 0:
            return -sweeps
        return sweeps

    @wp.func
    def record(m: Model, p: Params, s: State, ps: Pack, r: Record, pk: int, l: int, v: int, step: int, xp: f64):
        """Every pantograph's contact force at the step's end (the sum over the wires it touches)
        into the recorder; on a line of several sections each contact's force into Record.wire
        (summed over the interval; the host divides)."""
        ikc = v % p.k_c.shape[0]
        nsec = wp.static(sections)
        for q in range(wp.static(pantographs)):
            xq = xp - m.panto_offset[q]
            fq = f64(0.0)
            for c in range(nsec):
                k = q * nsec + c
                fc = f64(0.0)
                if wp.static(sections == 1) or ps.pc[v, 7 * k + 5] >= f64(0.0):
                    e = s.elem[v, k]
                    n = contact_shape(m, e, xq)
                    cw = cw_at(m, p, ps, pk, l, v, e, n, 1, xq) + ps.pc[v, 7 * k + 6]  # resolve's r(xq)
                    fc = contact_force(p.k_c[ikc, q], s.yp[v, m.panto_first[q]] - cw)
                if c == 0:
                    fq = fc
                else:
                    fq = fq + fc
                if wp.static(sections > 1):
                    j = step // r.every
                    if j < r.wire.shape[2]:
                        r.wire[v, k, j] = r.wire[v, k, j] + fc
            record_contact(p, s, v, q, xq, fq)
        record_step(m, s, r, ps.u, pk, l, v, step)

    @wp.kernel(module="unique", enable_backward=False, module_options=CPU_OPTIONS)
    def newmark_steps(
        m: Model,
        p: Params,
        f: Influence,
        s: State,
        ps: Pack,
        r: Record,
        pack0: int,
        step0: int,
        nsteps: int,
        dt: f64,
        tol_w: f64,
        tol_f: f64,
        max_iter: int,
    ):
        """Advance packs pack0 + tid by up to `nsteps` Newmark steps of size dt [s]."""
        pk = pack0 + wp.tid()
        grp = ps.group[pk]
        nnode = m.x.shape[0]
        ndof = 4 * nnode
        a0 = f64(4.0) / (dt * dt)
        a1 = f64(2.0) / dt
        a2 = f64(4.0) / dt
        # rhs = 4 a0 M u_n + 2 a1 C (u_n + u_(n-1)), C = alpha M + beta K, u_(n-1) = u_n - d_n
        cm_u = f64(4.0) * (a0 + p.alpha * a1)
        cm_d = f64(-2.0) * p.alpha * a1
        ck_u = f64(4.0) * p.beta * a1
        ck_d = f64(-2.0) * p.beta * a1
        zero = vec()
        last = wp.min(step0 + nsteps, ps.nsteps[pk])
        for step in range(step0, last):
            if step == 0:  # before the passes move u
                for l in range(lanes):
                    v = pk * lanes + l
                    if s.nsteps[v] > 0 and (s.status[v] & STATUS_DIVERGED) == 0:
                        start_loads(m, p, f, s, ps, pk, l, v)
            # pass 1, node by node: rhs_i = sum_j M_ij z_j (+ K_ij zk_j when beta > 0) over the
            # six dofs of row i's wire at the nodes before (a), at (b) and after (c) its node (the
            # wires are coupled only by the droppers, which are not in M or K), z = cm_u u + cm_d d,
            # zk = ck_u u + ck_d d, fused with y = L^-1 rhs row by row
            cka = zero
            ctka = zero
            mka = zero
            mtka = zero
            ckb = zero
            ctkb = zero
            mkb = zero
            mtkb = zero
            if wp.static(damped):
                ckb = ck_u * ps.u[pk, 0] + ck_d * ps.d[pk, 0]
                ctkb = ck_u * ps.u[pk, 1] + ck_d * ps.d[pk, 1]
                mkb = ck_u * ps.u[pk, 2] + ck_d * ps.d[pk, 2]
                mtkb = ck_u * ps.u[pk, 3] + ck_d * ps.d[pk, 3]
            cza = zero
            ctza = zero
            mza = zero
            mtza = zero
            czb = take_row(ps, pk, 0, cm_u, cm_d)
            ctzb = take_row(ps, pk, 1, cm_u, cm_d)
            mzb = take_row(ps, pk, 2, cm_u, cm_d)
            mtzb = take_row(ps, pk, 3, cm_u, cm_d)
            y1 = zero
            y2 = zero
            y3 = zero
            y4 = zero
            y5 = zero
            # while loops, not range(): the compiler then knows i >= 0 and drops the
            # negative-index wrap of every array access in the pass
            node = int(0)
            while node < nnode:
                i = 4 * node
                ckc = zero
                ctkc = zero
                mkc = zero
                mtkc = zero
                if wp.static(damped):
                    ckc = ck_u * ps.u[pk, i + 4] + ck_d * ps.d[pk, i + 4]
                    ctkc = ck_u * ps.u[pk, i + 5] + ck_d * ps.d[pk, i + 5]
                    mkc = ck_u * ps.u[pk, i + 6] + ck_d * ps.d[pk, i + 6]
                    mtkc = ck_u * ps.u[pk, i + 7] + ck_d * ps.d[pk, i + 7]
                czc = take_row(ps, pk, i + 4, cm_u, cm_d)  # zero rows past the end
                ctzc = take_row(ps, pk, i + 5, cm_u, cm_d)
                mzc = take_row(ps, pk, i + 6, cm_u, cm_d)
                mtzc = take_row(ps, pk, i + 7, cm_u, cm_d)
                for j in range(4):
                    if j < 2:
                        ri = mass_row(f, ps, grp, pk, i + j, cza, ctza, czb, ctzb, czc, ctzc)
                        if wp.static(damped):
                            ri = ri + wire_row(
                                f.stiffness, grp, f.stiffness_row[grp, i + j], cka, ctka, ckb, ctkb, ckc, ctkc
                            )
                    else:
                        ri = mass_row(f, ps, grp, pk, i + j, mza, mtza, mzb, mtzb, mzc, mtzc)
                        if wp.static(damped):
                            ri = ri + wire_row(
                                f.stiffness, grp, f.stiffness_row[grp, i + j], mka, mtka, mkb, mtkb, mkc, mtkc
                            )
                    yi = forward_row(f, ps, grp, pk, i + j, ri, y1, y2, y3, y4, y5)
                    ps.y[pk, i + j] = yi
                    y5 = y4
                    y4 = y3
                    y3 = y2
                    y2 = y1
                    y1 = yi
                cza = czb
                ctza = ctzb
                mza = mzb
                mtza = mtzb
                czb = czc
                ctzb = ctzc
                mzb = mzc
                mtzb = mtzc
                if wp.static(damped):
                    cka = ckb
                    ctka = ctkb
                    mka = mkb
                    mtka = mtkb
                    ckb = ckc
                    ctkb = ctkc
                    mkb = mkc
                    mtkb = mtkc
                node += 1
            # pass 2: w0 = L^-T D^-1 y, fused with d_(n+1) = w0 - 4 u_n + d_n, u_(n+1) = u_n + d_(n+1)
            w1 = zero
            w2 = zero
            w3 = zero
            w4 = zero
            w5 = zero
            i = ndof - 1
            while i >= 0:
                # rows past the end are zero in the band (and w1..w5 start at zero)
                if wp.static(mixed != 0):
                    older = (wp.cw_mul(ps.band[pk, i + 5, 5], w5) + wp.cw_mul(ps.band[pk, i + 4, 4], w4)) + (
                        wp.cw_mul(ps.band[pk, i + 3, 3], w3) + wp.cw_mul(ps.band[pk, i + 2, 2], w2)
                    )
                    wi = (wp.cw_mul(ps.y[pk, i], ps.band[pk, i, 0]) - older) - wp.cw_mul(ps.band[pk, i + 1, 1], w1)
                else:
                    older = (f.band[grp, i + 5, 5] * w5 + f.band[grp, i + 4, 4] * w4) + (
                        f.band[grp, i + 3, 3] * w3 + f.band[grp, i + 2, 2] * w2
                    )
                    wi = (ps.y[pk, i] * f.band[grp, i, 0] - older) - f.band[grp, i + 1, 1] * w1
                un = ps.u[pk, i]
                dn = (wi - f64(4.0) * un) + ps.d[pk, i]
                ps.d[pk, i] = dn
                ps.u[pk, i] = un + dn
                w5 = w4
                w4 = w3
                w3 = w2
                w2 = w1
                w1 = wi
                i -= 1
            # lane by lane: droppers, contact, pantograph, recorder
            for l in range(lanes):
                v = pk * lanes + l
                if step < s.nsteps[v] and (s.status[v] & STATUS_DIVERGED) == 0:
                    speed = p.speed[v % p.speed.shape[0]]
                    xp = p.x0 + speed * f64(step + 1) * dt
                    sweeps = resolve(m, p, f, s, ps, pk, l, v, xp, a0, a1, a2, tol_w, tol_f, max_iter, step)
                    if sweeps < 0:
                        s.status[v] = s.status[v] | STATUS_NOT_CONVERGED
                        if ps.bad_step[v] < 0:
                            ps.bad_step[v] = step
                        sweeps = -sweeps
                    ps.max_iter[v] = wp.max(ps.max_iter[v], sweeps)
                    record(m, p, s, ps, r, pk, l, v, step, xp)

    return vec, Pack, newmark_steps
