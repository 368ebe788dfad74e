"""Exact spherical accretion onto a Schwarzschild hole (mass ``m``), Michel 1972, in the form of Hawley, Smarr & Wilson 1984.

Two steady radial flows, both in the Schwarzschild radius r (the same in Boyer-Lindquist and in
Kerr-Schild coordinates for a = 0):

- ``geodesic``: pressureless marginally bound inflow (E = 1), u^r = -sqrt(2M/r), rho proportional
  to r^(-3/2) (mass flux 4 pi r^2 rho u^r constant);
- ``michel``: the sonic-point (Michel 1972) flow of a polytrope P = K rho^gamma with K = 1, in the
  form of Hawley, Smarr & Wilson (1984): T = P/rho, n = 1/(gamma - 1), rho = T^n, u = n T,
  mass flux C1 = |u^r| T^n r^2 and Bernoulli constant C2 = (1 + (1 + n) T)^2 (1 - 2M/r + u_r^2),
  both fixed at the sonic point r_c.

The coordinate-dependent parts are u^t and dr/dt: in Boyer-Lindquist coordinates
u^t = sqrt(1 - 2M/r + (u^r)^2)/(1 - 2M/r); in Kerr-Schild coordinates t_KS = t_BL + 2M ln|r/2M - 1|,
so u^t_KS = u^t_BL + 2M u^r/(r - 2M), which stays finite through the horizon. rho* = sqrt(-g) rho u^t
with sqrt(-g) = 1 in both Cartesian forms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

COORDINATES = ("schwarzschild", "kerrschild")


@dataclass
class Flow:
    """Primitive state of a radial flow at radii r: rest-mass density, specific internal energy,
    radial 4-velocity u^r (< 0 for inflow), u^t, coordinate speed dr/dt and rho* = rho u^t."""

    rho: np.ndarray
    u: np.ndarray
    ur: np.ndarray
    ut: np.ndarray
    drdt: np.ndarray
    rhostar: np.ndarray


def time_component(r: np.ndarray, ur: np.ndarray, m: float, coords: str) -> np.ndarray:
    """u^t of a radial flow with 4-velocity u^r at r, in ``schwarzschild`` (BL) or ``kerrschild``."""
    if coords not in COORDINATES:
        raise ValueError(f"coordinates {coords!r}: expected one of {COORDINATES}")
    f = 1 - 2 * m / r
    ut_bl = np.sqrt(f + ur**2) / f
    if coords == "schwarzschild":
        return ut_bl
    # ut_bl diverges at r = 2M, the sum does not: combine before dividing by f
    return (np.sqrt(f + ur**2) + 2 * m / r * ur) / f


def _flow(r, rho, u, ur, m, coords) -> Flow:
    ut = time_component(r, ur, m, coords)
    return Flow(rho, u, ur, ut, ur / ut, rho * ut)


def geodesic(
    r: np.ndarray,
    m: float = 1.0,
    coords: str = "schwarzschild",
    rho0: float = 1.0,
    en0: float = 0.0,
    gamma: float = 5.0 / 3.0,
) -> Flow:
    """Marginally bound geodesic inflow: u^r = -sqrt(2M/r), rho = rho0 r^(-3/2)/sqrt(2M), and the
    adiabatic u = en0 rho^(gamma - 1) that PHANTOM's set-up gives it (effectively cold)."""
    r = np.asarray(r, dtype=float)
    rho = rho0 * r**-1.5 / np.sqrt(2 * m)
    return _flow(r, rho, en0 * rho ** (gamma - 1), -np.sqrt(2 * m / r), m, coords)


@dataclass
class MichelConstants:
    """The sonic point and the two constants of the flow (K = 1)."""

    rc: float
    gamma: float
    m: float
    tc: float
    uc: float
    c1: float
    c2: float

    @property
    def mdot(self) -> float:
        """Rest-mass accretion rate 4 pi r^2 rho |u^r| = 4 pi C1."""
        return 4 * np.pi * self.c1


def min_sonic_radius(gamma: float = 5.0 / 3.0, m: float = 1.0) -> float:
    """The smallest sonic radius of a transonic polytropic flow, (3 gamma - 2)/(2 (gamma - 1)) M.

    At the sonic point the flow speed is the sound speed, V_c^2 = u_c^2/(1 - 3 u_c^2) with
    u_c^2 = M/(2 r_c); a polytrope's sound speed a^2 = gamma T/(1 + (n+1) T) stays below
    sqrt(gamma - 1) however hot it is (T -> infinity), so V_c^2 < gamma - 1 = 1/n, that is
    r_c > (3 gamma - 2)/(2 (gamma - 1)) M: 2.25M for gamma = 5/3, 3M for 4/3 (and the speed
    bound u_c^2 < 1/3, r_c > 1.5M, is then met). T_c diverges as r_c falls to it."""
    return m * (3 * gamma - 2) / (2 * (gamma - 1))


def michel_constants(rc: float = 8.0, gamma: float = 5.0 / 3.0, m: float = 1.0) -> MichelConstants:
    """u_c^2 = M/(2 r_c), V_c^2 = u_c^2/(1 - 3 u_c^2), T_c = n V_c^2/((1 + n)(1 - n V_c^2)), for
    any r_c above min_sonic_radius."""
    rmin = min_sonic_radius(gamma, m)
    if not rc > rmin * (1 + 1e-12):  # at the bound to rounding: T_c would be a rounding error
        raise ValueError(
            f"sonic radius rc = {rc}: a transonic flow with gamma = {gamma:g} needs rc > "
            f"(3 gamma - 2)/(2 (gamma - 1)) M = {rmin:g}M (there the sound speed at the sonic "
            "point reaches its bound sqrt(gamma - 1) and the temperature diverges)"
        )
    n = 1 / (gamma - 1)
    uc2 = m / (2 * rc)
    vc2 = uc2 / (1 - 3 * uc2)
    tc = n * vc2 / ((1 + n) * (1 - n * vc2))
    uc = np.sqrt(uc2)
    c1 = uc * tc**n * rc**2
    c2 = (1 + (1 + n) * tc) ** 2 * (1 - 2 * m / rc + uc2)
    return MichelConstants(rc, gamma, m, tc, uc, c1, c2)


def michel_temperatures(r: np.ndarray, k: MichelConstants) -> np.ndarray:
    """T at radii r on the accretion branch: the smaller root of
    F(T) = (1 + (1+n) T)^2 (A + B T^(-2n)) - C2 (supersonic) inside r_c, the larger (subsonic)
    outside, with A = 1 - 2M/r, B = C1^2/r^4. F is convex with one minimum, where
    G(T) = (1+n) A T^(2n+1) + (1+n)(1-n) B T - n B = 0 (T^(2n+1) F'/(2 (1 + (1+n) T)), which is
    negative as T -> 0 and grows without bound), so the minimum and then each root are bracketed
    and bisected in log T, for every radius at once, to the last bits of T (where the injection
    of a Michel inflow spent most of a run's time in a scalar root finder per radius). Inside
    r = 2M (A <= 0, Kerr-Schild runs) F falls all the way and G has no root: the minimum's
    bisection then ends at the upper end, and the root is bracketed by the whole range."""
    r = np.atleast_1d(np.asarray(r, dtype=float))
    n = 1 / (k.gamma - 1)
    a = 1 - 2 * k.m / r
    b = k.c1**2 / r**4

    def f(lt: np.ndarray) -> np.ndarray:
        return (1 + (1 + n) * np.exp(lt)) ** 2 * (a + b * np.exp(-2 * n * lt)) - k.c2

    def g(lt: np.ndarray) -> np.ndarray:
        t = np.exp(lt)
        return (1 + n) * a * t ** (2 * n + 1) + (1 + n) * (1 - n) * b * t - n * b

    lo = np.full(r.shape, np.log(1e-12))
    hi = np.full(
        r.shape, np.log(1e3 * (1 + k.tc))
    )  # near the smallest sonic radius T_c grows without bound
    lmin = _bisect(g, lo, hi)
    inside = r < k.rc
    lt = _bisect(f, np.where(inside, lo, lmin), np.where(inside, lmin, hi))
    t = np.exp(lt)
    t = np.where(f(lmin) > 0, np.exp(lmin), t)  # numerically at the double root (r ~ r_c)
    return np.where(r == k.rc, k.tc, t)


def _bisect(fun, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The root of fun in each bracket [lo, hi] (fun of opposite signs at the ends; elementwise),
    bisected until no bracket can be halved any more; where fun has one sign at both ends, the
    end nearer to zero is approached."""
    flo = fun(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        done = (mid <= lo) | (mid >= hi)
        if done.all():
            break
        fmid = fun(mid)
        left = np.sign(fmid) == np.sign(flo)
        lo, flo = np.where(left, mid, lo), np.where(left, fmid, flo)
        hi = np.where(left, hi, mid)
    return 0.5 * (lo + hi)


def michel(r: np.ndarray, k: MichelConstants, coords: str = "schwarzschild") -> Flow:
    """The sonic-point accretion flow at radii r."""
    r = np.atleast_1d(np.asarray(r, dtype=float))
    n = 1 / (k.gamma - 1)
    t = michel_temperatures(r, k)
    rho = t**n
    ur = -k.c1 / (r**2 * t**n)
    return _flow(r, rho, n * t, ur, k.m, coords)
