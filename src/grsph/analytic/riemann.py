"""Exact Riemann problems for an ideal gas: special-relativistic (no tangential velocity) and
Newtonian (the limit the SR code must reproduce).

SR solver (Marti & Mueller 1994, J. Fluid Mech. 258, 317; 2003, Living Rev. Relativ. 6, 7;
recipe of Marti & Mueller 1994, JFM 258, 317 and 2003, Sec. 9): for a trial pressure p each wave maps the state ahead of it
to a velocity behind it, v_L(p) for the left wave and v_R(p) for the right one; p* solves
v_L(p) = v_R(p) (monotone, Brent). Rarefactions use the closed-form Riemann invariant of an
ideal gas, shocks the Taub adiabat. c = 1; states are (rho, v, p) with rho the rest-mass
density, v the velocity, p the pressure.

Newtonian solver: the two-shock/two-rarefaction pressure function of Toro (2009, "Riemann
Solvers and Numerical Methods for Fluid Dynamics", Ch. 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq


@dataclass(frozen=True)
class State:
    """A uniform state: rest-mass density, velocity, pressure."""

    rho: float
    v: float
    p: float


@dataclass(frozen=True)
class Solution:
    """The wave pattern of a Riemann problem and its sampler."""

    left: State
    right: State
    gamma: float
    pstar: float
    vstar: float
    rho_left_star: float
    rho_right_star: float
    relativistic: bool

    def sample(self, x, t: float, x0: float = 0.0) -> dict[str, np.ndarray]:
        """rho, v, p and u = p/((gamma - 1) rho) at positions x and time t > 0."""
        xi = (np.asarray(x, dtype=float) - x0) / t
        sampler = _sample_sr if self.relativistic else _sample_newtonian
        rho, v, p = (
            np.array(a) for a in zip(*(sampler(self, s) for s in np.ravel(xi)), strict=True)
        )
        shape = np.shape(xi)
        rho, v, p = rho.reshape(shape), v.reshape(shape), p.reshape(shape)
        return {"rho": rho, "v": v, "p": p, "u": p / ((self.gamma - 1) * rho)}


# --- special relativity ---------------------------------------------------------------------


def _enthalpy(rho, p, g):
    return 1 + g / (g - 1) * p / rho


def _cs(rho, p, g):
    return np.sqrt(g * p / (rho * _enthalpy(rho, p, g)))


def _a_inv(c, g):
    sg = np.sqrt(g - 1)
    return (sg + c) / (sg - c)


def _rarefaction_v(p, a: State, g: float, sign: int) -> float:
    """Velocity behind a rarefaction reaching pressure p; sign -1 left-facing, +1 right-facing."""
    rho = a.rho * (p / a.p) ** (1 / g)
    ratio = (_a_inv(_cs(a.rho, a.p, g), g) / _a_inv(_cs(rho, p, g), g)) ** (
        -sign * 2 / np.sqrt(g - 1)
    )
    x = (1 + a.v) / (1 - a.v) * ratio
    return (x - 1) / (x + 1)


def _shock(p, a: State, g: float, sign: int) -> tuple[float, float, float]:
    """(velocity, density, shock speed) behind a shock of pressure p; sign -1 left-, +1 right-facing."""
    ha = _enthalpy(a.rho, a.p, g)
    dp = a.p - p
    qa = 1 + (g - 1) * dp / (g * p)
    qb = -(g - 1) * dp / (g * p)
    qc = ha * dp / a.rho - ha * ha
    h = (-qb + np.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    rho = g * p / ((g - 1) * (h - 1))
    j = sign * np.sqrt((p - a.p) / (ha / a.rho - h / rho))
    wa2 = 1 / (1 - a.v * a.v)
    vs = (a.rho**2 * wa2 * a.v + sign * abs(j) * np.sqrt(j * j + a.rho**2)) / (
        a.rho**2 * wa2 + j * j
    )
    ws = 1 / np.sqrt(1 - vs * vs)
    wa = np.sqrt(wa2)
    v = (ha * wa * a.v + ws * (p - a.p) / j) / (
        ha * wa + (p - a.p) * (ws * a.v / j + 1 / (a.rho * wa))
    )
    return v, rho, vs


def _wave_v(p, a: State, g: float, sign: int) -> float:
    if p > a.p:
        return _shock(p, a, g, sign)[0]
    if p == a.p:
        return a.v
    return _rarefaction_v(p, a, g, sign)


def solve_sr(left: State, right: State, gamma: float) -> Solution:
    """Solve the special-relativistic Riemann problem (vacuum excluded)."""

    def dv(p):
        return _wave_v(p, left, gamma, -1) - _wave_v(p, right, gamma, +1)

    pmax = max(left.p, right.p)
    lo, hi = 1e-14 * min(left.p, right.p), 2 * pmax
    while dv(hi) > 0:
        hi *= 10
    if dv(lo) < 0:
        raise ValueError("the states separate into a vacuum; not handled")
    pstar = brentq(dv, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    vstar = _wave_v(pstar, left, gamma, -1)
    rl = (
        _shock(pstar, left, gamma, -1)[1]
        if pstar > left.p
        else left.rho * (pstar / left.p) ** (1 / gamma)
    )
    rr = (
        _shock(pstar, right, gamma, +1)[1]
        if pstar > right.p
        else right.rho * (pstar / right.p) ** (1 / gamma)
    )
    return Solution(left, right, gamma, pstar, vstar, rl, rr, relativistic=True)


def _fan_state(
    xi: float, a: State, pstar: float, g: float, sign: int
) -> tuple[float, float, float]:
    """State inside a rarefaction fan at xi = (v + sign c)/(1 + sign v c)."""

    def f(p):
        v = _rarefaction_v(p, a, g, sign)
        c = _cs(a.rho * (p / a.p) ** (1 / g), p, g)
        return (v + sign * c) / (1 + sign * v * c) - xi

    p = brentq(f, pstar, a.p, xtol=1e-300, rtol=1e-14)
    return a.rho * (p / a.p) ** (1 / g), _rarefaction_v(p, a, g, sign), p


def wave_speeds(sol: Solution) -> dict[str, float]:
    """Speeds of the left wave (head, tail), the contact and the right wave (tail, head)."""
    out = {}
    for side, a, sign, rho_star in (
        ("left", sol.left, -1, sol.rho_left_star),
        ("right", sol.right, +1, sol.rho_right_star),
    ):
        g = sol.gamma
        if sol.pstar > a.p:
            vs = (
                _shock(sol.pstar, a, g, sign)[2]
                if sol.relativistic
                else _newton_shock_speed(sol, a, sign)
            )
            out[f"{side}_head"] = out[f"{side}_tail"] = vs
        else:
            if sol.relativistic:
                ca, cs = _cs(a.rho, a.p, g), _cs(rho_star, sol.pstar, g)
                out[f"{side}_head"] = (a.v + sign * ca) / (1 + sign * a.v * ca)
                out[f"{side}_tail"] = (sol.vstar + sign * cs) / (1 + sign * sol.vstar * cs)
            else:
                out[f"{side}_head"] = a.v + sign * np.sqrt(g * a.p / a.rho)
                out[f"{side}_tail"] = sol.vstar + sign * np.sqrt(g * sol.pstar / rho_star)
    out["contact"] = sol.vstar
    return out


def _sample_sr(sol: Solution, xi: float) -> tuple[float, float, float]:
    g, ps, vs = sol.gamma, sol.pstar, sol.vstar
    side, a, sign, rho_star = (
        ("left", sol.left, -1, sol.rho_left_star)
        if xi < vs
        else ("right", sol.right, +1, sol.rho_right_star)
    )
    speeds = wave_speeds(sol)
    head, tail = speeds[f"{side}_head"], speeds[f"{side}_tail"]
    outside = xi < head if sign < 0 else xi > head
    if outside:
        return a.rho, a.v, a.p
    inside_fan = (xi < tail) if sign < 0 else (xi > tail)
    if ps < a.p and inside_fan:
        return _fan_state(xi, a, ps, g, sign)
    return rho_star, vs, ps


# --- Newtonian (Toro 2009, Ch. 4) -----------------------------------------------------------


def _toro_f(p, a: State, g):
    c = np.sqrt(g * a.p / a.rho)
    if p > a.p:
        aa, bb = 2 / ((g + 1) * a.rho), (g - 1) / (g + 1) * a.p
        return (p - a.p) * np.sqrt(aa / (p + bb))
    return 2 * c / (g - 1) * ((p / a.p) ** ((g - 1) / (2 * g)) - 1)


def _newton_shock_speed(sol: Solution, a: State, sign: int) -> float:
    g = sol.gamma
    c = np.sqrt(g * a.p / a.rho)
    return a.v + sign * c * np.sqrt((g + 1) / (2 * g) * sol.pstar / a.p + (g - 1) / (2 * g))


def solve_newtonian(left: State, right: State, gamma: float) -> Solution:
    """Solve the Newtonian Riemann problem for an ideal gas (vacuum excluded)."""

    def f(p):
        return _toro_f(p, left, gamma) + _toro_f(p, right, gamma) + right.v - left.v

    hi = 2 * max(left.p, right.p)
    while f(hi) < 0:
        hi *= 10
    pstar = brentq(f, 1e-14 * min(left.p, right.p), hi, xtol=1e-300, rtol=4 * np.finfo(float).eps)
    vstar = 0.5 * (left.v + right.v) + 0.5 * (
        _toro_f(pstar, right, gamma) - _toro_f(pstar, left, gamma)
    )
    g = gamma

    def rho_star(a: State):
        if pstar > a.p:
            r = pstar / a.p
            return a.rho * (r + (g - 1) / (g + 1)) / ((g - 1) / (g + 1) * r + 1)
        return a.rho * (pstar / a.p) ** (1 / g)

    return Solution(
        left, right, gamma, pstar, vstar, rho_star(left), rho_star(right), relativistic=False
    )


def _sample_newtonian(sol: Solution, xi: float) -> tuple[float, float, float]:
    g = sol.gamma
    side, a, sign, rho_star = (
        ("left", sol.left, -1, sol.rho_left_star)
        if xi < sol.vstar
        else ("right", sol.right, +1, sol.rho_right_star)
    )
    speeds = wave_speeds(sol)
    head, tail = speeds[f"{side}_head"], speeds[f"{side}_tail"]
    if (xi < head) if sign < 0 else (xi > head):
        return a.rho, a.v, a.p
    if sol.pstar < a.p and ((xi < tail) if sign < 0 else (xi > tail)):
        c = np.sqrt(g * a.p / a.rho)
        fac = 2 / (g + 1) - sign * (g - 1) / ((g + 1) * c) * (a.v - xi)
        rho = a.rho * fac ** (2 / (g - 1))
        v = 2 / (g + 1) * (-sign * c + (g - 1) / 2 * a.v + xi)
        return rho, v, a.p * fac ** (2 * g / (g - 1))
    return rho_star, sol.vstar, sol.pstar
