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


def radial_turning_points(
    energy: float, angmom: float, carter_q: float, a: float
) -> tuple[float, float]:
    """(r_p, r_a) of a bound geodesic (E < 1): the two largest roots of R(r), which as a quartic
    is (E^2 - 1) r^4 + 2 r^3 + [a^2 (E^2 - 1) - L^2 - Q] r^2 + 2 [(L - aE)^2 + Q] r - a^2 Q (M = 1).
    ValueError when R has no bound interval there (the orbit plunges or is unbound)."""
    k = (angmom - a * energy) ** 2 + carter_q
    e21 = energy * energy - 1
    roots = np.roots([e21, 2.0, a * a * e21 - angmom**2 - carter_q, 2 * k, -a * a * carter_q])
    real = np.sort(roots[np.abs(roots.imag) <= 1e-9 * np.abs(roots)].real)[::-1]
    if not energy < 1 or len(real) < 2 or real[1] <= horizon(a):
        raise ValueError(
            f"E = {energy}, L = {angmom}, Q = {carter_q}: no bound orbit outside the horizon"
        )
    return float(real[1]), float(real[0])


def return_time(energy: float, angmom: float, carter_q: float, a: float) -> float:
    """The BL coordinate time between two pericentre passages of the bound geodesic (E, L, Q):
    its radial period (orbit_periods between radial_turning_points). The quadrature points grow
    as sqrt(r_a/r_p): the integrand gathers at apocentre as the orbit grows (256 points lose
    digits beyond r_a/r_p ~ 1000)."""
    rp, ra = radial_turning_points(energy, angmom, carter_q, a)
    npts = max(256, int(32 * np.sqrt(ra / rp)))
    return orbit_periods(energy, angmom, carter_q, a, rp, ra, npts)[0]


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


# --- eccentric, inclined orbits (the tidal-disruption scene's) --------------------------------
#
# Inclination iota: cos(iota) = L / sqrt(L^2 + Q) (Glampedakis & Kennefick 2002), so that with
# X = sqrt(L^2 + Q), L = X cos(iota) and Q = X^2 sin^2(iota); iota > 90 deg is retrograde.
# Eccentricity and pericentre in Boyer-Lindquist r: r_p = p/(1 + e), r_a = p/(1 - e).


def _lq(x: float, incl: float) -> tuple[float, float]:
    return x * np.cos(incl), (x * np.sin(incl)) ** 2


def _radial_slope(r: float, energy: float, angmom: float, carter_q: float, a: float) -> float:
    """dR/dr of the radial potential (radial_potential)."""
    pr = energy * (r * r + a * a) - a * angmom
    delta = r * r - 2 * r + a * a
    k = r * r + (angmom - a * energy) ** 2 + carter_q
    return 4 * r * energy * pr - (2 * r - 2) * k - 2 * r * delta


def orbit_constants(rp: float, ecc: float, incl: float, a: float) -> tuple[float, float, float]:
    """(E, L_z, Q) of the Kerr geodesic with BL pericentre rp, eccentricity 0 <= ecc <= 1 (1:
    parabolic, E = 1) and inclination incl (radians), M = 1. ValueError naming the limit when no
    such orbit exists: its pericentre would not be a turning point (it plunges: rp inside the
    marginally bound radius for ecc = 1, or beyond the separatrix for bound orbits)."""
    if not 0 <= ecc <= 1:
        raise ValueError(f"eccentricity {ecc} outside [0, 1]")
    p = rp * (1 + ecc)
    if ecc >= 1:
        ra = np.inf
        guess = [p / np.sqrt(max(p - 4.0, 0.5))]

        def eqs(c):
            angmom, carter_q = _lq(c[0], incl)
            return [radial_potential(rp, 1.0, angmom, carter_q, a) / rp**4]

    else:
        ra = p / (1 - ecc)
        denom = max(p - 3 - ecc * ecc, 0.5)
        guess = [np.sqrt(max((p - 2) ** 2 - 4 * ecc * ecc, 0.1) / (p * denom)), p / np.sqrt(denom)]

        def eqs(c):
            angmom, carter_q = _lq(c[1], incl)
            if ecc == 0:  # circular: R = R' = 0 at rp
                return [radial_potential(rp, c[0], angmom, carter_q, a) / rp**4,
                        _radial_slope(rp, c[0], angmom, carter_q, a) / rp**3]  # fmt: skip
            return [radial_potential(r, c[0], angmom, carter_q, a) / r**4 for r in (rp, ra)]

    sol = fsolve(eqs, guess, xtol=1e-15, full_output=True)[
        0
    ]  # (full output: no warning; checked below)
    energy = 1.0 if ecc >= 1 else float(sol[0])
    x = float(sol[-1])
    angmom, carter_q = _lq(x, incl)
    rmb = (
        2 - a + 2 * np.sqrt(1 - a),
        2 + a + 2 * np.sqrt(1 + a),
    )  # prograde, retrograde equatorial
    limit = (
        f"a pericentre of {rp:.6g}M for e = {ecc:g}, inclination {np.degrees(incl):.4g} deg around a = {a:g} "
        f"is not a turning point: the orbit plunges (parabolic orbits need r_p beyond the marginally "
        f"bound radius, {rmb[0]:.4g}M prograde to {rmb[1]:.4g}M retrograde in the equator)"
    )
    if max(abs(np.array(eqs(sol)))) > 1e-12 or x <= 0 or not np.isfinite(x):
        raise ValueError(limit)
    if ecc > 0 and _radial_slope(rp, energy, angmom, carter_q, a) <= 0:
        raise ValueError(limit)
    # R > 0 between the turning points: no other root in (rp, ra)
    rs = np.geomspace(rp * (1 + 1e-6), (ra * (1 - 1e-6)) if ecc < 1 else 1e3 * rp, 2000)
    if ecc > 0 and np.any(radial_potential(rs, energy, angmom, carter_q, a) <= 0):
        raise ValueError(limit)
    return energy, float(angmom), float(carter_q)


def polar_turning_point(energy: float, angmom: float, carter_q: float, a: float) -> float:
    """z_-^2 = cos^2(theta_min), the smaller root u of a^2(1 - E^2) u^2 - (Q + L^2 + a^2(1 - E^2)) u + Q."""
    b = a * a * (1 - energy * energy)
    s = carter_q + angmom * angmom + b
    if abs(b) < 1e-14 * s:
        return carter_q / s
    return float((s - np.sqrt(max(s * s - 4 * b * carter_q, 0.0))) / (2 * b))


def _radial_rest(energy: float, angmom: float, carter_q: float, a: float, rp: float, ra: float):
    """R(r)/((ra - r)(r - rp)): the rest of the quartic, a quadratic positive on [rp, ra]."""
    # R(r) = (E^2 - 1) r^4 + 2 r^3 + [a^2(E^2 - 1) - L^2 - Q] r^2 + 2 [(L - aE)^2 + Q] r - a^2 Q
    coeffs = [energy**2 - 1, 2.0, a * a * (energy**2 - 1) - angmom**2 - carter_q,
              2 * ((angmom - a * energy) ** 2 + carter_q), -a * a * carter_q]  # fmt: skip
    quotient, _ = np.polydiv(coeffs, np.poly([ra, rp]) * -1.0)
    return lambda r: np.polyval(quotient, r)


def orbit_periods(energy: float, angmom: float, carter_q: float, a: float, rp: float, ra: float,
                  npts: int = 256) -> tuple[float, float]:  # fmt: skip
    """(T_r, Delta phi): the BL coordinate time of one radial period of a bound geodesic with
    turning points rp < ra, and the azimuth it turns in that time (the periapsis advance is
    Delta phi - 2 pi for an equatorial orbit). Mino time separates r and theta (Drasco & Hughes
    2004): dt/dlambda = T_r(r) + a^2 E cos^2(theta), dphi/dlambda = Phi_r(r) + L/sin^2(theta);
    r = p/(1 + e cos chi) and cos(theta) = z_- cos(psi) make both periods smooth periodic
    integrals, so the trapezoidal rule converges exponentially."""
    lam_r, mean_tr, mean_phir = radial_mino_averages(energy, angmom, carter_q, a, rp, ra, npts)
    chi = np.linspace(0, 2 * np.pi, npts, endpoint=False)
    z2, dlam_th = polar_mino_rate(energy, angmom, carter_q, a, chi)
    mean_tth = (a * a * energy * z2 * dlam_th).mean() / dlam_th.mean()
    mean_phith = (angmom / (1 - z2) * dlam_th).mean() / dlam_th.mean()
    return float(lam_r * (mean_tr + mean_tth)), float(lam_r * (mean_phir + mean_phith))


def radial_mino_averages(energy: float, angmom: float, carter_q: float, a: float, rp: float,
                         ra: float, npts: int = 256) -> tuple[float, float, float]:  # fmt: skip
    """(Lambda_r, <T_r>, <Phi_r>): the Mino-time radial period and the Mino-time averages over it of
    T_r(r) = (r^2 + a^2) P/Delta + aL - a^2 E and Phi_r(r) = aP/Delta - aE (orbit_periods)."""
    p = 2 * rp * ra / (rp + ra)
    e = (ra - rp) / (ra + rp)
    rest = _radial_rest(energy, angmom, carter_q, a, rp, ra)
    chi = np.linspace(0, 2 * np.pi, npts, endpoint=False)
    r = p / (1 + e * np.cos(chi))
    dlam_r = np.sqrt(1 - e * e) / ((1 + e * np.cos(chi)) * np.sqrt(rest(r)))
    delta = r * r - 2 * r + a * a
    pr = energy * (r * r + a * a) - a * angmom
    t_r = (r * r + a * a) * pr / delta + a * angmom - a * a * energy
    phi_r = a * pr / delta - a * energy
    return (float(dlam_r.mean() * 2 * np.pi), float((t_r * dlam_r).mean() / dlam_r.mean()),
            float((phi_r * dlam_r).mean() / dlam_r.mean()))  # fmt: skip


def polar_mino_rate(energy: float, angmom: float, carter_q: float, a: float, psi) -> tuple:
    """(z^2, dlambda/dpsi) along the polar motion cos(theta) = z_- cos(psi) (orbit_periods)."""
    um = polar_turning_point(energy, angmom, carter_q, a)
    b = a * a * (1 - energy * energy)
    z2 = um * np.cos(psi) ** 2
    return z2, 1.0 / np.sqrt(carter_q + angmom**2 + b - b * um - b * z2)


def orbit_start(energy: float, angmom: float, carter_q: float, a: float, r0: float,
                phi0: float = 0.0) -> tuple[float, ...]:  # fmt: skip
    """BL (r, theta, phi, dr/dt, dtheta/dt, dphi/dt) of the geodesic at radius r0 on its
    incoming branch, crossing the equator northwards (its ascending node) at azimuth phi0."""
    th = np.pi / 2
    rr = radial_potential(r0, energy, angmom, carter_q, a)
    if rr < 0:
        raise ValueError(f"the orbit does not reach r = {r0:.6g}M (R(r0) = {rr:.3g} < 0)")
    dt, dphi = mino_rates(r0, th, energy, angmom, a)
    return (r0, th, phi0, -np.sqrt(max(rr, 0.0)) / dt, -np.sqrt(carter_q) / dt, dphi / dt)
