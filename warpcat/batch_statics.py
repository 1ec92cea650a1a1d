"""Step-1 states of many variants that differ only in their installed dropper lengths
(Monte Carlo tolerance studies), solved in one Warp launch (``kernels/statics.py``)."""

from __future__ import annotations

import numpy as np
import warp as wp

from . import assembly as asm
from . import statics as lin
from .mesh import HALF_BANDWIDTH, build_mesh
from .model import hold_fixed, to_band
from .params import make_variants
from .spec import Design


def static_states(design: Design, lengths: np.ndarray, elements: int = 30,
                  device: str = "cpu") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linear step-1 equilibria for unstressed dropper lengths `lengths`, shape
    (nvariant, ndropper) [m]. Returns heights/slopes y1 (nvariant, ndof), dropper elongations
    e0 (nvariant, ndropper) (< 0: slack) and the active-set passes per variant (-1: did
    not settle)."""
    from .kernels.statics import static_lengths
    from .simulate import get_device

    mesh = build_mesh(design.catenary, elements)
    lengths = np.atleast_2d(np.asarray(lengths, dtype=np.float64))
    nv, nd = lengths.shape
    if nd != len(mesh.dropper_nodes):
        raise ValueError(f"lengths has {nd} droppers per variant, the line has {len(mesh.dropper_nodes)}")
    vd = asm.variant_data(design, make_variants(design, nd), 0)
    K = asm.stiffness(mesh, vd)
    f = asm.gravity(mesh, design, vd)
    fixed, fvals = mesh.fixed_dofs, lin._fixed_values(mesh, design)
    f0 = f - K[:, fixed] @ fvals
    f0[fixed] = fvals
    Kb = hold_fixed(mesh, K)
    dev = get_device(device)
    band0 = wp.array(to_band(Kb, HALF_BANDWIDTH)[None], dtype=wp.float64, device=dev)
    band = wp.zeros((nv, mesh.ndof, HALF_BANDWIDTH + 1), dtype=wp.float64, device=dev)
    y = wp.zeros((nv, mesh.ndof), dtype=wp.float64, device=dev)
    active = wp.zeros((nv, nd), dtype=int, device=dev)
    status = wp.zeros(nv, dtype=int, device=dev)
    wp.launch(static_lengths, dim=nv, device=dev,
              inputs=[band0, wp.array(f0, dtype=wp.float64, device=dev),
                      wp.array(mesh.dropper_nodes.astype(np.int32), dtype=int, device=dev),
                      wp.float64(vd.k_d), wp.array(lengths, dtype=wp.float64, device=dev),
                      band, y, active, status])
    y1 = y.numpy()
    B = asm.dropper_incidence(mesh)
    e0 = (B @ y1.T).T - lengths
    return y1, e0, status.numpy()
