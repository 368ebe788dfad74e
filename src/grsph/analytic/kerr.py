"""Kerr geodesics in Boyer-Lindquist coordinates (G = c = 1, black-hole mass ``m``).

Formulas: Bardeen, Press & Teukolsky (1972, ApJ 178, 347) for radii and circular orbits;
Okazaki, Kato & Fukue (1987, PASJ 39, 457) for the epicyclic frequencies; Carter's first
integrals in Mino time (Mino 2003; Fujita & Hikida 2009, CQG 26, 135002) for eccentric
equatorial and spherical orbits (Bardeen, Press & Teukolsky 1972; Okazaki, Kato & Fukue 1987; docs/theory.md). ``a`` is the dimensionless spin
a/M, negative for a hole spinning about -z. ``prograde`` means co-rotating with the hole: L_z
parallel to its spin (L_z > 0 for a > 0, L_z < 0 for a < 0; L_z > 0 for a = 0), the usual
convention, so that every quantity here depends on |a| and ``prograde`` alone, up to the sign of
the rotation sense.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import fsolve


def horizon(a: float, m: float = 1.0) -> float:
    """Outer horizon r_+ = M + sqrt(M^2 - a^2)."""
    return m * (1.0 + np.sqrt(1.0 - a * a))


def _sign(prograde: bool) -> float:
    return 1.0 if prograde else -1.0


def lz_sign(a: float, prograde: bool = True) -> float:
    """The sign of L_z of an orbit of the given sense about a hole of spin a (module header)."""
    along = -1.0 if a < 0 else 1.0
    return along if prograde else -along


def r_isco(a: float, prograde: bool = True, m: float = 1.0) -> float:
    """Innermost stable circular orbit (BPT72 eq. 2.21, with |a|)."""
    a = abs(a)
    z1 = 1 + (1 - a * a) ** (1 / 3) * ((1 + a) ** (1 / 3) + (1 - a) ** (1 / 3))
    z2 = np.sqrt(3 * a * a + z1 * z1)
    return m * (3 + z2 - _sign(prograde) * np.sqrt((3 - z1) * (3 + z1 + 2 * z2)))


def r_photon(a: float, prograde: bool = True, m: float = 1.0) -> float:
    """Circular photon orbit r_ph = 2M{1 + cos[(2/3) arccos(-+|a|)]} (BPT72 eq. 2.18)."""
    return 2 * m * (1 + np.cos(2 / 3 * np.arccos(-_sign(prograde) * abs(a))))


def omega_phi(r, a: float, prograde: bool = True, m: float = 1.0):
    """Orbital frequency dphi/dt = s sqrt(M)/(r^(3/2) + s a M^(1/2)) of a circular equatorial orbit,
    s the sign of L_z (BPT72 eq. 2.16)."""
    s = lz_sign(a, prograde)
    return s * np.sqrt(m) / (r**1.5 + s * a * m**1.5)


def kappa_r(r, a: float, prograde: bool = True, m: float = 1.0):
    """Radial epicyclic frequency; kappa^2 = Omega^2 (1 - 6M/r + s 8a M^(3/2)/r^(3/2) - 3a^2M^2/r^2)."""
    s = lz_sign(a, prograde)
    am = a * m
    k2 = omega_phi(r, a, prograde, m) ** 2 * (
        1 - 6 * m / r + s * 8 * am * np.sqrt(m) / r**1.5 - 3 * am * am / r**2
    )
    return np.sqrt(k2)


def omega_theta(r, a: float, prograde: bool = True, m: float = 1.0):
    """Vertical epicyclic frequency; Omega_th^2 = Omega^2 (1 - s 4a M^(3/2)/r^(3/2) + 3a^2M^2/r^2)."""
    s = lz_sign(a, prograde)
    am = a * m
    w2 = omega_phi(r, a, prograde, m) ** 2 * (
        1 - s * 4 * am * np.sqrt(m) / r**1.5 + 3 * am * am / r**2
    )
    return np.sqrt(w2)


def circular_energy_angmom(r: float, a: float, prograde: bool = True) -> tuple[float, float]:
    """Specific energy and angular momentum of a circular equatorial orbit (BPT72 eq. 2.12-2.13; M = 1)."""
    s = lz_sign(a, prograde)
    den = r**0.75 * np.sqrt(r**1.5 - 3 * r**0.5 + s * 2 * a)
    energy = (r**1.5 - 2 * r**0.5 + s * a) / den
    angmom = s * (r * r - s * 2 * a * r**0.5 + a * a) / den
    return energy, angmom


# --- Carter first integrals (M = 1, unit rest mass) -----------------------------------------


def radial_potential(r, energy: float, angmom: float, carter_q: float, a: float):
    """R(r) = [E(r^2+a^2) - aL]^2 - Delta [r^2 + (L - aE)^2 + Q]; (dr/dlambda)^2 = R."""
    delta = r * r - 2 * r + a * a
    pr = energy * (r * r + a * a) - a * angmom
    return pr * pr - delta * (r * r + (angmom - a * energy) ** 2 + carter_q)


def mino_rates(r, theta, energy: float, angmom: float, a: float) -> tuple:
    """dt/dlambda and dphi/dlambda (Mino time) at (r, theta)."""
    delta = r * r - 2 * r + a * a
    pr = energy * (r * r + a * a) - a * angmom
    sin2 = np.sin(theta) ** 2
    dt = (r * r + a * a) * pr / delta - a * (a * energy * sin2 - angmom)
    dphi = a * pr / delta - (a * energy - angmom / sin2)
    return dt, dphi


def eccentric_equatorial_constants(rperi: float, rapo: float, a: float, prograde: bool = True):
    """(E, L) of the bound equatorial orbit with turning points rperi < rapo: R(rperi) = R(rapo) = 0."""
    p = 2 * rapo * rperi / (rapo + rperi)
    e = (rapo - rperi) / (rapo + rperi)
    e2 = (p - 2 - 2 * e) * (p - 2 + 2 * e) / (p * (p - 3 - e * e))
    guess = [np.sqrt(e2), lz_sign(a, prograde) * p / np.sqrt(p - 3 - e * e)]

    def eqs(c):
        return [
            radial_potential(rperi, c[0], c[1], 0.0, a) / rperi**4,
            radial_potential(rapo, c[0], c[1], 0.0, a) / rapo**4,
        ]

    sol, _, ok, msg = fsolve(eqs, guess, full_output=True, xtol=1e-14)
    if ok != 1 and max(abs(np.array(eqs(sol)))) > 1e-13:
        raise ValueError(f"no bound orbit with rperi={rperi}, rapo={rapo}, a={a}: {msg}")
    return float(sol[0]), float(sol[1])


def spherical_orbit_constants(r: float, theta_min: float, a: float, prograde: bool = True):
    """(E, L, Q) of the spherical (constant-r) orbit at r whose polar turning point is theta_min.

    Solves R(r) = R'(r) = 0 with Q = cos^2(theta_min) [a^2(1 - E^2) + L^2/sin^2(theta_min)].
    """
    zm2 = np.cos(theta_min) ** 2
    e0, l0 = circular_energy_angmom(r, a, prograde)
    l0 *= np.sin(theta_min)  # L_z of the circular orbit tilted by pi/2 - theta_min (a = 0 exact)

    def carter(c):
        return zm2 * (a * a * (1 - c[0] ** 2) + c[1] ** 2 / (1 - zm2))

    def eqs(c):
        energy, angmom = c
        q = carter(c)
        pr = energy * (r * r + a * a) - a * angmom
        delta = r * r - 2 * r + a * a
        k = r * r + (angmom - a * energy) ** 2 + q
        drr = 4 * r * energy * pr - (2 * r - 2) * k - 2 * r * delta  # dR/dr
        return [radial_potential(r, energy, angmom, q, a) / r**4, drr / r**3]

    sol, _, ok, msg = fsolve(eqs, [e0, l0], full_output=True, xtol=1e-15)
    if ok != 1 and max(abs(np.array(eqs(sol)))) > 1e-13:
        raise ValueError(f"no spherical orbit at r={r}, theta_min={theta_min}, a={a}: {msg}")
    return float(sol[0]), float(sol[1]), float(carter(sol))


def spherical_orbit_frequencies(
    r: float, theta_min: float, a: float, prograde: bool = True, npts: int = 128
) -> tuple[float, float]:
    """(Omega_theta, Omega_phi) in BL coordinate time of a spherical orbit (exact).

    With z = cos(theta) = z_m sin(chi), one polar period is chi in [0, 2 pi] and
    dlambda = dchi / sqrt(Q/z_m^2 - a^2(1 - E^2) z_m^2 sin^2 chi), a smooth periodic
    integrand, so the trapezoidal rule converges exponentially (npts = 128 gives round-off).
    """
    energy, angmom, carter_q = spherical_orbit_constants(r, theta_min, a, prograde)
    zm = np.cos(theta_min)
    chi = np.linspace(0, 2 * np.pi, npts, endpoint=False)
    z = zm * np.sin(chi)
    if zm > 0:
        dlam = 1.0 / np.sqrt(carter_q / zm**2 - a * a * (1 - energy**2) * z * z)
    else:  # equatorial limit: small vertical oscillation about theta = pi/2
        dlam = np.full_like(chi, 1.0 / np.sqrt(angmom**2 + a * a * (1 - energy**2)))
    theta = np.arccos(z)
    dt, dphi = mino_rates(r, theta, energy, angmom, a)
    tper = (dt * dlam).mean() * 2 * np.pi
    phiper = (dphi * dlam).mean() * 2 * np.pi
    return 2 * np.pi / tper, phiper / tper
