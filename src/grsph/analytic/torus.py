"""The Fishbone & Moncrief (1976, ApJ 207, 962) torus around a Kerr hole.

A barotropic torus (P = kappa rho^gamma) of constant l = u^t u_phi in Boyer-Lindquist coordinates
(mass ``m``, spin parameter a = spin * m), with its inner edge at r_in and its pressure maximum at
r_max on the equator. With Sigma = r^2 + a^2 cos^2(theta), Delta = r^2 - 2Mr + a^2 and
A = (r^2 + a^2)^2 - Delta a^2 sin^2(theta), X = sqrt(1 + 4 l^2 Sigma^2 Delta/(A^2 sin^2 theta)):

  ln h = 1/2 ln[(1 + X)/(Sigma Delta/A)] - X/2 - 2 a M r l/A - [the same at (r_in, pi/2)],

the gas is where ln h > 0, rho = [(h - 1)(gamma - 1)/(kappa gamma)]^(1/(gamma - 1)), and it moves
on circles, u^r = u^theta = 0, u^phi = 2aMr sqrt(1 + y^2)/sqrt(A Sigma Delta) + sqrt(Sigma/A) y/sin(theta),
y^2 = (X - 1)/2. l follows from r_max (FM76 eq. 3.8): u^t u_phi of the circular orbit there.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq


def angular_momentum(rmax: float, spin: float, m: float = 1.0) -> float:
    """l = u^t u_phi that puts the pressure maximum at rmax (prograde; FM76 eq. 3.8)."""
    a, r = spin * m, rmax
    num = r**4 + a * a * r * r - 2 * m * a * a * r - a * (r * r - a * a) * np.sqrt(m * r)
    return float(np.sqrt(m / r) / r * num / (r * r - 3 * m * r + 2 * a * np.sqrt(m * r)))


def _kerr(r, theta, a, m):
    """sin^2(theta), Sigma, Delta and A of the BL Kerr metric."""
    sin2 = np.sin(theta) ** 2
    sigma = r * r + a * a * np.cos(theta) ** 2
    delta = r * r - 2 * m * r + a * a
    return sin2, sigma, delta, (r * r + a * a) ** 2 - delta * a * a * sin2


def _x(ell, sin2, sigma, delta, big_a):
    """X = sqrt(1 + 4 l^2 Sigma^2 Delta/(A^2 sin^2 theta)) of the module header."""
    return np.sqrt(1 + 4 * ell * ell * sigma * sigma * delta / (big_a * big_a * sin2))


def _potential(r, theta, ell, a, m):
    sin2, sigma, delta, big_a = _kerr(r, theta, a, m)
    x = _x(ell, sin2, sigma, delta, big_a)
    return 0.5 * np.log((1 + x) / (sigma * delta / big_a)) - 0.5 * x - 2 * a * m * r * ell / big_a


def _uphi(r, theta, ell, a, m):
    """u^phi of the torus gas: 2aMr sqrt(1 + y^2)/sqrt(A Sigma Delta) + sqrt(Sigma/A) y/sin(theta)."""
    sin2, sigma, delta, big_a = _kerr(r, theta, a, m)
    y = np.sqrt(0.5 * (_x(ell, sin2, sigma, delta, big_a) - 1))
    return 2 * a * m * r * np.sqrt(1 + y * y) / np.sqrt(big_a * sigma * delta) + np.sqrt(
        sigma / big_a
    ) * y / np.sqrt(sin2)


def log_enthalpy(r, theta, rin: float, rmax: float, spin: float, m: float = 1.0):
    """ln h at (r, theta) (Boyer-Lindquist); the torus is where it is positive and r >= rin."""
    ell = angular_momentum(rmax, spin, m)
    a = spin * m
    return _potential(np.asarray(r, float), np.asarray(theta, float), ell, a, m) - _potential(
        rin, np.pi / 2, ell, a, m
    )


def outer_edge(rin: float, rmax: float, spin: float, m: float = 1.0) -> float:
    """Equatorial outer radius of the torus, where ln h returns to 0 beyond rmax."""
    hi = 2 * rmax
    while log_enthalpy(hi, np.pi / 2, rin, rmax, spin, m) > 0:
        hi *= 2
    return float(
        brentq(lambda r: log_enthalpy(r, np.pi / 2, rin, rmax, spin, m), rmax, hi, xtol=1e-12)
    )


def state(
    r, theta, rin: float, rmax: float, spin: float, gamma: float, kappa: float, m: float = 1.0
):
    """(rho, P, u^phi) at BL (r, theta): zero density outside the torus, u^phi of the torus's rotation."""
    r, theta = np.asarray(r, float), np.asarray(theta, float)
    a = spin * m
    lnh = log_enthalpy(r, theta, rin, rmax, spin, m)
    inside = (lnh > 0) & (r >= rin)
    h = np.exp(np.where(inside, lnh, 0.0))
    rho = np.where(inside, ((h - 1) * (gamma - 1) / (kappa * gamma)) ** (1 / (gamma - 1)), 0.0)
    uphi = _uphi(r, theta, angular_momentum(rmax, spin, m), a, m)
    return rho, kappa * rho**gamma, uphi


def angular_velocity(r, theta, rmax: float, spin: float, m: float = 1.0):
    """Omega = u^phi/u^t = dphi/dt of the torus gas at BL (r, theta) (it depends on rmax through l
    only), u^t from u.u = -1 with u^r = u^theta = 0:
    g_tt (u^t)^2 + 2 g_tphi u^t u^phi + g_phiphi (u^phi)^2 = -1."""
    r, theta = np.asarray(r, float), np.asarray(theta, float)
    a = spin * m
    uphi = _uphi(r, theta, angular_momentum(rmax, spin, m), a, m)
    sin2, sigma, _, _ = _kerr(r, theta, a, m)
    g_tt = -(1 - 2 * m * r / sigma)
    g_tphi = -2 * m * a * r * sin2 / sigma
    g_phiphi = (r * r + a * a + 2 * m * a * a * r * sin2 / sigma) * sin2
    # the root with u^t > 0 (g_tt < 0 outside the ergosphere, where the torus lies)
    b = 2 * g_tphi * uphi
    c = g_phiphi * uphi * uphi + 1
    ut = (-b - np.sqrt(b * b - 4 * g_tt * c)) / (2 * g_tt)
    return uphi / ut
