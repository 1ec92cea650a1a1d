"""Matrix groups: the variants of a batch that share tensions, densities, dropper stiffness and
masses share one assembly of the catenary's matrices (docs/model.md §5.4).

A MatrixGroup is assembled once (``make_group``) and then taken as it is by every stage that needs
the matrices: step 1 (all rows of the group in one launch), step 2, the explicit stable step,
the Newmark step matrix and the Newmark dropper responses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from warpcat.design.spec import Catenary
from warpcat.design.variants import VariantData
from warpcat.errors import DesignError, SolveError
from warpcat.fem import assembly as asm
from warpcat.fem.band import hold_fixed
from warpcat.fem.mesh import CW, MW, Mesh
from warpcat.statics.linear import design_lengths


@dataclass
class MatrixGroup:
    """One matrix group's matrices and loads, assembled once."""

    data: VariantData
    """Scalars of the group's first variant."""
    K: sp.csr_matrix
    """Beam stiffness with the steady-arm restraint, no droppers (asm.stiffness)."""
    M: sp.csr_matrix
    """Consistent mass with the point masses (asm.mass)."""
    lumped: np.ndarray
    """HRZ-lumped diagonal mass with the point masses, shape (ndof,)."""
    gravity: np.ndarray
    """Self-weight load vector [N], shape (ndof,)."""
    B: sp.csr_matrix
    """Dropper incidence: B @ u = MW minus CW displacement at each dropper, (ndropper, ndof)."""
    contact0: list[np.ndarray]
    """Contact vector of each pantograph at its start: n @ u = CW displacement there, (ndof,) each."""
    lengths: np.ndarray | None
    """Unstressed dropper lengths before offsets [m] (None: their statics failed)."""
    error: str | None = None
    """Why the group cannot run."""
    bound: tuple[float, float] | None = None
    """Explicit stability: cached (largest eigenvalue of M^-1 K, contact mass term)."""

    def taut_stiffness(self) -> sp.csr_matrix:
        """K with every dropper taut: K + Bᵀ diag(k_d) B."""
        return self.K + self.B.T @ sp.diags(self.data.k_d) @ self.B

    def step_matrix(self, mesh: Mesh, dt: float) -> sp.csr_matrix:
        """The Newmark step matrix K + K_d (all droppers taut) + a0 M + a1 C, with
        C = alpha M + beta K, a0 = 4/dt², a1 = 2/dt; fixed dofs as identity."""
        return step_matrix(mesh, self.K, self.M, self.B, self.data, dt)


def step_matrix(
    mesh: Mesh, K: sp.spmatrix, M: sp.spmatrix, B: sp.spmatrix, vd: VariantData, dt: float
) -> sp.csr_matrix:
    """K + K_d (all droppers taut) + a0 M + a1 C, C = alpha M + beta K, fixed dofs as identity."""
    a0, a1 = 4.0 / dt**2, 2.0 / dt
    A = K * (1.0 + a1 * vd.beta) + B.T @ sp.diags(vd.k_d) @ B + M * (a0 + a1 * vd.alpha)
    return hold_fixed(mesh, A)


def make_group(mesh: Mesh, catenary: Catenary, vd: VariantData, x0: float, masses: dict | None = None) -> MatrixGroup:
    """Assemble a matrix group's matrices and loads, and its dropper lengths (a failed
    dropper-length solve is kept in MatrixGroup.error: the batch goes on); `x0`: the first
    pantograph's start [m], where the contact vectors are taken. `masses`: the mass matrices
    of groups made before, by what they depend on (the wires' densities and the steady arm's
    mass), shared where those agree: groups that differ in their tensions only (the same
    matrices as assembled anew)."""
    K = asm.stiffness(mesh, vd)
    grav = asm.gravity(mesh, catenary, vd)
    key = (*(np.asarray(asm.element_wire(mesh, vd, w)[1]).tobytes() for w in (CW, MW)), float(vd.m_sa))
    masses = {} if masses is None else masses
    if key not in masses:
        masses[key] = (
            asm.mass(mesh, catenary, vd, lumped=False),
            asm.mass(mesh, catenary, vd, lumped=True).diagonal(),
        )
    M, lumped = masses[key]
    g = MatrixGroup(
        data=vd,
        K=K,
        M=M,
        lumped=lumped,
        gravity=grav,
        B=asm.dropper_incidence(mesh),
        contact0=[asm.contact_vector(mesh, x0 - o) for o in vd.offsets],
        lengths=None,
    )
    given = catenary.droppers.unstressed_lengths
    try:
        g.lengths = np.asarray(given, float) if given is not None else design_lengths(mesh, catenary, vd, K, grav)
    except (SolveError, DesignError, np.linalg.LinAlgError) as e:  # flagged; the batch goes on
        g.error = f"static solve failed: {e}"
    return g
