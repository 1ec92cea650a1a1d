"""SPEC §6 checks with known answers on the FE matrices of warpcat.assembly."""

import math

import numpy as np
import pytest
import scipy.linalg as sla

from warpcat import assembly as asm


def _pinned_beam(length, n, EI, T, rho):
    """K and M of one pinned-pinned tensioned beam (dofs w, theta per node), BCs removed."""
    h = np.full(n, length / n)
    ndof = 2 * (n + 1)
    K, M = np.zeros((ndof, ndof)), np.zeros((ndof, ndof))
    for e, (ke, me) in enumerate(zip(asm.beam_stiffness(h, EI, T), asm.beam_mass(h, rho))):
        d = slice(2 * e, 2 * e + 4)
        K[d, d] += ke
        M[d, d] += me
    keep = [i for i in range(ndof) if i not in (0, ndof - 2)]
    return K[np.ix_(keep, keep)], M[np.ix_(keep, keep)]


def _omega(length, n_mode, EI, T, rho):
    """omega_n of a pinned tensioned beam (SPEC §6)."""
    return (n_mode * math.pi / length) ** 2 * math.sqrt(EI / rho) * math.sqrt(
        1 + T * length**2 / (EI * n_mode**2 * math.pi**2))


@pytest.mark.parametrize("length, n_elem", [(60.0, 60), (3.0, 8)])
def test_tensioned_beam_first_three_frequencies(length, n_elem):
    EI, T, rho = 195.0, 20000.0, 1.35
    K, M = _pinned_beam(length, n_elem, EI, T, rho)
    w = np.sqrt(sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 2]))
    exact = [_omega(length, n, EI, T, rho) for n in (1, 2, 3)]
    assert np.allclose(w, exact, rtol=5e-3, atol=0)
    if length < 10:
        # on a short beam bending is far from negligible, so the check sees EI
        w_string = np.array([n * math.pi / length * math.sqrt(T / rho) for n in (1, 2, 3)])
        assert not np.allclose(w, w_string, rtol=5e-3, atol=0)


def test_string_wave_speed():
    """Phase speed omega/k of a taut string (EI = 0) equals sqrt(T / rho A)."""
    length, T, rho = 60.0, 20000.0, 1.35
    K, M = _pinned_beam(length, 40, 0.0, T, rho)
    w = np.sqrt(sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 4]))
    k = np.arange(1, 6) * math.pi / length
    assert np.allclose(w / k, math.sqrt(T / rho), rtol=1e-3)


def test_static_sag_of_a_string():
    """Mid-span sag of a string under self-weight: w l^2 / (8 T)."""
    length, T, rho = 60.0, 20000.0, 1.35
    n = 30
    h = np.full(n, length / n)
    ndof = 2 * (n + 1)
    K, f = np.zeros((ndof, ndof)), np.zeros(ndof)
    for e, (ke, fe) in enumerate(zip(asm.beam_stiffness(h, 0.0, T), asm.beam_gravity(h, rho))):
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += ke
        f[2 * e:2 * e + 4] += fe
    keep = [i for i in range(ndof) if i not in (0, ndof - 2)]
    y = np.zeros(ndof)
    y[keep] = np.linalg.solve(K[np.ix_(keep, keep)], f[keep])
    sag = -y[2 * (n // 2)]
    assert sag == pytest.approx(rho * 9.81 * length**2 / (8 * T), rel=1e-9)


def test_hrz_mass_conserves_total_mass():
    h = np.array([0.5, 0.7, 1.1])
    m = asm.beam_mass_hrz(h, 1.35)
    assert m[:, [0, 2]].sum() == pytest.approx(1.35 * h.sum())
    assert asm.beam_mass(h, 1.35)[:, [0, 2]][:, :, [0, 2]].sum() == pytest.approx(1.35 * h.sum())
