"""Where the variants of a batch sit on the device: packs of LANES variants side by side in
memory (`[pack, dof]` of LANES-wide float64 vectors), so that one kernel thread advances a
whole pack with the same arithmetic in every lane (docs/model.md §5.4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LANES = 8
"""Variants per pack: one AVX-512 register of float64."""
PAD = 5
"""Zero rows past the end of the packed state (the half-bandwidth), read by the passes."""


@dataclass
class Slots:
    """Device slots of a batch: which variant sits in each, in packs of `lanes`."""

    order: np.ndarray
    """Batch variant of every device slot, shape (nslot,); a short pack is filled with copies
    of its last variant, whose results are dropped."""
    lanes: int
    """Variants per pack."""
    mixed: bool
    """Packs may hold variants of several matrix groups."""

    @property
    def nslot(self) -> int:
        return len(self.order)

    @property
    def npack(self) -> int:
        return len(self.order) // self.lanes

    @property
    def packing(self) -> str:
        """'scalar' (a variant a thread), 'group' (packs of one matrix group) or 'mixed'."""
        return "scalar" if self.lanes == 1 else "mixed" if self.mixed else "group"

    def slot_of(self, nv: int) -> np.ndarray:
        """First device slot of each batch variant (-1: none), shape (nv,)."""
        slot = np.full(nv, -1, dtype=int)
        for k in range(len(self.order) - 1, -1, -1):
            slot[self.order[k]] = k
        return slot


def make_slots(groups: np.ndarray, run_ok: np.ndarray, lanes: int, mixed: bool = False) -> Slots:
    """The runnable variants sorted by matrix group (`groups`: group of each variant), in packs
    of `lanes` of one group (mixed: of any groups). Variants that cannot run get no slot."""
    order: list[int] = []
    ok = np.flatnonzero(run_ok)
    for g in np.unique(groups[ok]):
        members = [int(v) for v in ok if groups[v] == g]
        pad = 0 if mixed else (-len(members)) % lanes
        order += members + [members[-1]] * pad
    if mixed and order:
        order += [order[-1]] * ((-len(order)) % lanes)
    if not order:  # nothing runs: one idle slot keeps the arrays non-empty
        order = [0] * lanes
    return Slots(order=np.asarray(order, dtype=int), lanes=lanes, mixed=mixed)


def interleave(per_group: np.ndarray, slot_group: np.ndarray, lanes: int) -> np.ndarray:
    """Rows of each slot's group side by side: out[pack, ..., lane] = per_group[group of the
    slot pack * lanes + lane, ...]."""
    x = per_group[slot_group]
    x = x.reshape((len(slot_group) // lanes, lanes) + per_group.shape[1:])
    return np.ascontiguousarray(np.moveaxis(x, 1, -1))
