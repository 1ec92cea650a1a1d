"""Each dropper's response to a unit load pair, solved on a window around it with the step
matrix's band factor (the set-up's way), against the full sparse solve."""

import numpy as np
import pytest
import warp as wp

from warpcat.design.presets import preset
from warpcat.design.variants import make_variants, stage_first, variant_data
from warpcat.device import init_warp
from warpcat.dynamics.integrators.newmark_influence import group_influence, windowed_influence
from warpcat.fem.band import to_band
from warpcat.fem.mesh import HALF_BANDWIDTH, build_mesh
from warpcat.kernels.common.banded import ldlt_factor
from warpcat.statics.groups import make_group


@pytest.mark.parametrize(("elements", "dt"), [(30, 1.25e-4), (4, 1e-3)])
def test_windowed_responses_equal_the_full_solve(elements, dt):
    init_warp()
    d = preset("en50318-2002")
    var = make_variants(d, d.catenary.layout().n_droppers, {"cw_tension": [19600.0, 20400.0]})
    first, offsets = stage_first(d.train), np.array([p.offset for p in d.train])
    mesh = build_mesh(d.catenary, elements)
    x0, _ = d.span_range()
    groups = [make_group(mesh, d.catenary, variant_data(d, var, v, first, offsets), x0) for v in range(2)]
    matrices = [g.step_matrix(mesh, dt) for g in groups]
    band = wp.array(np.stack([to_band(A, HALF_BANDWIDTH) for A in matrices]), dtype=wp.float64)
    wp.launch(ldlt_factor, dim=2, inputs=[band])
    b = band.numpy()
    b[:, :, 0] = 1.0 / b[:, :, 0]
    windowed = windowed_influence(mesh, groups, b)
    for g, A, w in zip(groups, matrices, windowed):
        full = group_influence(mesh, g, A)
        assert (w.window, w.reach) == (full.window, full.reach)
        assert np.max(np.abs(w.t - full.t)) <= 1e-12 * np.max(np.abs(full.t))
        assert np.max(np.abs(w.g - full.g)) <= 1e-12 * np.max(np.abs(full.g))
    assert not np.array_equal(windowed[0].t, windowed[1].t)  # each group its own
