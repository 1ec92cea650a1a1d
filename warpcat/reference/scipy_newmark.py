"""Float64 SciPy reference of the linearised model: Newmark average acceleration with the
consistent mass, assembled sparse matrices and LAPACK's banded Cholesky, one variant at a time.
Each step's piecewise-linear equations (tension-only droppers, unilateral contact) are solved
exactly by an active set: for a guess of the slack droppers and the contact, a Schur
complement with full solves for each of them; the guess is the set the last solution implies.

Slow and plain on purpose: it shares with the Warp drivers only the model (the element
matrices of ``warpcat.fem.assembly`` and the statics), not the kernels, the band solver or the
element-by-element loops, so tests can compare the two; its set-up (variants, mesh, statics,
step) and its result are the batch run's own (``warpcat.reference.case``,
``warpcat.dynamics.result.train_result``). It is also the benchmark baseline.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from warpcat.design.irregularity import profile
from warpcat.design.spec import Design
from warpcat.dynamics.result import BatchResult
from warpcat.fem import assembly as asm
from warpcat.fem import laws
from warpcat.fem.mesh import CW, dof
from warpcat.kernels.common import structs as ks
from warpcat.reference.case import reference_case


def reference_run(
    design: Design,
    *,
    speed_kmh: float | None = None,
    elements: int | None = None,
    dt: float | None = None,
    max_steps: int | None = None,
    overrides: dict | None = None,
    variant: int = 0,
    whole: bool = False,
) -> BatchResult:
    """One run of variant `variant` of the batch described by `overrides` (default: the design),
    set up as the batch run sets it up (warpcat.reference.case: mesh, statics, step)."""
    case = reference_case(
        design,
        "newmark",
        speed_kmh=speed_kmh,
        elements=elements,
        dt=dt,
        max_steps=max_steps,
        overrides=overrides,
        variant=variant,
        whole=whole,
    )
    run, mesh, vd, st, dt = design.run, case.mesh, case.vd, case.st, case.dt
    x0, (a_start, a_end) = case.prep.x0, case.prep.analysis

    free = np.setdiff1d(np.arange(mesh.ndof), mesh.fixed_dofs)
    K = asm.stiffness(mesh, vd)[free][:, free]
    M = asm.mass(mesh, case.prep.design.catenary, vd, lumped=False)[free][:, free]
    B = asm.dropper_incidence(mesh)[:, free]
    C = vd.alpha * M + vd.beta * K
    a0, a1, a2 = 4.0 / dt**2, 2.0 / dt, 4.0 / dt
    chol = _cholesky_banded(K + B.T @ sp.diags(vd.k_d) @ B + a0 * M + a1 * C)
    npanto, heads, offsets = vd.npanto, vd.first[:-1], vd.offsets
    Kp, Cp, Mp = laws.train_chain(vd.stage_k, vd.first), laws.train_chain(vd.stage_r, vd.first), np.diag(vd.stage_m)
    ns = len(vd.stage_m)
    Ap = Kp + a0 * Mp + a1 * Cp
    # stage positions per unit downward force on each head (column q: pantograph q's head)
    unit = np.zeros((ns, npanto))
    unit[heads, np.arange(npanto)] = 1.0
    head_resp = np.linalg.solve(Ap, unit)
    fup = np.zeros(ns)
    fup[vd.first[1:] - 1] = vd.uplift
    y1_cw = st.y1  # full dof vector; the fixed dofs carry the step-1 heights
    kd, e0 = vd.k_d, st.e0

    reach = np.array([mesh.chain_reach(c) for c in range(mesh.nchain)])

    def contact_rows(xp: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The contacts at xp (the first pantograph's position): each pantograph with each
        section's CW over it (one section: each pantograph once), their pantograph and
        section, contact rows (free dofs) and the heights they meet (the step-1 CW height
        plus the installed wire's irregularity)."""
        at = xp - offsets
        q, c = np.nonzero((reach[None, :, 0] <= at[:, None]) & (at[:, None] <= reach[None, :, 1]))
        nv = np.array([asm.contact_vector(mesh, at[a], b) for a, b in zip(q, c)])
        return q, c, nv[:, free], nv @ y1_cw + profile(vd.irregularity, at[q])

    def contact(k: int, q: int, y: np.ndarray, u: np.ndarray, nrow: np.ndarray, ycw0: np.ndarray) -> float:
        return vd.k_c[q] * max(0.0, y[heads[q]] - (ycw0[k] + nrow[k] @ u))

    def solve(x):
        return sla.cho_solve_banded((chol, False), x)

    def step_solution(b, bp, who, nrow, ycw0, slack, touching):
        """The step's equations with the droppers in `slack` slack and the contacts in
        `touching` closed, exactly: the matrix holds every dropper taut, a slack dropper's
        correction c_j = -k_d max(e0, 0) - k_d s_j and the closed contacts' forces are the
        unknowns of a small dense system (the Schur complement of the full one)."""
        taut_c = np.where(slack, 0.0, kd * np.minimum(e0, 0.0))  # statically slack, taut now
        w_b = solve(b - B.T @ taut_c)
        y_b = np.linalg.solve(Ap, bp)
        S = np.flatnonzero(slack)
        T = np.flatnonzero(touching)
        cols = [-B[j].toarray().ravel() for j in S] + [nrow[q] for q in T]
        Z = solve(np.array(cols).T) if cols else np.zeros((len(free), 0))
        m = len(S)
        # unknowns x = (c_S, fc_T): rows c_j + k_d s_j(x) = -k_d max(e0_j, 0) and, for each
        # closed contact q, fc_q / k_c + (n_q^T w(x) + ycw0_q) - y_head_q(x) = 0
        Mx = np.eye(len(cols))
        rhs = np.zeros(len(cols))
        BS = B[S]
        if m:
            Mx[:m] += kd[S, None] * (BS @ Z)
            rhs[:m] = -kd[S] * np.maximum(e0[S], 0.0) - kd[S] * (BS @ w_b)
        # a pantograph's head moves under the sum of its contacts' forces
        qt = who[T]
        for k, (i, q) in enumerate(zip(T, qt)):
            Mx[m + k] = nrow[i] @ Z
            Mx[m + k, m + k] += 1.0 / vd.k_c[q] + head_resp[heads[q], q]
            same = np.flatnonzero((qt == q) & (np.arange(len(T)) != k))  # its other wires
            Mx[m + k, m + same] += head_resp[heads[q], q]
            rhs[m + k] = y_b[heads[q]] - ycw0[i] - nrow[i] @ w_b
        x = np.linalg.solve(Mx, rhs) if cols else np.zeros(0)
        w = w_b + Z @ x
        fc = np.zeros(npanto)
        np.add.at(fc, qt, x[m:])
        return w, y_b - head_resp @ fc

    u, v, a = st.u2[free].copy(), np.zeros(len(free)), np.zeros(len(free))
    y, yv, ya = st.y_panto.copy(), np.zeros(ns), np.zeros(ns)
    speed, nsteps, every, nrec = vd.speed, case.nsteps, case.every, case.nrec
    fc_rec, pan_rec, mast_rec = case.records(len(mesh.mast_nodes))
    fsum, n_an, n_loss = np.zeros(npanto), np.zeros(npanto, int), np.zeros(npanto, int)
    wire_sum, wire_rec = np.zeros((npanto, mesh.nchain)), np.zeros((1, npanto, mesh.nchain, nrec))
    worst_iter, status, bad_step = 0, 0, -1
    slack = ~laws.dropper_is_taut(e0 + B @ u)
    # contacts closed, by pantograph and section (the first guess: every raised pantograph on
    # every wire in reach)
    closed = np.repeat((vd.k_c > 0.0)[:, None], mesh.nchain, axis=1)
    t_loop = time.perf_counter()
    for step in range(nsteps):
        xp = x0 + speed * (step + 1) * dt
        who, sec, nrow, ycw0 = contact_rows(xp)
        touching = closed[who, sec]
        b = M @ (a0 * u + a2 * v + a) + C @ (a1 * u + v)
        bp = Mp @ (a0 * y + a2 * yv + ya) + Cp @ (a1 * y + yv) + fup
        # active set: solve with a guess of the slack droppers and the contacts, take the set
        # the solution implies, until it stops changing
        for it in range(1, run.max_iterations + 1):  # noqa: B007  (read after the loop)
            w, z = step_solution(b, bp, who, nrow, ycw0, slack, touching)
            new_slack = ~laws.dropper_is_taut(e0 + B @ w)
            # a lowered pantograph never touches
            new_touching = (z[heads[who]] - (ycw0 + nrow @ w) > 0.0) & (vd.k_c[who] > 0.0)
            if np.array_equal(new_slack, slack) and np.array_equal(new_touching, touching):
                break
            slack, touching = new_slack, new_touching
        else:
            status |= ks.STATUS_NOT_CONVERGED
            bad_step = step if bad_step < 0 else bad_step
        worst_iter = max(worst_iter, it)
        closed[who, sec] = touching
        a_new = a0 * (w - u - dt * v) - a
        v = a1 * (w - u) - v
        u, a = w, a_new
        ya_new = a0 * (z - y - dt * yv) - ya
        yv = a1 * (z - y) - yv
        y, ya = z, ya_new
        fc = np.zeros(npanto)
        for k, (q, c) in enumerate(zip(who, sec)):
            f = contact(k, q, y, u, nrow, ycw0)
            fc[q] += f
            wire_sum[q, c] += f
        for q in range(npanto):
            fsum[q] += fc[q]
            if a_start <= xp - offsets[q] <= a_end:
                n_an[q] += 1
                n_loss[q] += fc[q] <= 0.0
        if (step + 1) % every == 0:
            j = (step + 1) // every - 1
            if j < nrec:
                fc_rec[0, :, j] = fsum / every
                pan_rec[0, j] = y
                mast_rec[0, j] = _mast_values(u, mesh, free)
                wire_rec[0, :, :, j] = wire_sum / every
            fsum[:] = 0.0
            wire_sum[:] = 0.0
            if not np.all(np.isfinite(y[heads])) or np.max(np.abs(y[heads])) > ks.DIVERGENCE_LIMIT:
                status |= ks.STATUS_DIVERGED
                break
    wall = time.perf_counter() - t_loop
    out = case.result(
        "reference",
        (fc_rec, pan_rec, mast_rec),
        n_an,
        n_loss,
        max_iterations=worst_iter,
        status=status,
        wall_s=wall,
        prepare_s=t_loop - case.t_start,
        bad_step=bad_step,
    )
    if mesh.nchain > 1:
        out.wires = wire_rec
    return out


def _cholesky_banded(A) -> np.ndarray:
    """LAPACK banded Cholesky factor (upper form) of the symmetric sparse matrix A."""
    C = A.tocoo()
    up = C.col >= C.row
    u = int(np.max(C.col[up] - C.row[up]))
    ab = np.zeros((u + 1, A.shape[0]))
    np.add.at(ab, (u + C.row[up] - C.col[up], C.col[up]), C.data[up])
    return sla.cholesky_banded(ab, lower=False)


def _mast_values(u: np.ndarray, mesh, free: np.ndarray) -> np.ndarray:
    """CW displacement at every mast (0 at the held line ends)."""
    out = np.zeros(len(mesh.mast_nodes))
    cw = dof(mesh.mast_nodes, CW)
    is_free = np.isin(cw, free)
    out[is_free] = u[np.searchsorted(free, cw[is_free])]
    return out
