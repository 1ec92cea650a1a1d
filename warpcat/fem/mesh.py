"""Finite-element mesh of the two wires on one shared grid of x-nodes.

Every mast and dropper point is a node. Both wires use the same x-nodes, so an
element e joins nodes e and e+1 of each wire, and a dropper joins the contact-wire
and messenger-wire nodes of the same index. A line of several tension sections is a chain
of nodes a section (warpcat.design.sections), one after the other: no element joins the last
node of a chain to the first of the next. Degrees of freedom per node (docs/model.md §2,
linearised vertical model): ``[w_cw, theta_cw, w_mw, theta_mw]``; this interleaved
order keeps the half-bandwidth of every matrix at 5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from warpcat.design.spec import Catenary

DOF_PER_NODE = 4
CW, MW = 0, 1
HALF_BANDWIDTH = 5
"""Largest |i - j| of a nonzero K_ij or M_ij in the interleaved dof order."""


def dof(node, wire: int, rotation: bool = False):
    """Global index of the vertical (or rotation) dof of `wire` at `node`."""
    return DOF_PER_NODE * np.asarray(node) + 2 * wire + int(rotation)


@dataclass(frozen=True)
class Mesh:
    """Nodes and elements shared by the contact and messenger wires."""

    x: np.ndarray
    """Node positions [m], shape (nnode,), increasing."""
    mast_nodes: np.ndarray
    """Node index of each mast k = 0..n_spans, shape (n_spans + 1,)."""
    dropper_nodes: np.ndarray
    """Node index of each dropper of the line, span by span, shape (ndropper,)."""
    elements_between_droppers: int
    """Element count of the longest dropper interval [-]."""
    mw_held: np.ndarray | None = None
    """Nodes where the MW is held at the encumbrance (its vertical dof fixed); None: every mast."""
    chains: np.ndarray | None = None
    """First node of each tension section's chain and the node count last, shape
    (nsection + 1,); None: one chain."""
    mast_lift: np.ndarray | None = None
    """Contact-wire lift above the working height at each mast of `mast_nodes` [m]; None: 0."""

    @property
    def chain_starts(self) -> np.ndarray:
        """First node of each chain and the node count last."""
        return np.array([0, len(self.x)]) if self.chains is None else self.chains

    @property
    def nchain(self) -> int:
        return len(self.chain_starts) - 1

    @property
    def elements(self) -> np.ndarray:
        """First node of each element: every node but each chain's last, shape (nelem,)."""
        if self.chains is None:
            return np.arange(len(self.x) - 1)
        c = self.chains
        return np.concatenate([np.arange(a, b - 1) for a, b in zip(c[:-1], c[1:])])

    @property
    def ends(self) -> np.ndarray:
        """The two end nodes of each chain (its anchors), shape (2 nchain,)."""
        c = self.chain_starts
        return np.stack([c[:-1], c[1:] - 1], axis=1).ravel()

    @property
    def lift(self) -> np.ndarray:
        """mast_lift, zeros where None."""
        return np.zeros(len(self.mast_nodes)) if self.mast_lift is None else self.mast_lift

    @property
    def nnode(self) -> int:
        return len(self.x)

    @property
    def nelem(self) -> int:
        return len(self.x) - self.nchain

    @property
    def ndof(self) -> int:
        return DOF_PER_NODE * len(self.x)

    @property
    def h(self) -> np.ndarray:
        """Element lengths [m], shape (nelem,)."""
        if self.chains is None:
            return np.diff(self.x)
        e = self.elements
        return self.x[e + 1] - self.x[e]

    @property
    def fixed_dofs(self) -> np.ndarray:
        """Dofs held at their static value: CW vertical at both ends of each section (the line's
        two ends where it has one), MW vertical at every mast (at those ends only where the
        messenger's supports are elastic)."""
        ends = self.ends
        held = self.mast_nodes if self.mw_held is None else self.mw_held
        return np.sort(np.concatenate([dof(ends, CW), dof(held, MW)]))

    @property
    def mw_sprung(self) -> np.ndarray:
        """Mast nodes whose MW hangs on an elastic support (none where every mast holds it)."""
        held = self.mast_nodes if self.mw_held is None else self.mw_held
        return np.setdiff1d(self.mast_nodes, held)

    def element_at(self, xp: float, chain: int = 0) -> int:
        """First node of the element of `chain` containing x (its last element for x at or past
        its end, its first before its start)."""
        a, b = self.chain_starts[chain], self.chain_starts[chain + 1]
        return int(a + np.clip(np.searchsorted(self.x[a:b], xp, side="right") - 1, 0, b - a - 2))

    def chain_reach(self, chain: int) -> tuple[float, float]:
        """First and last node position of `chain` [m]."""
        c = self.chain_starts
        return float(self.x[c[chain]]), float(self.x[c[chain + 1] - 1])


def build_mesh(catenary: Catenary, elements_between_droppers: int) -> Mesh:
    """Mesh with `elements_between_droppers` elements in the longest interval between
    adjacent mast/dropper points of the line and max(1, round(n l / l_longest)) in the others;
    a chain of nodes per tension section."""
    line = catenary.line()
    lay = catenary.layout()
    longest = max(float(np.diff(np.concatenate([[0.0], p, [L]])).max()) for p, L in zip(lay.positions, lay.lengths))
    x: list[np.ndarray] = []
    mast_nodes, dropper_nodes, chains, lift = [], [], [], []
    first = 0
    for sec in line.sections:
        chains.append(first)
        own = sec.layout
        points = [np.concatenate([[0.0], p, [L]]) for p, L in zip(own.positions, own.lengths)]
        for p, L, m0 in zip(points, own.lengths, sec.masts):
            lengths = np.diff(p)
            counts = np.maximum(1, np.rint(elements_between_droppers * lengths / longest)).astype(int)
            span_x = [p[0]]
            for i, (a, ell, n) in enumerate(zip(p[:-1], lengths, counts)):
                span_x.extend(a + ell * np.arange(1, n + 1) / n)
                if i < len(lengths) - 1:
                    dropper_nodes.append(first + len(span_x) - 1)
            span_x = np.asarray(span_x)
            span_x[-1] = L
            mast_nodes.append(first)
            x.append(m0 + span_x[:-1])
            first += len(span_x) - 1
        mast_nodes.append(first)
        x.append(sec.masts[-1:])
        lift.append(sec.lift)
        first += 1
    one = len(line.sections) == 1
    chains.append(first)
    ends = np.asarray(chains[:-1] + [c - 1 for c in chains[1:]])
    return Mesh(
        x=np.concatenate(x),
        mast_nodes=np.asarray(mast_nodes),
        dropper_nodes=np.asarray(dropper_nodes, dtype=int),
        elements_between_droppers=elements_between_droppers,
        mw_held=None if catenary.messenger_support is None else np.sort(ends),
        chains=None if one else np.asarray(chains),
        mast_lift=None if one else np.concatenate(lift),
    )
