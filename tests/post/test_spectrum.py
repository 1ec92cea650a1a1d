"""The contact-force spectrum: a known sine, and the PSD's integral against the variance of the
same record in real runs."""

import json

import numpy as np
import pytest

from warpcat.cli.main import main
from warpcat.post.spectrum import passing_frequencies, psd

FAST = ["--elements", "4", "--dt", "1e-3"]


def test_a_sine_s_power_lands_at_its_frequency():
    fs, hz, amp = 1000.0, 12.5, 3.0
    t = np.arange(2000) / fs
    f, p = psd(100.0 + amp * np.sin(2 * np.pi * hz * t), fs)
    assert f[np.argmax(p)] == pytest.approx(hz, abs=f[1])
    assert np.sum(p) * f[1] == pytest.approx(amp**2 / 2, rel=0.02)  # the mean is not power


@pytest.mark.parametrize("speed", [250.0, 300.0])
def test_the_spectrum_s_integral_is_the_variance_of_the_record(speed, capsys, tmp_path):
    png = tmp_path / "f.png"
    assert main(["run", "--speed", f"{speed:g}", "--json", "--plot", str(png)] + FAST) == 0
    out = json.loads(capsys.readouterr().out)
    s = out["spectrum"]
    assert s["variance_N2"] == pytest.approx(out["std_N"] ** 2, rel=1e-12)  # the same record
    assert s["integral_N2"] == pytest.approx(s["variance_N2"], rel=0.05)
    assert len(s["frequency_hz"]) == len(s["psd_N2_per_hz"]) and s["frequency_hz"][0] == 0.0
    from warpcat.design.presets import preset

    span, dropper = passing_frequencies(speed, preset("en50318-2002").catenary, (240.0, 360.0))
    assert s["span_passing_hz"] == span == pytest.approx(speed / 3.6 / 60.0, rel=1e-15)
    assert s["dropper_passing_hz"] == dropper == pytest.approx(9 * span, rel=1e-15)
    assert png.stat().st_size > 10_000
