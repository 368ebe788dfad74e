"""The Lane-Emden solutions of grsph.analytic.polytrope against exact and tabulated values."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from grsph.analytic.polytrope import lane_emden

#: n -> (xi_1, -xi_1^2 theta'(xi_1)), Horedt 2004 (Polytropes, table 2.5.1), 9-10 digits
TABLE = {
    1.5: (3.65375374, 2.71405512),
    3.0: (6.89684862, 2.01823596),
    4.0: (14.9715463, 1.79722998),
}


def test_exact_solutions_n0_n1():
    """n = 0 (theta = 1 - xi^2/6, xi_1 = sqrt 6) and n = 1 (theta = sin xi/xi, xi_1 = pi): surface to
    1e-12 and profile to 1e-10."""
    for n, xi1, theta in (
        (0.0, np.sqrt(6.0), lambda x: 1 - x**2 / 6),
        (1.0, np.pi, lambda x: np.sinc(x / np.pi)),
    ):
        le = lane_emden(n)
        assert le.xi1 == pytest.approx(xi1, abs=1e-12)
        xi = np.linspace(0, 0.999 * xi1, 400)
        np.testing.assert_allclose(le.theta(xi), theta(xi), atol=1e-10)


@pytest.mark.parametrize("n", list(TABLE))
def test_surface_and_mass_constant_against_the_table(n):
    """xi_1 and omega_n = -xi_1^2 theta'(xi_1) to the table's six digits (half a unit in the last),
    for the n = 1.5 and 3 stars of the tidal disruptions and n = 4 (the solver's own accuracy,
    1e-12, is what the exact cases above check)."""
    le = lane_emden(n)
    xi1, omega = TABLE[n]
    assert le.xi1 == pytest.approx(xi1, abs=5e-6 * 10 ** np.floor(np.log10(xi1)))
    assert le.omega_n == pytest.approx(omega, abs=5e-6)


@pytest.mark.parametrize("n", [1.5, 3.0])
def test_profile_gives_the_mass_and_the_binding_energy(n):
    """For M = R = G = 1 the density profile integrates to M = 1, the mass fraction to 1 at the
    surface, and -int G m dm / r to E_pot = -3/(5 - n) (1e-8): profile and constants agree."""
    le = lane_emden(n)
    rhoc = 3 / (4 * np.pi) * le.central_to_mean_density

    def rho(r):
        return rhoc * le.theta(r * le.xi1) ** n

    mass = quad(lambda r: 4 * np.pi * r * r * rho(r), 0, 1, epsabs=1e-13, limit=200)[0]
    assert mass == pytest.approx(1.0, rel=1e-9)
    assert le.mass_fraction(le.xi1 * 0.999999) == pytest.approx(1.0, abs=1e-5)
    energy = -quad(
        lambda r: le.mass_fraction(r * le.xi1) * 4 * np.pi * r * rho(r),
        0,
        1,
        epsabs=1e-13,
        limit=200,
    )[0]
    assert energy == pytest.approx(le.potential_energy, rel=1e-8)


def test_no_surface_for_n_5_and_beyond():
    """n >= 5 has no finite surface: a clear error."""
    with pytest.raises(ValueError, match="0 <= n < 5"):
        lane_emden(5.0)
