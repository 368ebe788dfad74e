"""Shared helpers for the physics tests: set up a state, integrate it, sample it."""

from __future__ import annotations

import numpy as np

from grsph import core
from grsph.analytic import coordinates


def state(
    metric: str,
    spin: float,
    r: float,
    th: float = np.pi / 2,
    ph: float = 0.0,
    rdot: float = 0.0,
    thdot: float = 0.0,
    phdot: float = 0.0,
):
    """(xyz, vxyz, pxyz, h) arrays of one particle from a BL state, metric already set."""
    x, v = coordinates.bl_to_cartesian(metric, spin, r, th, ph, rdot, thdot, phdot)
    xyz, vxyz, pxyz, h = x[None, :].copy(), v[None, :].copy(), np.zeros((1, 3)), np.ones(1)
    core.prim2cons_dust(xyz, vxyz, pxyz)
    return xyz, vxyz, pxyz, h


def sample(xyz, vxyz, pxyz, h, times) -> dict[str, np.ndarray]:
    """Evolve in place, recording x, p, energy and the metric radius at each time in ``times``."""
    out = {"t": np.asarray(times, dtype=float), "x": [], "p": [], "e": [], "r": [], "alive": []}
    t = 0.0
    energy, lorentz, v = np.zeros(len(h)), np.zeros(len(h)), np.zeros_like(vxyz)
    for tout in times:
        if tout > t:
            core.evolve_dust(t, tout, xyz, pxyz, vxyz, h)
        t = tout
        core.cons2prim_dust(xyz, pxyz, v, energy, lorentz)
        out["x"].append(xyz.copy())
        out["p"].append(pxyz.copy())
        out["e"].append(energy.copy())
        out["r"].append(core.metric_radius(xyz)[0])
        out["alive"].append(h > 0)
    return {k: np.array(v) for k, v in out.items()}


def unwrapped_azimuth(x: np.ndarray) -> np.ndarray:
    """Azimuth atan2(y, x) of samples x (nt, 3), unwrapped to be continuous."""
    return np.unwrap(np.arctan2(x[:, 1], x[:, 0]))


def observed_order(h, err) -> float:
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def fit_sinusoid(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(w, c0) of the sinusoid y = c0 + c1 cos(w t) + c2 sin(w t) fitted by least squares.

    The starting guess comes from the mean spacing of the upward crossings of the mean; the
    fit is then refined over w (linear in c0..c2 for each w).
    """
    from scipy.optimize import minimize_scalar

    mean = y.mean()
    y = y - mean
    up = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    tc = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    w0 = 2 * np.pi / np.mean(np.diff(tc))

    def residual(w):
        basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
        coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
        return float(np.sum((basis @ coef - y) ** 2))

    best = minimize_scalar(residual, bracket=(0.99 * w0, w0, 1.01 * w0), tol=1e-14)
    w = float(best.x)
    basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    coef = np.linalg.lstsq(basis, y, rcond=None)[0]
    return w, float(coef[0] + mean)
