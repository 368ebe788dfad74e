"""Closed-form test-particle results in Schwarzschild (BL radius and time, mass ``m``).

the apsidal precession of Cutler, Kennefick & Poisson (1994) and the radial infall of MTW Sec. 31.4 (docs/theory.md)
(radial infall from rest; MTW Sec. 31.4).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import quad
from scipy.special import ellipk, ellipkinc


def orbit_roots(energy: float, angmom: float, m: float = 1.0) -> tuple[float, float, float]:
    """Roots u1 < u2 < u3 of 2M u^3 - u^2 + 2M u/L^2 + (E^2 - 1)/L^2 (u = 1/r)."""
    roots = np.sort(np.roots([2 * m, -1.0, 2 * m / angmom**2, (energy**2 - 1) / angmom**2]).real)
    return float(roots[0]), float(roots[1]), float(roots[2])


def energy_angmom(rperi: float, rapo: float, m: float = 1.0) -> tuple[float, float]:
    """(E, L) of the bound orbit with turning points rperi, rapo (closed form in p and e)."""
    p = 2 * rapo * rperi / (rapo + rperi) / m
    e = (rapo - rperi) / (rapo + rperi)
    energy = np.sqrt((p - 2 - 2 * e) * (p - 2 + 2 * e) / (p * (p - 3 - e * e)))
    angmom = m * p / np.sqrt(p - 3 - e * e)
    return float(energy), float(angmom)


def azimuth_per_radial_period(energy: float, angmom: float, m: float = 1.0) -> float:
    """Phi = 4 K(k) / sqrt(2M(u3 - u1)), k^2 = (u2 - u1)/(u3 - u1): angle swept apocentre to apocentre."""
    u1, u2, u3 = orbit_roots(energy, angmom, m)
    return float(4 * ellipk((u2 - u1) / (u3 - u1)) / np.sqrt(2 * m * (u3 - u1)))


def precession_per_orbit(energy: float, angmom: float, m: float = 1.0) -> float:
    """Apsidal advance per radial period, Phi - 2 pi [rad]."""
    return azimuth_per_radial_period(energy, angmom, m) - 2 * np.pi


def azimuth_since_apocentre(
    r: float, energy: float, angmom: float, inward: bool, m: float = 1.0
) -> float:
    """Azimuth swept from the last apocentre to radius r on the exact orbit (E, L).

    Inward leg: 2 F(psi | k^2)/sqrt(2M(u3 - u1)), sin^2 psi = (u - u1)/(u2 - u1); outward leg: Phi minus that.
    """
    u1, u2, u3 = orbit_roots(energy, angmom, m)
    s2 = np.clip((1 / r - u1) / (u2 - u1), 0.0, 1.0)
    half = 2 * ellipkinc(np.arcsin(np.sqrt(s2)), (u2 - u1) / (u3 - u1)) / np.sqrt(2 * m * (u3 - u1))
    return float(half if inward else azimuth_per_radial_period(energy, angmom, m) - half)


def radial_period(energy: float, angmom: float, m: float = 1.0) -> float:
    """Coordinate time from apocentre to apocentre, T_r = 2 int dt/du du (smooth in psi)."""
    u1, u2, u3 = orbit_roots(energy, angmom, m)

    def integrand(psi):
        u = u1 + (u2 - u1) * np.sin(psi) ** 2
        return 2 * energy / (angmom * u * u * (1 - 2 * m * u)) / np.sqrt(2 * m * (u3 - u))

    return float(2 * quad(integrand, 0, np.pi / 2, epsabs=0, epsrel=1e-13, limit=200)[0])


def infall_eta(r, r0: float, m: float = 1.0):
    """Cycloid parameter eta of r = (r0/2)(1 + cos eta), 0 <= eta <= pi."""
    return np.arccos(np.clip(2 * np.asarray(r, dtype=float) / r0 - 1, -1, 1))


def infall_proper_time(r, r0: float, m: float = 1.0):
    """Proper time to fall from rest at r0 to r: sqrt(r0^3/8M) (eta + sin eta)."""
    eta = infall_eta(r, r0, m)
    return np.sqrt(r0**3 / (8 * m)) * (eta + np.sin(eta))


def infall_time_bl(r, r0: float, m: float = 1.0):
    """Schwarzschild (BL) coordinate time to fall from rest at r0 to r > 2M (MTW eq. 31.10)."""
    eta = infall_eta(r, r0, m)
    c = np.sqrt(r0 / (2 * m) - 1)
    tan = np.tan(eta / 2)
    return (
        2
        * m
        * (np.log(np.abs((c + tan) / (c - tan))) + c * (eta + r0 / (4 * m) * (eta + np.sin(eta))))
    )


def infall_time_ks(r, r0: float, m: float = 1.0):
    """Kerr-Schild (ingoing) coordinate time of the same infall, finite through r = 2M.

    t_KS = t_BL + 2M ln|r/2M - 1| - (same at r0); the two logarithmic singularities at r = 2M
    cancel, so it is evaluated in the combined form ln|(c + tan)(r/2M - 1)/(c - tan)|.
    """
    eta = infall_eta(r, r0, m)
    r = np.asarray(r, dtype=float)
    c = np.sqrt(r0 / (2 * m) - 1)
    tan = np.tan(eta / 2)
    # (c - tan)/(r/2M - 1) is regular at r = 2M: r/2M - 1 = (c^2 - tan^2)/(1 + tan^2) (cycloid)
    log_term = np.log(np.abs((c + tan) * (c + tan) / (1 + tan * tan)))
    return 2 * m * (log_term + c * (eta + r0 / (4 * m) * (eta + np.sin(eta)))) - 2 * m * np.log(
        r0 / (2 * m) - 1
    )
