"""Contact-wire irregularity: the drawn profiles' spectrum and rms, the kernels' profile, the
run against the float64 reference, and the campaign draw."""

import copy

import numpy as np
import pytest
import warp as wp
from scipy import signal

from warpcat.design.irregularity import Irregularity, components, profile
from warpcat.design.presets import preset
from warpcat.dynamics.batch import run_batch
from warpcat.kernels.common.elements import irregularity
from warpcat.reference.scipy_newmark import reference_run

f64 = wp.float64


@pytest.mark.parametrize("exponent", [0.0, 2.0, 3.0])
def test_drawn_profiles_have_their_rms_and_spectrum(exponent):
    """Over 20 km sampled every 0.1 m: the rms within 1 % of the asked one, 99 % of the power
    inside the wavelength band, and the spectrum's log-log slope across the band within 0.25 of
    -exponent; every seed its own profile."""
    x = np.arange(0.0, 20000.0, 0.1)
    profiles = []
    for seed in range(4):
        irr = Irregularity(rms=0.004, wavelength_min=4.0, wavelength_max=50.0, exponent=exponent, seed=seed)
        r = profile(components(irr), x)
        assert np.sqrt(np.mean(r**2)) == pytest.approx(0.004, rel=0.01)
        f, p = signal.welch(r, fs=10.0, nperseg=2**15)  # f: cycles per metre
        band = (f >= 1 / 50.0) & (f <= 1 / 4.0)
        assert np.sum(p[band]) > 0.99 * np.sum(p)
        # the cosines' power, binned to decades of wavenumber, falls as kappa^-exponent
        c = components(irr)
        slope = np.polyfit(np.log(c[:, 1]), np.log(c[:, 0] ** 2), 1)[0]
        assert slope == pytest.approx(-exponent, abs=1e-9)
        kept = band & (p > 0)
        fit = np.polyfit(np.log(f[kept]), np.log(p[kept]), 1)[0]
        assert fit == pytest.approx(-exponent, abs=0.25)
        profiles.append(r)
    assert not np.allclose(profiles[0], profiles[1])


@wp.kernel
def _profile(c: wp.array3d(dtype=f64), x: wp.array(dtype=f64), out: wp.array(dtype=f64)):
    i = wp.tid()
    out[i] = irregularity(c, 0, x[i])


def test_the_kernels_profile_is_the_hosts():
    c = components(Irregularity(rms=0.003, seed=5))
    x = np.linspace(0.0, 600.0, 1001)
    out = wp.zeros(len(x), dtype=f64)
    wp.launch(_profile, dim=len(x), inputs=[wp.array(c[None], dtype=f64), wp.array(x, dtype=f64), out])
    np.testing.assert_allclose(out.numpy(), profile(c, x), rtol=0, atol=1e-17)


def test_an_irregular_wire_runs_as_its_float64_reference():
    d = copy.deepcopy(preset("en50318-2002"))
    d.catenary.irregularity = Irregularity(rms=0.005, wavelength_min=3.0, wavelength_max=30.0, seed=11)
    d.validate()
    steps, dt = 3000, 2.5e-4
    w = run_batch(d, {"speed_kmh": [250.0]}, integrator="newmark", elements=15, dt=dt, max_steps=steps)
    r = reference_run(d, speed_kmh=250.0, elements=15, dt=dt, max_steps=steps)
    n = r.nrec(0)
    assert w.ok(0) and r.ok(0)
    measured = 6.9e-11  # the force record's largest difference, relative, when this test was written
    assert np.max(np.abs(w.fc[0, :n] - r.fc[0, :n])) < 3 * measured * np.max(np.abs(r.fc[0, :n]))
    plain = run_batch(preset("en50318-2002"), {"speed_kmh": [250.0]}, elements=15, dt=dt, max_steps=steps)
    assert np.max(np.abs(w.fc[0, :n] - plain.fc[0, :n])) > 5.0  # 5 mm of irregularity moves the force


def test_zero_rms_is_the_wire_as_designed_bitwise():
    a = preset("en50318-2002")
    b = copy.deepcopy(a)
    b.catenary.irregularity = Irregularity(rms=0.0, seed=3)
    b.validate()
    ra, rb = (run_batch(x, elements=6, dt=1e-3, max_steps=2000) for x in (a, b))
    assert np.array_equal(ra.fc, rb.fc)


def test_a_campaign_draws_a_profile_per_sample(tmp_path):
    from warpcat.campaigns.files import load
    from warpcat.design.io import design_to_toml

    d = copy.deepcopy(preset("en50318-2002"))
    d.catenary.irregularity = Irregularity(rms=0.004)
    design = tmp_path / "irr.toml"
    design.write_text(design_to_toml(d))
    camp = tmp_path / "c.toml"
    body = (
        f'[campaign]\nname = "irr"\ndesign = "{design}"\nsamples = 6\nseed = 7\nchunk = {{chunk}}\n'
        "[run]\nelements_between_droppers = 4\ndt = 1e-3\n"
        '[[grid]]\npath = "catenary.irregularity.rms"\nvalues = [0.002, 0.006]\n'
        '[[vary]]\npath = "catenary.irregularity.seed"\ndistribution = "seed"\n'
    )
    camp.write_text(body.format(chunk=64))
    c = load(camp)
    table = c.table()
    seeds = table["catenary.irregularity.seed"]
    assert seeds.dtype == np.int64 and len(set(seeds[:6].tolist())) == 6
    assert np.array_equal(seeds[:6], seeds[6:])  # common random numbers across the grid
    (chunk,) = c.chunks(table)  # the rms and the seed vary inside one batch
    job = c.job(chunk, table)
    irr = job.overrides["irregularity"]
    assert irr.shape == (12, 64, 3)
    np.testing.assert_allclose(irr[6, :, 0], 3 * irr[0, :, 0])  # amplitudes scale with the rms
    assert not np.array_equal(irr[0, :, 2], irr[1, :, 2])  # each sample its own phases
    camp.write_text(body.format(chunk=4))
    assert np.array_equal(load(camp).table()["catenary.irregularity.seed"], seeds)  # keyed, not by chunk


def test_each_profile_presses_the_pantograph_on_where_its_wire_is():
    """Variants that differ only in their profile have their own step-2 state: the head sits
    on the installed wire, its height plus the profile at the start, F_c / k_c above it."""
    from warpcat.design.variants import make_variants
    from warpcat.dynamics.prepare import prepare
    from warpcat.fem import assembly as asm

    d = copy.deepcopy(preset("en50318-2002"))
    d.catenary.irregularity = Irregularity(rms=0.01)
    d.validate()
    comps = [components(Irregularity(rms=0.01, seed=s)) for s in (1, 2)]
    prep = prepare(d, make_variants(d, 90, {"irregularity": comps}), "newmark", 6)
    assert prep.step2[0] != prep.step2[1]
    x0 = d.span_range()[0]
    n = asm.contact_vector(prep.mesh, x0)
    for v in (0, 1):
        st = prep.states[v]
        wire = n @ (st.y1 + st.u2) + profile(comps[v], np.array([x0]))[0]
        assert st.y_panto[0] - wire == pytest.approx(st.contact_force[0] / 5.0e4, rel=1e-9)
