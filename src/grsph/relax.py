"""Relaxation of particle arrangements: onto a target density without gravity (relax), and of
stars into hydrostatic equilibrium under their own gravity (relax_star, at the end).

Onto a target density (in the way of PHANTOM's relax_star, Lucas & Price; Diehl et al. 2015,
PASA 32, e048):

Particles placed on a thinned lattice follow a density only on average: the SPH density of
such an arrangement is noisy, and the noise becomes pressure waves and heat once the run starts.
Here the particles are moved, at rest, under the difference between the SPH pressure force of
a fictitious polytrope P = rho*^gamma (in flat space, where the SPH sum is rho* itself) and the
pressure force that the target density would give:

  a_i = -(grad P/rho*)_SPH,i + gamma rho*_t^(gamma-2) grad rho*_t   (at x_i),

which vanishes where the SPH density equals the target. Each iteration moves every particle
by dx_i = a_i dt_i^2/2 with dt_i = C h_i/c_s,i (c_s^2 = gamma rho*_t^(gamma-1)), at most
0.1 h_i, and a move that would leave the target (rho*_t = 0) is not made. The target gradient
is a central difference. What it converges to is reported as the rms relative density error.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from grsph import core
from grsph.analytic.polytrope import PolytropicStar
from grsph.particles import Particles

Target = Callable[[np.ndarray], np.ndarray]


@dataclass
class RelaxResult:
    """rms |rho*_SPH/rho*_t - 1| over the particles before and after, and the iterations taken."""

    error_before: float
    error_after: float
    iterations: int


def flat_space_solver(
    gamma: float, kernel: str, hfact: float, ndim: int, tree_accuracy: float | None = None
) -> None:
    """The core's settings of a relaxation: flat space, P = K rho^gamma, the kernel in ndim
    dimensions, no box, no dissipation (the particles are at rest), and self-gravity with this
    opening angle unless tree_accuracy is None."""
    core.set_metric("minkowski")
    core.set_eos(2, gamma)
    core.set_kernel(kernel, ndim)
    core.set_boundaries(np.zeros(3, dtype=bool), -np.ones(3), np.ones(3))
    core.set_density_params(hfact, 1e-4)
    core.set_viscosity(alpha=0.0, alphau=0.0)
    if tree_accuracy is not None:
        core.set_gravity(True, tree_accuracy)


def shift(acc: np.ndarray, dt: np.ndarray, cap: np.ndarray) -> np.ndarray:
    """The relaxation shifts dx_i = a_i dt_i^2/2 (n, 3), each at most cap_i long."""
    dx = 0.5 * acc * (dt**2)[:, None]
    length = np.linalg.norm(dx, axis=1)
    big = length > cap
    dx[big] *= (cap[big] / length[big])[:, None]
    return dx


def _target_gradient(target: Target, x: np.ndarray, dx: np.ndarray, ndim: int) -> np.ndarray:
    grad = np.zeros_like(x)
    for k in range(ndim):
        step = np.zeros_like(x)
        step[:, k] = dx
        grad[:, k] = (target(x + step) - target(x - step)) / (2 * dx)
    return grad


def relax(
    p: Particles,
    target: Target,
    kernel: str,
    hfact: float,
    gamma: float = 4.0 / 3.0,
    niter: int = 60,
    courant: float = 0.3,
    metric: tuple[str, float, float] = ("minkowski", 1.0, 0.0),
    ndim: int = 3,
) -> RelaxResult:
    """Move the particles of p (fluid, equal mass) so that their SPH density approaches
    target(x) (module header); positions, h and rhostar are changed in place, the other fields
    are not. The target is evaluated in ``metric`` = (name, mass, spin); the SPH forces of the relaxation in Minkowski, in ndim dimensions (ndim = 2: points
    (x, y, 0) of a plane, the kernel and the density two-dimensional). The core's settings are
    restored when it returns."""
    with core.saved_settings():
        return _relax(p, target, kernel, hfact, gamma, niter, courant, metric, ndim)


def _relax(p, target, kernel, hfact, gamma, niter, courant, metric, ndim) -> RelaxResult:
    n = p.n

    def rho_target(x: np.ndarray) -> np.ndarray:  # the target's metric, then flat space again
        core.set_metric(*metric)
        try:
            return target(x)
        finally:
            core.set_metric("minkowski")

    pmass = float(p.massoftype[0])
    f = p.fluid
    flat_space_solver(gamma, kernel, hfact, ndim)
    state = Particles(
        p.xyz.copy(), np.zeros((n, 3)), np.zeros((n, 3)), p.h.copy(), p.itype, p.massoftype
    )
    state.add_fluid()
    state.fluid["en"][:] = 1.0  # K = 1: P = rho*^gamma
    state.fluid["w"][:] = 1.0
    core.derivs_hydro(state, pmass, "entropy")
    rho_t = rho_target(state.xyz)
    before = float(np.sqrt(np.mean((state.fluid["rhostar"] / rho_t - 1) ** 2)))
    for _ in range(niter):
        grad = _target_gradient(rho_target, state.xyz, 1e-3 * state.h, ndim)
        acc = state.fluid["fxyz"] + gamma * rho_t[:, None] ** (gamma - 2) * grad
        dt = courant * state.h / np.sqrt(gamma * rho_t ** (gamma - 1))  # C h/c_s
        xnew = state.xyz + shift(acc, dt, 0.1 * state.h)
        rho_new = rho_target(xnew)
        stay = rho_new > 0
        state.xyz[stay] = xnew[stay]
        rho_t[stay] = rho_new[stay]
        core.derivs_hydro(state, pmass, "entropy")
    after = float(np.sqrt(np.mean((state.fluid["rhostar"] / rho_t - 1) ** 2)))
    p.xyz[:] = state.xyz
    p.h[:] = state.h
    f["rhostar"][:] = state.fluid["rhostar"]
    return RelaxResult(before, after, niter)


# --- stars: relaxation into hydrostatic equilibrium under self-gravity -------------------------


@dataclass
class StarRelaxResult:
    """How a star's relaxation went: iterations taken, whether E_kin/|E_pot| fell below the
    tolerance (False: the iteration cap ended it), the RMS density error (star_density_error)
    before and after, the last E_kin/|E_pot|, and the history (iteration, density error,
    E_kin/|E_pot|) of every iteration."""

    iterations: int
    converged: bool
    error_before: float
    density_error: float
    ekin_epot: float
    history: np.ndarray


def mass_coordinates(xyz: np.ndarray, pmass: float) -> np.ndarray:
    """The mass inside each particle's radius from the centre of mass (half its own included)."""
    r = np.linalg.norm(xyz - xyz.mean(axis=0), axis=1)
    m = np.empty(len(r))
    m[np.argsort(r, kind="stable")] = (np.arange(len(r)) + 0.5) * pmass
    return m


def star_density_error(rho: np.ndarray, m: np.ndarray, star: PolytropicStar) -> float:
    """RMS over particles of (rho_star(m_i) - rho_i)/rho_c: the SPH density rho_i against the
    profile's at the particle's mass coordinate (PHANTOM's measure, Lau et al. 2022)."""
    return float(np.sqrt(np.mean((star.density_at_mass(m) - rho) ** 2)) / star.central_density)


def relax_star(
    p: Particles,
    star: PolytropicStar,
    kernel: str,
    hfact: float,
    tree_accuracy: float = 0.5,
    tol_ekin: float = 1e-7,
    maxits: int = 1000,
    courant: float = 0.3,
    progress: bool = False,
) -> StarRelaxResult:
    """Relax the gas particles of p (equal mass, at rest, in flat space: the star's own frame)
    into hydrostatic equilibrium under their pressure and self-gravity, the relax-o-matic way
    (Lau et al. 2022, MNRAS 512, 5462, appendix C): each iteration shifts every particle by
    dx_i = a_i dt_i^2/2, dt_i = C h_i/c_s,i (C = courant), at most h_i, where a_i is its SPH
    pressure + gravity acceleration, then resets its entropy to the star's at its mass
    coordinate, so that the profile is held while the particles find their places. It stops
    when E_kin/|E_pot| < tol_ekin, E_kin from the shifts' fake velocities dx_i/dt_i, or after
    maxits iterations. p's positions, h and fluid arrays are left relaxed (forces and potential
    of the final state; maxits = 0 gives those of the particles as placed); the core's settings
    are restored when it returns."""
    with core.saved_settings():
        flat_space_solver(star.gamma, kernel, hfact, 3, tree_accuracy)
        return _relax_star(p, star, tol_ekin, maxits, courant, progress)


def _relax_star(p, star, tol_ekin, maxits, courant, progress) -> StarRelaxResult:
    pmass = float(p.massoftype[0])
    f = p.fluid
    p.vxyz[:] = 0.0
    p.pxyz[:] = 0.0
    f["w"][:] = 1.0

    def forces() -> tuple[float, float]:
        m = mass_coordinates(p.xyz, pmass)
        f["en"][:] = star.entropy_at_mass(m)
        core.derivs_hydro(p, pmass, "entropy")
        return star_density_error(f["dens"], m, star), 0.5 * pmass * float(np.sum(f["phi"]))

    error, epot = forces()
    history = [(0, error, np.nan)]
    before = error
    ratio = np.inf
    bar = tqdm(total=maxits, desc="relaxing star", unit="it", disable=not progress, leave=False)
    try:
        while ratio >= tol_ekin and len(history) <= maxits:
            dt = courant * p.h / np.sqrt(star.gamma * f["pr"] / f["dens"])
            dx = shift(f["fxyz"], dt, p.h)
            p.xyz += dx
            ekin = 0.5 * pmass * float(np.sum((dx / dt[:, None]) ** 2))
            error, epot = forces()
            ratio = ekin / abs(epot)
            history.append((len(history), error, ratio))
            bar.update()
            bar.set_postfix_str(f"density error {100 * error:.2f}%, Ekin/|Epot| {ratio:.2e}")
    finally:
        bar.close()
    return StarRelaxResult(
        len(history) - 1, ratio < tol_ekin, before, error, ratio, np.array(history)
    )
