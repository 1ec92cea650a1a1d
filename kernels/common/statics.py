"""Step-1 statics of many variants at once: the linearised vertical model with each
variant's own unstressed dropper lengths, tension-only droppers resolved by an active set.

One thread per variant: copy the shared beam band, add the taut droppers, factor, solve,
update the active set, repeat until it settles.
"""

import warp as wp

from .banded import ldlt_factor_one, ldlt_solve
from .elements import dropper_is_taut

f64 = wp.float64

MAX_ACTIVE_SET = 50


@wp.kernel
def static_lengths(
    band0: wp.array3d(dtype=f64),
    f0: wp.array(dtype=f64),
    dropper_node: wp.array(dtype=int),
    k_d: wp.array(dtype=f64),
    lengths: wp.array2d(dtype=f64),
    band: wp.array3d(dtype=f64),
    y: wp.array2d(dtype=f64),
    active: wp.array2d(dtype=int),
    status: wp.array(dtype=int),
):
    """Equilibrium y[v] (absolute heights and slopes) for unstressed lengths lengths[v].

    band0: beam stiffness (fixed dofs as identity rows), f0: gravity with the fixed dofs'
    values moved to the right-hand side. status[v] = number of active-set passes, or -1
    when the set did not settle."""
    v = wp.tid()
    n = band0.shape[1]
    p = band0.shape[2] - 1
    nd = dropper_node.shape[0]
    for d in range(nd):
        active[v, d] = 1
    settled = int(0)
    it = int(0)
    while it < MAX_ACTIVE_SET and settled == 0:
        it += 1
        for i in range(n):
            for j in range(p + 1):
                band[v, i, j] = band0[0, i, j]
            y[v, i] = f0[i]
        for d in range(nd):
            if active[v, d] != 0:
                i = 4 * dropper_node[d]
                k = k_d[d]
                band[v, i, 0] = band[v, i, 0] + k
                band[v, i + 2, 0] = band[v, i + 2, 0] + k
                band[v, i + 2, 2] = band[v, i + 2, 2] - k
                # taut dropper force k_d (y_mw - y_cw - l0): the l0 part is a load
                y[v, i] = y[v, i] - k * lengths[v, d]
                y[v, i + 2] = y[v, i + 2] + k * lengths[v, d]
        ldlt_factor_one(band, v)
        ldlt_solve(band, v, y, v)
        settled = int(1)
        for d in range(nd):
            i = 4 * dropper_node[d]
            taut = dropper_is_taut(y[v, i + 2] - y[v, i] - lengths[v, d])
            if taut != active[v, d]:
                settled = 0
            active[v, d] = taut
    status[v] = it
    if settled == 0:
        status[v] = -1
