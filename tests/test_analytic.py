"""The exact solutions of grsph.analytic against the reference numbers of docs/theory.md (reference values)."""

from __future__ import annotations

import numpy as np
import pytest

from grsph.analytic import kerr
from grsph.analytic import schwarzschild as sw

# (a, prograde) -> (r_isco, E_isco, L_isco), Bardeen, Press & Teukolsky 1972, evaluated with KerrGeoPy (6 digits)
ISCO = {
    (0.0, True): (6.0, 0.942809, 3.464102),
    (0.5, True): (4.23300, 0.917882, 2.902866),
    (0.9, True): (2.32088, 0.844247, 2.099785),
    (0.99, True): (1.45450, 0.735970, 1.568365),
    (0.5, False): (7.55458, 0.954858, -3.884213),
    (0.9, False): (8.71735, 0.961002, -4.168064),
}


@pytest.mark.parametrize(("a", "prograde"), list(ISCO))
def test_isco_radius_energy_angmom(a, prograde):
    """r_isco (BPT72) and the circular-orbit E, L there, to the 6 digits of the table."""
    r, e, lz = ISCO[(a, prograde)]
    assert kerr.r_isco(a, prograde) == pytest.approx(r, abs=1e-5)
    energy, angmom = kerr.circular_energy_angmom(kerr.r_isco(a, prograde), a, prograde)
    assert energy == pytest.approx(e, abs=1e-6)
    assert angmom == pytest.approx(lz, abs=1e-6)
    # and the ISCO is where kappa_r vanishes
    assert kerr.kappa_r(kerr.r_isco(a, prograde) * (1 + 1e-9), a, prograde) < 1e-4


def test_epicyclic_table():
    """Omega_phi, kappa_r, Omega_theta at (r, a) from Okazaki, Kato & Fukue 1987, evaluated with KerrGeoPy (9 digits)."""
    assert kerr.omega_phi(10, 0.9) == pytest.approx(3.07476822e-2, rel=1e-8)
    assert kerr.kappa_r(10, 0.9) == pytest.approx(2.38841217e-2, rel=1e-8)
    assert kerr.omega_theta(10, 0.9) == pytest.approx(2.93387998e-2, rel=1e-8)
    assert kerr.kappa_r(6, 0.9) == pytest.approx(4.16698121e-2, rel=1e-8)
    assert abs(kerr.omega_phi(10, 0.9, False)) == pytest.approx(3.25491414e-2, rel=1e-8)
    assert kerr.kappa_r(10, 0.9, False) == pytest.approx(1.25225819e-2, rel=1e-8)


def test_spherical_orbit_frequencies():
    """Exact nodal precession of inclined circular orbits at r = 10, 45 deg (KerrGeoPy's fundamental frequencies)."""
    for a, omega_nod in ((0.9, 1.5148e-3), (0.999, 1.6452e-3)):
        w_th, w_ph = kerr.spherical_orbit_frequencies(10.0, np.radians(45), a)
        assert w_ph - w_th == pytest.approx(omega_nod, rel=1e-4)  # 5 digits quoted
    # equatorial limit: Omega_theta and Omega_phi of the small-oscillation formulas
    w_th, w_ph = kerr.spherical_orbit_frequencies(10.0, np.pi / 2 - 1e-7, 0.9)
    assert w_th == pytest.approx(kerr.omega_theta(10, 0.9), rel=1e-10)
    assert w_ph == pytest.approx(kerr.omega_phi(10, 0.9), rel=1e-10)


def test_precession_of_phantom_orbit():
    """x0 = 90, v_y = 0.0521157 in Schwarzschild: 82.3925 deg per radial period, T_r = 2389.998 (Cutler, Kennefick & Poisson 1994)."""
    x0, vy = 90.0, 0.0521157
    ut = 1 / np.sqrt(1 - 2 / x0 - vy**2)
    energy, angmom = (1 - 2 / x0) * ut, x0 * vy * ut
    assert energy == pytest.approx(0.990202701240, rel=1e-11)
    assert angmom == pytest.approx(4.750015523045, rel=1e-11)
    assert np.degrees(sw.precession_per_orbit(energy, angmom)) == pytest.approx(82.3925, abs=1e-4)
    assert sw.radial_period(energy, angmom) == pytest.approx(2389.998, abs=1e-3)
    # the closed-form (E, L) of given turning points agree with the general Kerr solver at a = 0
    e1, l1 = sw.energy_angmom(10.0, 90.0)
    e2, l2 = kerr.eccentric_equatorial_constants(10.0, 90.0, 0.0)
    assert (e1, l1) == pytest.approx((e2, l2), rel=1e-12)


def test_radial_infall_times():
    """Infall from rest at r0 = 10: tau and t_BL to r = 6, 3, 2.1, and tau to 0 (MTW Sec. 31.4)."""
    np.testing.assert_allclose(
        sw.infall_proper_time([6, 3, 2.1, 0], 10), [26.2652, 32.4099, 33.5873, 35.1241], atol=1e-4
    )
    np.testing.assert_allclose(
        sw.infall_time_bl([6, 3, 2.1], 10), [30.7041, 40.9383, 47.1540], atol=1e-4
    )
    # Kerr-Schild time: equal to t_BL + 2 ln|r/2 - 1| - 2 ln(r0/2 - 1) away from r = 2, finite and smooth across it
    r = np.array([6.0, 3.0, 2.1])
    np.testing.assert_allclose(
        sw.infall_time_ks(r, 10),
        sw.infall_time_bl(r, 10) + 2 * np.log(r / 2 - 1) - 2 * np.log(4),
        rtol=1e-13,
    )
    near = sw.infall_time_ks(np.array([2.001, 2.0, 1.999]), 10)
    assert np.all(np.isfinite(near)) and np.all(np.diff(near) > 0)


@pytest.mark.parametrize("prograde", [True, False])
def test_prograde_means_co_rotating_for_either_sign_of_the_spin(prograde):
    """One convention: prograde = L_z parallel to the spin. Flipping a flips the rotation sense and
    leaves r_isco, r_photon, |Omega|, kappa, Omega_theta and E unchanged (a = +-0.9, r = 10)."""
    a, r = 0.9, 10.0
    assert kerr.r_isco(-a, prograde) == kerr.r_isco(a, prograde)
    assert kerr.r_photon(-a, prograde) == kerr.r_photon(a, prograde)
    assert (kerr.r_photon(a, prograde) < 3.0) == prograde  # 1.56 co-rotating, 3.91 counter-rotating
    assert kerr.omega_phi(r, -a, prograde) == -kerr.omega_phi(r, a, prograde)
    assert np.sign(kerr.omega_phi(r, a, prograde)) == (1 if prograde else -1)
    assert kerr.kappa_r(r, -a, prograde) == kerr.kappa_r(r, a, prograde)
    assert kerr.omega_theta(r, -a, prograde) == kerr.omega_theta(r, a, prograde)
    e_plus, l_plus = kerr.circular_energy_angmom(r, a, prograde)
    e_minus, l_minus = kerr.circular_energy_angmom(r, -a, prograde)
    assert e_minus == pytest.approx(e_plus, rel=1e-15) and l_minus == pytest.approx(
        -l_plus, rel=1e-15
    )
    _, l_ecc = kerr.eccentric_equatorial_constants(8.0, 20.0, -a, prograde)
    assert np.sign(l_ecc) == np.sign(l_minus)
