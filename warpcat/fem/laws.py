"""The point laws of the model on the host (float64 NumPy): tension-only dropper, steady-arm
restraint and the pantograph chain (docs/model.md §2).

Every host path (linear and nonlinear statics, batched statics set-up) uses these, and the
Warp kernels use their twins in ``warpcat.kernels.common.elements``; a test checks the two against
each other on random inputs. The SciPy reference (``warpcat.reference``) keeps its own
transcription on purpose, so that it stays a check.
"""

from __future__ import annotations

import numpy as np

from warpcat.design.spec import GRAVITY


def dropper_tension(k_d: float, elongation):
    """Force of tension-only droppers [N]: k_d [N/m] times the elongation [m] when taut,
    exactly zero in compression."""
    return k_d * np.maximum(elongation, 0.0)


def dropper_is_taut(elongation) -> np.ndarray:
    """True where a dropper with this elongation [m] carries force."""
    return np.asarray(elongation) > 0.0


def dropper_tension_change(k_d: float, e0, s):
    """Change of the dropper forces from their static values [N] for static elongations e0 [m]
    and extra elongations s = w_mw - w_cw [m]."""
    return dropper_tension(k_d, np.asarray(e0) + s) - dropper_tension(k_d, e0)


def contact_force(k_c: float, penetration: float) -> float:
    """Unilateral penalty contact force [N]: k_c [N/m] times the penetration y_head - y_cw [m]
    when positive, zero otherwise."""
    return k_c * max(penetration, 0.0)


def steady_arm_force(k_sa: float, w):
    """Vertical force of the steady-arm restraint on the CW [N] for displacements w [m]
    (k_sa [N/m]; 0 for the pinned bar of docs/model.md §2)."""
    return -k_sa * np.asarray(w)


def steady_arm_inertia(m_sa: float) -> float:
    """Mass the steady arm adds to the CW node at its mast [kg]: a rigid bar pinned at the
    mast, m_sa/3 (docs/model.md §2)."""
    return m_sa / 3.0


def steady_arm_weight(m_sa: float) -> float:
    """Static load of the steady arm on the CW [N] (downward positive): half its weight, the
    other half rests on the mast pivot."""
    return GRAVITY * m_sa / 2.0


def train_chain(c, first) -> np.ndarray:
    """The chains of a train's pantographs, block by block: pantograph q's links are
    c[first[q]:first[q + 1]] (chain_matrix)."""
    c = np.asarray(c, dtype=np.float64)
    A = np.zeros((len(c), len(c)))
    for a, b in zip(first[:-1], first[1:]):
        A[a:b, a:b] = chain_matrix(c[a:b])
    return A


def chain_matrix(c) -> np.ndarray:
    """Matrix of the pantograph chain for link coefficients c (springs [N/m] or dampers
    [N s/m]), head first: link i joins stage i to i + 1, the last joins the last stage to the
    roof (held at y = 0)."""
    c = np.asarray(c, dtype=np.float64)
    n = len(c)
    A = np.diag(c.copy())
    A[1:, 1:] += np.diag(c[:-1])
    idx = np.arange(n - 1)
    A[idx, idx + 1] -= c[:-1]
    A[idx + 1, idx] -= c[:-1]
    return A
