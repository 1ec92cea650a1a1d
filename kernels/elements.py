"""Element laws as Warp functions: tensioned Hermite beam, tension-only dropper, penalty
contact and pantograph stages. Shared by the explicit and Newmark drivers.

The float64 NumPy counterparts live in ``warpcat.assembly``; tests compare them.
"""

import warp as wp

f64 = wp.float64


@wp.func
def beam_apply_stiffness(h: f64, EI: f64, T: f64, u: wp.vec4d) -> wp.vec4d:
    """K_e u for a Hermite beam element of length h [m]: bending EI [N m^2] plus the
    geometric stiffness of tension T [N]; u = (w1, th1, w2, th2)."""
    b = EI / (h * h * h)
    g = T / (f64(30.0) * h)
    h2 = h * h
    k11 = f64(12.0) * b + f64(36.0) * g
    k12 = f64(6.0) * b * h + f64(3.0) * g * h
    k22 = f64(4.0) * b * h2 + f64(4.0) * g * h2
    k24 = f64(2.0) * b * h2 - g * h2
    f1 = k11 * u[0] + k12 * u[1] - k11 * u[2] + k12 * u[3]
    m1 = k12 * u[0] + k22 * u[1] - k12 * u[2] + k24 * u[3]
    f2 = -k11 * u[0] - k12 * u[1] + k11 * u[2] - k12 * u[3]
    m2 = k12 * u[0] + k24 * u[1] - k12 * u[2] + k22 * u[3]
    return wp.vec4d(f1, m1, f2, m2)


@wp.func
def beam_apply_mass(h: f64, rho: f64, a: wp.vec4d) -> wp.vec4d:
    """M_e a for the consistent mass of a Hermite beam element (rho [kg/m])."""
    c = rho * h / f64(420.0)
    h2 = h * h
    f1 = c * (f64(156.0) * a[0] + f64(22.0) * h * a[1] + f64(54.0) * a[2] - f64(13.0) * h * a[3])
    m1 = c * (f64(22.0) * h * a[0] + f64(4.0) * h2 * a[1] + f64(13.0) * h * a[2] - f64(3.0) * h2 * a[3])
    f2 = c * (f64(54.0) * a[0] + f64(13.0) * h * a[1] + f64(156.0) * a[2] - f64(22.0) * h * a[3])
    m2 = c * (-f64(13.0) * h * a[0] - f64(3.0) * h2 * a[1] - f64(22.0) * h * a[2] + f64(4.0) * h2 * a[3])
    return wp.vec4d(f1, m1, f2, m2)


@wp.func
def hermite(xi: f64, h: f64) -> wp.vec4d:
    """Hermite cubic shape functions at xi = (x - x_e)/h, dofs (w1, th1, w2, th2)."""
    xi2 = xi * xi
    xi3 = xi2 * xi
    return wp.vec4d(f64(1.0) - f64(3.0) * xi2 + f64(2.0) * xi3, h * (xi - f64(2.0) * xi2 + xi3),
                    f64(3.0) * xi2 - f64(2.0) * xi3, h * (xi3 - xi2))


@wp.func
def dropper_tension_change(k_d: f64, e0: f64, s: f64) -> f64:
    """Change of a tension-only dropper's force from its static value [N]: static
    elongation e0 [m], extra elongation s = w_mw - w_cw [m]; zero force in compression."""
    return k_d * wp.max(e0 + s, f64(0.0)) - k_d * wp.max(e0, f64(0.0))


@wp.func
def contact_force(k_c: f64, penetration: f64) -> f64:
    """Unilateral penalty contact force [N]: k_c max(0, y_head - y_cw)."""
    return k_c * wp.max(penetration, f64(0.0))


@wp.func
def locate(x: wp.array(dtype=f64), e: int, xp: f64) -> int:
    """Element containing xp, searching forward from element e (the pantograph only moves forward)."""
    n = x.shape[0] - 1
    k = e
    while k < n - 1 and x[k + 1] <= xp:
        k += 1
    return k
