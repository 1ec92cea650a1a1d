"""Batch invariance and sharing: a variant's result does not depend on the batch around it,
and what variants share is computed once."""

import numpy as np
import pytest

from warpcat.design.presets import preset
from warpcat.design.variants import make_variants
from warpcat.dynamics import prepare as mdl
from warpcat.dynamics.batch import run_batch
from warpcat.post.en50318 import force_statistics


def mixed_batch(nv: int = 64, seed: int = 3) -> dict:
    """Speeds, tensions, dropper errors and pantograph data all varying, so the batch holds
    several matrix groups, packs of different speeds and slack droppers."""
    rng = np.random.default_rng(seed)
    return {
        "speed_kmh": rng.uniform(200.0, 300.0, nv),
        "cw_tension": rng.choice([19000.0, 20000.0, 21000.0], nv),
        "dropper_offset": rng.normal(0.0, 0.005, (nv, 90)),
        "stage_stiffness": np.stack([rng.uniform(3800.0, 4600.0, nv), np.full(nv, 50.0)], axis=1),
        "contact_stiffness": rng.uniform(4e4, 6e4, nv),
    }


@pytest.mark.parametrize("integrator", ["newmark", "explicit"])
def test_a_variant_alone_and_in_a_mixed_batch_gives_the_same_result(design, integrator):
    ov = mixed_batch()
    steps = 1500
    batch = run_batch(design, ov, integrator=integrator, max_steps=steps)
    assert all(batch.ran(v) for v in range(64))
    for v in (0, 37, 63):
        alone = run_batch(design, {k: a[v : v + 1] for k, a in ov.items()}, integrator=integrator, max_steps=steps)
        n = alone.nrec(0)
        assert alone.dt == batch.dt and n == batch.nrec(v) > 0
        assert np.array_equal(alone.fc[0, :n], batch.fc[v, :n])
        assert np.array_equal(alone.panto[0, :n], batch.panto[v, :n])
        assert np.array_equal(alone.mast[0, :n], batch.mast[v, :n])
        assert alone.n_loss[0] == batch.n_loss[v] and alone.max_iterations[0] == batch.max_iterations[v]
        assert force_statistics(alone.fc[0, :n]) == force_statistics(batch.fc[v, :n])


def test_dropper_variants_share_one_matrix_group_and_step2_comes_per_variant(design):
    rng = np.random.default_rng(1)
    var = make_variants(
        design, 90, {"dropper_offset": rng.normal(0.0, 0.005, (12, 90)), "speed_kmh": np.linspace(200, 300, 12)}
    )
    prep = mdl.prepare(design, var, "newmark", 8)
    assert len(prep.group) == 1 and np.all(prep.groups == 0)
    assert len(prep.y1) == 12 and len(prep.statics) == 12
    # a speed change alone shares every table
    var = make_variants(design, 90, {"speed_kmh": np.linspace(200, 300, 12)})
    prep = mdl.prepare(design, var, "newmark", 8)
    assert len(prep.group) == len(prep.y1) == len(prep.statics) == 1


def test_explicit_step_comes_from_the_design_not_the_batch(design):
    """A stiffer variant in the batch does not shrink the others' step; it is flagged when the
    design's step is above its own limit, and the rest of the batch runs."""
    alone = run_batch(design, integrator="explicit", max_steps=5)
    batch = run_batch(design, {"contact_stiffness": [5.0e4, 5.0e7]}, integrator="explicit", max_steps=5)
    assert batch.dt == alone.dt
    assert batch.ran(0) and not batch.ran(1)
    assert "stability limit" in batch.messages[1] and "run.dt" in batch.messages[1]


@pytest.mark.parametrize("own_mass", [False, True])
def test_mixed_packs_give_the_scalar_result_when_every_variant_has_its_own_tensions(design, own_mass):
    """Tensions drawn per variant: every variant its own matrix group. The default packing is
    then mixed packs (lanes of different groups), bitwise equal to a variant a thread; with
    the CW density drawn too, each lane also reads its own mass rows (MIXED_ALL)."""
    rng = np.random.default_rng(5)
    nv = 16
    ov = {
        "cw_tension": 20000.0 * (1 + rng.uniform(-0.02, 0.02, nv)),
        "mw_tension": 16000.0 * (1 + rng.uniform(-0.02, 0.02, nv)),
        "dropper_offset": rng.normal(0.0, 0.005, (nv, 90)),
        "speed_kmh": rng.uniform(240.0, 260.0, nv),
    }
    if own_mass:
        ov["cw_density"] = design.catenary.contact_wire.linear_density * (1 + rng.uniform(-0.02, 0.02, nv))
    mixed = run_batch(design, ov, max_steps=1500)
    scalar = run_batch(design, ov, max_steps=1500, lanes=1)
    assert mixed.packing == "mixed" and scalar.packing == "scalar"
    assert all(mixed.ran(v) for v in range(nv))
    for name in ("fc", "panto", "mast", "n_loss", "max_iterations"):
        assert np.array_equal(getattr(mixed, name), getattr(scalar, name)), name
    # and a pack of one group still runs as one
    assert run_batch(design, {"speed_kmh": np.linspace(240.0, 260.0, 16)}, max_steps=2).packing == "group"


def test_recording_the_analysis_masts_only_keeps_their_traces_and_the_uplift():
    """masts='analysis' (studies) records the CW at the analysis section's masts only: the
    same traces as a run recording every mast, the same statistics, less memory; a bad
    value is refused by name."""
    import copy

    from warpcat.errors import DesignError
    from warpcat.post.en50318 import analysis_masts, run_statistics

    design = copy.deepcopy(preset("en50318-2002"))
    design.run.analysis_start, design.run.analysis_end = 40.0, 120.0  # reached by a short run
    ov = {"speed_kmh": [250.0, 280.0]}
    every = run_batch(design, ov, integrator="explicit", elements=15, max_steps=2000)
    some = run_batch(design, ov, integrator="explicit", elements=15, max_steps=2000, masts="analysis")
    inside = analysis_masts(every.mesh, design)
    assert 0 < len(inside) < len(every.masts) and np.array_equal(some.masts, inside)
    assert np.array_equal(some.mast, every.mast[:, :, inside])
    assert np.array_equal(some.fc, every.fc)
    for v in range(2):
        assert run_statistics(some, v) == run_statistics(every, v)
    assert some.device_bytes < every.device_bytes
    with pytest.raises(DesignError, match="masts"):
        run_batch(design, ov, max_steps=2, masts="some")


@pytest.mark.parametrize("integrator", ["newmark", "explicit"])
def test_a_train_variant_alone_in_group_packs_and_in_mixed_packs_gives_the_same_result(integrator):
    """The new per-variant fields, each pantograph's uplift and contact stiffness and the
    contact-wire irregularity, hold batch invariance: a variant alone equals the same variant
    in a batch, in packs of one group and (Newmark, tensions drawn) in mixed packs."""
    import copy

    from warpcat.design.irregularity import Irregularity, components

    d = copy.deepcopy(preset("en50318-2002"))
    second = copy.deepcopy(d.pantograph)
    second.offset = 40.0
    d.pantographs, d.pantograph = [d.pantograph, second], None
    d.catenary.irregularity = Irregularity(rms=0.003)
    d.validate()
    rng = np.random.default_rng(8)
    nv = 16
    ov = {
        "speed_kmh": rng.uniform(220.0, 280.0, nv),
        "uplift_force": rng.uniform(100.0, 140.0, (nv, 2)),
        "contact_stiffness": rng.uniform(4e4, 6e4, (nv, 2)),
        "irregularity": np.stack([components(Irregularity(rms=0.003, seed=int(s))) for s in range(nv)]),
    }
    if integrator == "newmark":
        ov["cw_tension"] = 20000.0 * (1 + rng.uniform(-0.02, 0.02, nv))  # every variant its own group
    steps, kw = 1500, {"integrator": integrator, "elements": 6}
    batch = run_batch(d, ov, max_steps=steps, **kw)
    assert all(batch.ran(v) for v in range(nv))
    assert batch.packing == ("mixed" if integrator == "newmark" else "group")
    for v in (0, 7, 15):
        alone = run_batch(d, {k: a[v : v + 1] for k, a in ov.items()}, max_steps=steps, **kw)
        n = alone.nrec(0)
        for q in range(2):
            assert np.array_equal(alone.pantograph(q).fc[0, :n], batch.pantograph(q).fc[v, :n])
        assert np.array_equal(alone.panto[0, :n], batch.panto[v, :n])
        assert np.array_equal(alone.mast[0, :n], batch.mast[v, :n])
