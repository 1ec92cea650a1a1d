"""Helpers on packed arrays (a vector of lanes, one variant each, per row), shared by the
explicit and Newmark drivers; generic over the lane width."""

from typing import Any

import warp as wp

f64 = wp.float64


@wp.func
def lane_get(x: Any, pk: int, i: int, l: int) -> f64:
    """Lane l of row i of pack pk."""
    return x[pk, i][l]


@wp.func
def lane_add(x: Any, pk: int, i: int, l: int, d: f64):
    """Add d to lane l of row i of pack pk, in place: on a CPU this is one scalar add in memory
    (copying the row out and back costs a store-forwarding stall per call, which made the
    Newmark kernel's window updates a third of a pack step with two pantographs)."""
    x[pk, i][l] += d


@wp.func
def wire_row(k: wp.array3d(dtype=f64), g: int, i: int, aw: Any, at: Any, bw: Any, bt: Any, cw: Any, ct: Any):
    """sum_k k[g, i, k] x_k over the six entries of a beam row: the deflection and rotation of
    the same wire at the nodes before (a), at (b) and after (c) the row's node, summed as a tree
    (a short dependency chain, so consecutive rows overlap): the tree of the full 11-entry band
    row with its zero entries left out, so the sum is the same to the last bit."""
    return ((k[g, i, 0] * aw + k[g, i, 1] * at) + (k[g, i, 2] * bw + k[g, i, 3] * bt)) + (
        k[g, i, 4] * cw + k[g, i, 5] * ct
    )


@wp.func
def wire_row_lanes(k: Any, pk: int, i: int, aw: Any, at: Any, bw: Any, bt: Any, cw: Any, ct: Any):
    """wire_row with each lane's own entries: k[pk, i, j] is a vector of lanes (mixed packs),
    multiplied lane by lane in the same tree."""
    return (
        (wp.cw_mul(k[pk, i, 0], aw) + wp.cw_mul(k[pk, i, 1], at))
        + (wp.cw_mul(k[pk, i, 2], bw) + wp.cw_mul(k[pk, i, 3], bt))
        + (wp.cw_mul(k[pk, i, 4], cw) + wp.cw_mul(k[pk, i, 5], ct))
    )
