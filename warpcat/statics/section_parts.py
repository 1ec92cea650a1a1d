"""A line of several tension sections, one section at a time, for the statics that take one.

The sections of a line meet only through the pantograph (warpcat.design.sections), so in the
statics each stands alone: its spans, its own wires, its droppers, and the lifts of its masts at
an overlap. `part` gives a section as a design of one section with the mesh of its chain (the
lifts on the mesh), so that a method written for one section (form-finding, the nonlinear
statics) runs on each in turn; the line's droppers are section by section, so their results
join in the line's dropper order.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

from warpcat.design.spec import Design
from warpcat.fem.mesh import Mesh

PER_DROPPER = ("stiffness_each", "mass_each", "unstressed_lengths")
"""Dropper fields with one value per dropper of the line, cut to a section's."""


@dataclass(frozen=True)
class Part:
    """One tension section of a line as a line of its own."""

    design: Design
    """A design of one section: its spans, its wires, its droppers' values."""
    mesh: Mesh
    """Its chain of the line's mesh, from its first mast (x from 0), with its masts' lifts."""
    droppers: slice
    """Its droppers among the line's."""


def section_design(design: Design, s: int) -> Design:
    """Section s of `design` as a design of one section (not validated: its run keeps only what
    the statics read)."""
    c = design.catenary
    line = c.line()
    sec = line.sections[s]
    first = sum(x.layout.n_droppers for x in line.sections[:s])
    d = copy.deepcopy(design)
    out = d.catenary
    a, b = sec.first, sec.first + sec.layout.n_spans
    if c.spans is None:
        out.n_spans = b - a
    else:
        out.spans = c.spans[a:b]
    out.sections = None
    out.contact_wire, out.messenger_wire = copy.deepcopy(c.section_wires()[s])
    for name in PER_DROPPER:
        each = getattr(c.droppers, name)
        if each is not None:
            setattr(out.droppers, name, list(each[first : first + sec.layout.n_droppers]))
    d.run = dataclasses.replace(
        design.run, start_position=None, end_position=None, analysis_start=None, analysis_end=None, second_analysis=None
    )
    return d


def chain_mesh(mesh: Mesh, s: int) -> Mesh:
    """Chain s of `mesh` as a mesh of its own: nodes from its first mast (x from 0), its masts'
    lifts kept."""
    a, b = mesh.chain_starts[s], mesh.chain_starts[s + 1]
    masts = (mesh.mast_nodes >= a) & (mesh.mast_nodes < b)
    drops = mesh.dropper_nodes[(mesh.dropper_nodes >= a) & (mesh.dropper_nodes < b)]
    held = None if mesh.mw_held is None else mesh.mw_held[(mesh.mw_held >= a) & (mesh.mw_held < b)] - a
    return Mesh(
        x=mesh.x[a:b] - mesh.x[a],
        mast_nodes=mesh.mast_nodes[masts] - a,
        dropper_nodes=drops - a,
        elements_between_droppers=mesh.elements_between_droppers,
        mw_held=held,
        chains=None,
        mast_lift=mesh.lift[masts].copy(),
    )


def parts(design: Design, mesh: Mesh) -> list[Part]:
    """Each tension section of `design` (meshed as `mesh`) as a line of its own, first first."""
    out, first = [], 0
    for s, sec in enumerate(design.catenary.line().sections):
        n = sec.layout.n_droppers
        out.append(Part(design=section_design(design, s), mesh=chain_mesh(mesh, s), droppers=slice(first, first + n)))
        first += n
    return out
