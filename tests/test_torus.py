"""Tier 1: the Fishbone-Moncrief torus of grsph.analytic.torus against REFERENCES.md Sec. 5.1 and Kerr orbits."""

from __future__ import annotations

import numpy as np
import pytest

from grsph.analytic import torus


@pytest.mark.parametrize(
    ("spin", "ell", "dell", "hmax", "dh"),
    [(0.9375, 4.2812844685, 5e-11, 1.0169983, 5e-8), (0.0, 4.6188022, 5e-8, 1.00076, 5e-6)],
)
def test_fm_torus_matches_the_reference_numbers(spin, ell, dell, hmax, dh):
    """r_in = 6, r_max = 12: l, the enthalpy at r_max (to half a unit of their last printed digit) and the equatorial
    outer edge (42.0 and 15.05, to 0.01) as tabulated."""
    assert torus.angular_momentum(12.0, spin) == pytest.approx(ell, abs=dell)
    assert np.exp(torus.log_enthalpy(12.0, np.pi / 2, 6.0, 12.0, spin)) == pytest.approx(
        hmax, abs=dh
    )
    rout = 42.0 if spin else 15.05
    assert torus.outer_edge(6.0, 12.0, spin) == pytest.approx(rout, abs=0.01)


@pytest.mark.parametrize(("spin", "rin"), [(0.0, 6.0), (0.9375, 6.0), (-0.5, 9.0)])
def test_fm_torus_pressure_maximum_is_a_circular_orbit(spin, rin):
    """Between r_in and 30M the enthalpy peaks at r_max = 12 on the equator, and the gas there turns at the Keplerian
    Omega = 1/(r^(3/2) + a) (BL), to 1e-12: l is the circular orbit's u^t u_phi (FM76 eq. 3.8). (Retrograde
    a = -0.5: r_in = 9, outside its ISCO at 7.55M.)"""
    r = np.linspace(rin, 30.0, 20001)
    lnh = torus.log_enthalpy(r, np.pi / 2, rin, 12.0, spin)
    assert r[np.argmax(lnh)] == pytest.approx(12.0, abs=2e-3)
    a, r0 = spin, 12.0
    _, _, uphi = torus.state(np.array([r0]), np.array([np.pi / 2]), rin, 12.0, spin, 13 / 9, 1e-3)
    # equatorial BL metric: g_tt = -(1 - 2/r), g_tphi = -2a/r, g_phiphi = r^2 + a^2 + 2a^2/r
    gtt, gtp, gpp = -(1 - 2 / r0), -2 * a / r0, r0**2 + a * a + 2 * a * a / r0
    # u^t from g_tt ut^2 + 2 g_tphi ut uphi + g_phiphi uphi^2 = -1
    qa, qb, qc = gtt, 2 * gtp * uphi[0], gpp * uphi[0] ** 2 + 1
    ut = (-qb - np.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    assert uphi[0] / ut == pytest.approx(1 / (r0**1.5 + a), rel=1e-12)


def test_fm_torus_density_vanishes_outside():
    """rho = 0 outside ln h > 0 and inside r_in; P = kappa rho^gamma inside."""
    r = np.array([5.0, 12.0, 60.0])
    rho, p, _ = torus.state(r, np.full(3, np.pi / 2), 6.0, 12.0, 0.9375, 13 / 9, 1e-3)
    assert rho[0] == 0 and rho[2] == 0 and rho[1] > 0
    assert p[1] == pytest.approx(1e-3 * rho[1] ** (13 / 9), rel=1e-14)
