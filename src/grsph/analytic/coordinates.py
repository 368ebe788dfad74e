"""Boyer-Lindquist (t, r, theta, phi) states mapped to the Cartesian coordinates of each metric.

- ``minkowski``: flat spherical coordinates, x = r sin(th) cos(ph), ...
- ``schwarzschild``, ``kerr``: Cartesian Boyer-Lindquist, x = sqrt(r^2+a^2) sin(th) cos(ph),
  y = sqrt(r^2+a^2) sin(th) sin(ph), z = r cos(th) (Boyer & Lindquist 1967; LP19 Sec. 2);
- ``kerrschild``: ingoing Kerr-Schild, t_KS = t + int 2Mr/Delta dr, phi_KS = phi + int a/Delta dr,
  x = sin(th)(r cos(phi_KS) - a sin(phi_KS)), y = sin(th)(r sin(phi_KS) + a cos(phi_KS)),
  z = r cos(th), with both integration constants chosen zero at the point itself.
All with M = 1; ``a`` is the dimensionless spin.
"""

from __future__ import annotations

import numpy as np


def jacobian(metric: str, a: float, r: float, th: float, ph: float) -> np.ndarray:
    """J[mu, nu] = d X^mu / d x^nu from BL (t, r, th, ph) to the metric's (T, x, y, z)."""
    st, ct, sp, cp = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
    jac = np.zeros((4, 4))
    jac[0, 0] = 1.0
    if metric == "kerrschild":
        delta = r * r - 2 * r + a * a
        jac[0, 1] = 2 * r / delta
        dphk_dr = a / delta  # phi_KS = ph + ..., with d(phi_KS)/dr = a/Delta
        xs = st * (r * cp - a * sp)
        ys = st * (r * sp + a * cp)
        dx_dphk, dy_dphk = -ys, xs
        jac[1, 1:] = [st * cp + dx_dphk * dphk_dr, ct * (r * cp - a * sp), dx_dphk]
        jac[2, 1:] = [st * sp + dy_dphk * dphk_dr, ct * (r * sp + a * cp), dy_dphk]
        jac[3, 1:] = [ct, -r * st, 0.0]
        return jac
    s = np.sqrt(r * r + a * a) if metric != "minkowski" else r
    ds_dr = r / s
    jac[1, 1:] = [ds_dr * st * cp, s * ct * cp, -s * st * sp]
    jac[2, 1:] = [ds_dr * st * sp, s * ct * sp, s * st * cp]
    jac[3, 1:] = [ct, -r * st, 0.0]
    return jac


def position(metric: str, a: float, r: float, th: float, ph: float) -> np.ndarray:
    """Cartesian position of the BL point (r, th, ph) (phi_KS = ph at the point itself)."""
    st, ct = np.sin(th), np.cos(th)
    if metric == "kerrschild":
        return np.array(
            [st * (r * np.cos(ph) - a * np.sin(ph)), st * (r * np.sin(ph) + a * np.cos(ph)), r * ct]
        )
    s = np.sqrt(r * r + a * a) if metric != "minkowski" else r
    return np.array([s * st * np.cos(ph), s * st * np.sin(ph), r * ct])


def bl_to_cartesian(
    metric: str,
    a: float,
    r: float,
    th: float,
    ph: float,
    rdot: float = 0.0,
    thdot: float = 0.0,
    phdot: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Position and coordinate velocity dx^i/dT of a particle given BL (r, th, ph) and d/dt_BL rates."""
    jac = jacobian(metric, a, r, th, ph)
    u = jac @ np.array([1.0, rdot, thdot, phdot])
    return position(metric, a, r, th, ph), u[1:] / u[0]


def bl_metric(a: float, r: float, th: float) -> np.ndarray:
    """Covariant Kerr metric in BL coordinates (t, r, th, ph), M = 1 (for tests of the transforms)."""
    sig = r * r + (a * np.cos(th)) ** 2
    delta = r * r - 2 * r + a * a
    s2 = np.sin(th) ** 2
    g = np.zeros((4, 4))
    g[0, 0] = -(1 - 2 * r / sig)
    g[0, 3] = g[3, 0] = -2 * a * r * s2 / sig
    g[1, 1] = sig / delta
    g[2, 2] = sig
    g[3, 3] = (r * r + a * a + 2 * a * a * r * s2 / sig) * s2
    return g
