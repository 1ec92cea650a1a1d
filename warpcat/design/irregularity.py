"""Contact-wire irregularity: the installed contact wire's vertical deviation from its design
position, a random profile drawn from a spectrum over a band of wavelengths.

The profile is a sum of K cosines, r(x) = sum_k a_k cos(kappa_k x + phi_k) [m]: wavenumbers
kappa_k = 2 pi / lambda at the centres of K equal cells between 2 pi / wavelength_max and
2 pi / wavelength_min, amplitudes a_k proportional to sqrt(S(kappa_k)) with the one-sided
spectrum S(kappa) ~ kappa^-exponent and scaled so that sum_k a_k^2 / 2 = rms^2, phases phi_k
uniform in [0, 2 pi) from the generator of `seed`. The contact sees the wire at its height plus
r(x) (docs/model.md §2.7): the profile is where the installed wire is, the wire's statics and
waves are the model's as before. Host twin of the kernels' elements.irregularity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from warpcat.checks import check_int_range
from warpcat.errors import DesignError


@dataclass
class Irregularity:
    """A random contact-wire irregularity profile (module docstring)."""

    rms: float = 0.0
    """Root mean square of the vertical deviation [m]."""
    wavelength_min: float = 3.0
    """Shortest wavelength of the band [m]."""
    wavelength_max: float = 60.0
    """Longest wavelength of the band [m]."""
    exponent: float = 2.0
    """The spectrum falls as wavenumber^-exponent across the band [-]."""
    components: int = 64
    """Cosines of the profile [-]."""
    seed: int = 0
    """Seed of the phases; a campaign draws one per sample (distribution = "seed")."""

    def validate(self, path: str) -> None:
        if not (isinstance(self.rms, (int, float)) and math.isfinite(self.rms) and self.rms >= 0):
            raise DesignError(f"{path}.rms", self.rms, "must be a finite number >= 0 m")
        lo, hi = self.wavelength_min, self.wavelength_max
        if not (isinstance(lo, (int, float)) and math.isfinite(lo) and lo > 0):
            raise DesignError(f"{path}.wavelength_min", lo, "must be a finite number > 0 m")
        if not (isinstance(hi, (int, float)) and math.isfinite(hi) and hi > lo):
            raise DesignError(f"{path}.wavelength_max", hi, f"must be finite and above wavelength_min = {lo} m")
        if not (isinstance(self.exponent, (int, float)) and math.isfinite(self.exponent)):
            raise DesignError(f"{path}.exponent", self.exponent, "must be a finite number")
        check_int_range(f"{path}.components", self.components, 1, 4096)
        check_int_range(f"{path}.seed", self.seed, 0, 2**63 - 1)


def components(irr: Irregularity | None) -> np.ndarray:
    """(amplitude [m], wavenumber [rad/m], phase [rad]) of each cosine, shape (K, 3); one cosine
    of zero amplitude without an irregularity."""
    if irr is None or irr.rms == 0.0:
        return np.zeros((1 if irr is None else irr.components, 3))
    k_lo, k_hi = 2 * math.pi / irr.wavelength_max, 2 * math.pi / irr.wavelength_min
    n = irr.components
    kappa = k_lo + (np.arange(n) + 0.5) * (k_hi - k_lo) / n
    weight = kappa ** (-float(irr.exponent))
    amp = np.sqrt(2.0 * weight / np.sum(weight)) * irr.rms  # sum a^2 / 2 = rms^2
    phase = np.random.default_rng(irr.seed).uniform(0.0, 2 * math.pi, n)
    return np.stack([amp, kappa, phase], axis=1)


def profile(c: np.ndarray, x) -> np.ndarray:
    """r(x) [m] of the components `c` (components()) at positions x [m]."""
    x = np.asarray(x, dtype=np.float64)
    out = np.zeros_like(x)
    for a, k, p in c:
        out = out + a * np.cos(k * x + p)
    return out
