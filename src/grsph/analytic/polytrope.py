"""Polytropic stars: the Lane-Emden equation and the structure it gives (Chandrasekhar 1939,
An Introduction to the Study of Stellar Structure, ch. IV and table 4).

A polytrope P = K rho^(1 + 1/n) in hydrostatic equilibrium has rho = rho_c theta(xi)^n with
r = alpha xi and theta'' + (2/xi) theta' = -theta^n, theta(0) = 1, theta'(0) = 0. The surface is the
first zero xi_1 of theta; a star of mass M and radius R then has
  rho_c = M / (4 pi alpha^3 omega_n),  alpha = R / xi_1,  omega_n = -xi_1^2 theta'(xi_1),
  m(r) = M omega(xi)/omega_n with omega(xi) = -xi^2 theta'(xi),
and (for n < 5) potential energy E_pot = -3/(5 - n) G M^2 / R. The equation is integrated here
with scipy's DOP853 at a relative tolerance of 1e-13, from the series
theta = 1 - xi^2/6 + n xi^4/120 near the centre, to the surface located by the integrator's
dense output: xi_1 to 1e-12 where it is known exactly (n = 0, 1; tests/test_polytrope.py).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp


@dataclass(frozen=True)
class LaneEmden:
    """The Lane-Emden solution of index n: its surface xi1, omega_n = -xi1^2 theta'(xi1), and
    theta(xi), omega(xi) = -xi^2 theta'(xi) on [0, xi1] (the ``solution`` callable)."""

    n: float
    xi1: float
    omega_n: float
    solution: object

    def theta(self, xi: np.ndarray) -> np.ndarray:
        """theta(xi), 0 beyond the surface."""
        xi = np.asarray(xi, dtype=float)
        inside = np.clip(xi, 0.0, self.xi1)
        th = np.where(
            inside < XI0, _series(inside, self.n)[0], self.solution(np.maximum(inside, XI0))[0]
        )
        return np.where(xi < self.xi1, np.maximum(th, 0.0), 0.0)

    def mass_fraction(self, xi: np.ndarray) -> np.ndarray:
        """m(xi)/M = omega(xi)/omega_n, 1 beyond the surface."""
        xi = np.asarray(xi, dtype=float)
        inside = np.clip(xi, 0.0, self.xi1)
        small = inside < XI0
        dth = np.where(small, _series(inside, self.n)[1], self.solution(np.maximum(inside, XI0))[1])
        return np.where(xi < self.xi1, -(inside**2) * dth / self.omega_n, 1.0)

    def density(self, r: np.ndarray, mass: float = 1.0, radius: float = 1.0) -> np.ndarray:
        """rho(r) of the star of this index with the given mass and radius (G-free)."""
        mean = mass / (4 * np.pi / 3 * radius**3)
        return (
            mean
            * self.central_to_mean_density
            * self.theta(np.asarray(r) * self.xi1 / radius) ** self.n
        )

    @property
    def central_to_mean_density(self) -> float:
        """rho_c / rho_mean = xi1^3 / (3 omega_n)."""
        return self.xi1**3 / (3 * self.omega_n)

    @property
    def potential_energy(self) -> float:
        """E_pot in units of G M^2 / R: -3/(5 - n)."""
        return -3.0 / (5.0 - self.n)


#: where the integration starts from the series (its truncation error there is xi^6 ~ 1e-18)
XI0 = 1e-3


def _series(xi, n):
    """(theta, theta') from the central series, to O(xi^6)."""
    return 1 - xi**2 / 6 + n * xi**4 / 120, -xi / 3 + n * xi**3 / 30


def lane_emden(n: float) -> LaneEmden:
    """Solve the Lane-Emden equation of index 0 <= n < 5 to its surface (module header)."""
    if not 0.0 <= n < 5.0:
        raise ValueError(f"lane_emden: n = {n}: a polytrope has a surface for 0 <= n < 5 only")

    def rhs(xi, y):
        return [y[1], -(max(y[0], 0.0) ** n) - 2 * y[1] / xi]

    def surface(xi, y):
        return y[0]

    surface.terminal = True
    surface.direction = -1
    sol = solve_ivp(
        rhs,
        (XI0, 50.0),
        list(_series(XI0, n)),
        method="DOP853",
        rtol=1e-13,
        atol=1e-15,
        events=surface,
        dense_output=True,
    )
    if not sol.t_events[0].size:
        raise ValueError(f"lane_emden: n = {n}: no surface found before xi = 50")
    xi1 = float(sol.t_events[0][0])
    dtheta1 = float(sol.sol(xi1)[1])
    return LaneEmden(n, xi1, -(xi1**2) * dtheta1, sol.sol)


@dataclass(frozen=True)
class PolytropicStar:
    """A polytrope of index n, mass M and radius R (G = 1) made of gas of adiabatic index gamma:
    its structure as functions of radius and of the mass coordinate m (the mass inside r), and
    the gas entropy K = P/rho^gamma at each m (constant when gamma = 1 + 1/n; when not, the star
    is the n-polytrope's structure held by an entropy profile, as for n = 3 stars of 5/3 gas)."""

    n: float
    mass: float
    radius: float
    gamma: float

    @property
    def structure(self) -> LaneEmden:
        return _lane_emden_cached(self.n)

    @property
    def central_density(self) -> float:
        return self.mass / (4 * np.pi / 3 * self.radius**3) * self.structure.central_to_mean_density

    @property
    def polytropic_constant(self) -> float:
        """K_n of P = K_n rho^(1 + 1/n): 4 pi G alpha^2 rho_c^(1 - 1/n)/(n + 1), alpha = R/xi1."""
        alpha = self.radius / self.structure.xi1
        return 4 * np.pi * alpha**2 * self.central_density ** (1 - 1 / self.n) / (self.n + 1)

    @property
    def dynamical_time(self) -> float:
        """sqrt(R^3/(G M))."""
        return float(np.sqrt(self.radius**3 / self.mass))

    def density(self, r: np.ndarray) -> np.ndarray:
        return self.structure.density(r, self.mass, self.radius)

    @functools.cached_property
    def _mass_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """m(r)/M and rho on 4001 radii (the profile is smooth): what the mass-coordinate
        functions interpolate, computed once."""
        grid = np.linspace(0.0, self.radius, 4001)
        frac = self.structure.mass_fraction(grid * self.structure.xi1 / self.radius)
        return grid, frac, self.density(grid)

    def radius_of_mass(self, m: np.ndarray) -> np.ndarray:
        """r(m) for 0 <= m <= M."""
        grid, frac, _ = self._mass_table
        return np.interp(np.asarray(m) / self.mass, frac, grid)

    def density_at_mass(self, m: np.ndarray) -> np.ndarray:
        """rho at mass coordinate m (interpolated in m: rho(r(m)) near the surface without the
        steep r(m) there)."""
        _, frac, rho = self._mass_table
        return np.interp(np.asarray(m) / self.mass, frac, rho)

    def entropy_at_mass(self, m: np.ndarray) -> np.ndarray:
        """K = P/rho^gamma of the gas at mass coordinate m: K_n rho^(1 + 1/n - gamma)."""
        rho = self.density_at_mass(m)
        expo = 1 + 1 / self.n - self.gamma
        return self.polytropic_constant * (rho**expo if expo else np.ones_like(rho))


@functools.lru_cache(maxsize=16)
def _lane_emden_cached(n: float) -> LaneEmden:
    return lane_emden(n)
