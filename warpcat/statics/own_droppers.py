"""Each dropper's own stiffness and mass, where the design gives a dropper's EA
(`Droppers.axial_stiffness`) or its mass per length (`Droppers.linear_density`): the stiffness
is EA over the dropper's own length, the mass that density times it.

A dropper's own length is its length y_MW - y_CW in the static state of the design (step 1,
the linear statics, at OWN_LENGTH_ELEMENTS elements between droppers whatever mesh a run
uses, so that the design does not change with the mesh). That state depends on the droppers'
stiffness (their stretch under load) and mass (their weight), so the lengths are found as a
fixed point: start from the encumbrance, solve, take the lengths, repeat until they move by
less than TOLERANCE_M. The stretch F / k is a fraction of a millimetre and a dropper weighs
about 1 % of what it carries, so a few passes suffice.

Every variant of a batch takes the nominal design's own values: a dropper length error of a
few millimetres would change its EA / L by well under 1 %, against a factor of four between the
shortest and the longest dropper of a span. `with_own_droppers` returns the design with
`stiffness_each` and `mass_each` filled (and EA and the density cleared), which the rest of the
model reads through `Droppers.stiffnesses` and `Droppers.masses`."""

from __future__ import annotations

import copy

import numpy as np

from warpcat.design.spec import Design
from warpcat.design.variants import make_variants, variant_data
from warpcat.errors import SolveError
from warpcat.fem.mesh import CW, MW, build_mesh, dof
from warpcat.statics import linear as lin

OWN_LENGTH_ELEMENTS = 30
"""Elements between droppers of the mesh on which the own lengths are taken."""
TOLERANCE_M = 1e-9
"""The fixed point is reached when no length moves by more than this [m] in a pass."""
MAX_PASSES = 30

_cache: dict[str, tuple[list[float] | None, list[float] | None]] = {}


def own_lengths(design: Design, stiffness: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Each dropper's length y_MW - y_CW [m] in the design's static state with these dropper
    stiffnesses [N/m] and masses [kg], shape (ndropper,)."""
    d = copy.deepcopy(design)
    dd = d.catenary.droppers
    dd.axial_stiffness, dd.linear_density = None, None
    dd.stiffness_each, dd.mass_each = [float(k) for k in stiffness], [float(m) for m in mass]
    mesh = build_mesh(d.catenary, OWN_LENGTH_ELEMENTS)
    nd = len(mesh.dropper_nodes)
    vd = variant_data(d, make_variants(d, nd), 0)
    given = dd.unstressed_lengths
    base = np.asarray(given, float) if given is not None else lin.design_lengths(mesh, d.catenary, vd)
    y1, _ = lin.step1(mesh, d.catenary, vd, base)
    return y1[dof(mesh.dropper_nodes, MW)] - y1[dof(mesh.dropper_nodes, CW)]


def with_own_droppers(design: Design) -> Design:
    """The design with each dropper's stiffness and mass filled in from its own length where it
    gives EA or a density (the same design where it gives neither)."""
    d = design.catenary.droppers
    if d.axial_stiffness is None and d.linear_density is None:
        return design
    key = repr(design)
    if key not in _cache:
        nd = design.catenary.line().n_droppers
        ell = np.full(nd, design.catenary.encumbrance)
        for _ in range(MAX_PASSES):
            k = d.axial_stiffness / ell if d.axial_stiffness is not None else d.stiffnesses(nd)
            m = d.linear_density * ell if d.linear_density is not None else d.masses(nd)
            new = own_lengths(design, k, m)
            moved = float(np.max(np.abs(new - ell)))
            ell = new
            if moved < TOLERANCE_M:
                break
        else:
            raise SolveError(f"dropper own lengths: still moving {moved:.2e} m after {MAX_PASSES} passes")
        k = [float(x) for x in d.axial_stiffness / ell] if d.axial_stiffness is not None else d.stiffness_each
        m = [float(x) for x in d.linear_density * ell] if d.linear_density is not None else d.mass_each
        _cache[key] = (k, m)
    out = copy.deepcopy(design)
    dd = out.catenary.droppers
    dd.stiffness_each, dd.mass_each = _cache[key]
    dd.axial_stiffness, dd.linear_density = None, None
    return out
