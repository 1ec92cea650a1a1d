"""Element laws as Warp functions: Hermite shapes, tension-only dropper (and its correction
to the all-taut Newmark matrix), steady-arm restraint, penalty contact and the pantograph
chain. Shared by the explicit, Newmark and static kernels.

The linear beam (tension, bending, consistent and lumped mass) reaches the kernels assembled:
band rows of the float64 matrices of ``warpcat.fem.assembly`` (``warpcat.fem.band``),
one set per matrix group, the same matrices the statics and the SciPy reference use. The
float64 counterparts of the laws here live in ``warpcat.fem.laws``; tests compare them.
"""

import warp as wp

f64 = wp.float64


@wp.func
def hermite(xi: f64, h: f64) -> wp.vec4d:
    """Hermite cubic shape functions at xi = (x - x_e)/h, dofs (w1, th1, w2, th2)."""
    xi2 = xi * xi
    xi3 = xi2 * xi
    return wp.vec4d(
        f64(1.0) - f64(3.0) * xi2 + f64(2.0) * xi3,
        h * (xi - f64(2.0) * xi2 + xi3),
        f64(3.0) * xi2 - f64(2.0) * xi3,
        h * (xi3 - xi2),
    )


@wp.func
def dropper_tension(k_d: f64, elongation: f64) -> f64:
    """Force of a tension-only dropper [N]: k_d [N/m] times the elongation [m] when taut, exactly
    zero when compressed (docs/model.md §2). Host twin: warpcat.fem.laws.dropper_tension."""
    return k_d * wp.max(elongation, f64(0.0))


@wp.func
def dropper_is_taut(elongation: f64) -> int:
    """1 when a dropper with this elongation [m] carries force, else 0."""
    if elongation > f64(0.0):
        return 1
    return 0


@wp.func
def dropper_tension_change(k_d: f64, e0: f64, s: f64) -> f64:
    """Change of a dropper's force from its static value [N]: static elongation e0 [m], extra
    elongation s = w_mw - w_cw [m]."""
    return dropper_tension(k_d, e0 + s) - dropper_tension(k_d, e0)


@wp.func
def dropper_correction_solve(k_d: f64, e0: f64, s_rest: f64, g: f64) -> f64:
    """The Newmark matrix holds every dropper taut (k_d); the correction c [N] is the force the
    dropper law adds to that, dropper_tension_change(k_d, e0, s) - k_d s, as a load pair (+c on
    the CW, -c on the MW). With the elongation s = s_rest - g c (g = q^T A^-1 q [m/N], k_d g < 1)
    it solves c = correction(s) exactly: c = k_d min(e0, 0) when that leaves the dropper taut,
    else the slack branch c = -k_d max(e0, 0) - k_d s. Static elongation e0 [m]."""
    c = k_d * wp.min(e0, f64(0.0))
    if e0 + s_rest - g * c <= f64(0.0):
        c = (-k_d * wp.max(e0, f64(0.0)) - k_d * s_rest) / (f64(1.0) - k_d * g)
    return c


@wp.func
def steady_arm_force(k_sa: f64, w: f64) -> f64:
    """Vertical force of the steady-arm restraint on the CW at a mast [N] for a displacement w
    [m] from step 1 (k_sa [N/m]; 0 for the pinned bar of docs/model.md §2). Host twin:
    warpcat.fem.laws.steady_arm_force."""
    return -k_sa * w


@wp.func
def chain_apply(
    c: wp.array2d(dtype=f64),
    ic: int,
    x: wp.array2d(dtype=f64),
    cx: f64,
    y: wp.array2d(dtype=f64),
    cy: f64,
    v: int,
    k: int,
    k0: int,
    k1: int,
) -> f64:
    """Row k of C (cx x[v] + cy y[v]) for the chain C of the pantograph whose stages are
    k0 .. k1 - 1, built from the link coefficients c[ic] (springs [N/m] or dampers [N s/m]):
    link k joins stage k to k + 1, the last one joins the last stage to the roof (held at
    y = 0). Host twin: warpcat.fem.laws.chain_matrix."""
    zk = cx * x[v, k] + cy * y[v, k]
    out = c[ic, k] * zk
    if k + 1 < k1:
        out = out - c[ic, k] * (cx * x[v, k + 1] + cy * y[v, k + 1])
    if k > k0:
        out = out + c[ic, k - 1] * (zk - (cx * x[v, k - 1] + cy * y[v, k - 1]))
    return out


@wp.func
def chain_diagonal(c: wp.array2d(dtype=f64), ic: int, k: int, k0: int) -> f64:
    """C[k, k] of the chain of the pantograph whose first stage is k0 (see chain_apply)."""
    d = c[ic, k]
    if k > k0:
        d = d + c[ic, k - 1]
    return d


@wp.func
def chain_upper(c: wp.array2d(dtype=f64), ic: int, k: int) -> f64:
    """C[k, k + 1] of the pantograph chain (see chain_apply)."""
    return -c[ic, k]


@wp.func
def contact_force(k_c: f64, penetration: f64) -> f64:
    """Unilateral penalty contact force [N]: k_c max(0, y_head - y_cw)."""
    return k_c * wp.max(penetration, f64(0.0))


@wp.func
def irregularity(c: wp.array3d(dtype=f64), ic: int, x: f64) -> f64:
    """The installed contact wire's deviation r(x) [m] at x [m]: sum_k a_k cos(kappa_k x + phi_k)
    of the cosines c[ic, k] = (a_k, kappa_k, phi_k). Host twin: warpcat.design.irregularity.profile."""
    out = f64(0.0)
    for k in range(c.shape[1]):
        out = out + c[ic, k, 0] * wp.cos(c[ic, k, 1] * x + c[ic, k, 2])
    return out


@wp.func
def locate(x: wp.array(dtype=f64), e: int, xp: f64) -> int:
    """Element containing xp, searching forward from element e (the pantograph only moves forward)."""
    n = x.shape[0] - 1
    k = e
    while k < n - 1 and x[k + 1] <= xp:
        k += 1
    return k


@wp.func
def locate_in(x: wp.array(dtype=f64), e: int, xp: f64, last: int) -> int:
    """locate within one chain of nodes: element (its first node) containing xp, searching
    forward from e up to the chain's last element `last`."""
    k = e
    while k < last and x[k + 1] <= xp:
        k += 1
    return k


@wp.func
def chain_reaches(x: wp.array(dtype=f64), chain_first: wp.array(dtype=int), c: int, xp: f64) -> int:
    """1 where xp lies on chain c (from its first node to its last), else 0."""
    if xp >= x[chain_first[c]] and xp <= x[chain_first[c + 1] - 1]:
        return 1
    return 0
