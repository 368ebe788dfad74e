"""A Fishbone-Moncrief torus around a Kerr hole (Fishbone & Moncrief 1976, ApJ 207, 962).

The barotropic torus of constant l = u^t u_phi with its inner edge at rin and its pressure
maximum at rmax (the EHT code-comparison torus by default: a = 0.9375, rin = 6M, rmax = 12M,
gamma = 4/3), in equilibrium on circular orbits, in either Cartesian form of the Kerr metric
(``kerr``: Boyer-Lindquist, LP19's; ``kerrschild``) or in ``schwarzschild`` for a = 0.
The density is normalised to rhomax at the pressure maximum (without self-gravity the density
scale only sets the unit of mass; the specific internal energy u = (h - 1)/gamma does not
depend on it). The region r >= rin is filled: ln h is positive again close to the hole, in a
region the torus does not reach.

Placement: equal-mass particles on rings about the z axis, each ring uniformly spaced in phi (a
random phase per ring) so that the differential rotation of the torus only slides the rings past
one another: a ring turns rigidly at its Omega and keeps its order, where a lattice would be sheared
into disorder within a tenth of an orbit (the disorder is SPH noise, and the noise heats the torus).
The rings stand on points of the meridional half-plane (R, z) whose number density is
n2 = (rho*/m)^(2/3) (a square lattice of spacing (m/rho*_max)^(1/3), each site kept where a
quasi-random threshold, an additive recurrence over its indices, lies below n2/n2_max), relaxed in
two dimensions onto n2 (grsph.relax, ndim = 2); the ring at a point of SPH number density n2_k has
N_k = 2 pi R_k rho*_k/(m n2_k) particles, so that the particles' number density follows
rho* = sqrt(-g) rho U^0, the conserved density of the scheme. m is chosen for about npart particles.
Velocity: the gas turns at Omega = u^phi/u^t about the z axis; with u^r = 0 the Kerr-Schild
shifts t_KS - t and phi_KS - phi (functions of r only) do not change it, so in both forms
dx/dt = Omega (-y, x, 0).
Solver: Wendland C4 with the reconstructed viscosity at alpha = 6 by default, the combination that
keeps this torus in equilibrium over three orbits at 8e4 particles (docs/design-notes.md).
Optional perturbation: u multiplied by 1 + perturb * xi, xi uniform in [-1, 1] (as HARM's
torus), which seeds the instabilities of a torus without changing its mean state.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grsph.setups import Scene

from grsph import core
from grsph.analytic import torus
from grsph.lattice import ROBERTS_2D
from grsph.params import Key, ParamError, Schema, Values, solver_groups
from grsph.particles import ITYPE_GAS, Particles
from grsph.relax import relax
from grsph.variants import KERNELS, VISCOSITIES
from grsph.variants import metric as spacetime

SUMMARY = "Fishbone-Moncrief torus in equilibrium around a spinning hole (a = 0.9375)"

FIGURE = "torus"  #: what grsph-plot draws of its dumps (grsph.apps.plot.FIGURES)

SCHEMA: Schema = {
    "torus": {
        "metric": Key(
            "kerr",
            "Cartesian form of the Kerr metric: kerr (Boyer-Lindquist), kerrschild, or "
            "schwarzschild (spin 0)",
            choices=("kerr", "kerrschild", "schwarzschild"),
        ),
        "spin": Key(0.9375, "dimensionless spin a/M (negative: retrograde torus)", "", lo=-1.0, hi=1.0),
        "rin": Key(6.0, "inner edge of the torus (Boyer-Lindquist r)", "M", lo=0.0, lo_open=True),
        "rmax": Key(12.0, "radius of the pressure maximum", "M", lo=0.0, lo_open=True),
        "gamma": Key(4.0 / 3.0, "adiabatic index of P = kappa rho^gamma", "", lo=1.0, hi=3.0, lo_open=True),
        "rhomax": Key(1.0, "density at the pressure maximum", "", lo=0.0, lo_open=True),
        "npart": Key(100000, "number of particles, about", "", lo=100, hi=100_000_000),
        "nrelax": Key(100, "iterations relaxing the meridional ring positions (0: none; grsph.relax)", "", lo=0, hi=10000),
        "perturb": Key(0.0, "relative random perturbation of u (0: none)", "", lo=0.0, hi=0.5),
        "seed": Key(1, "random seed of the ring phases and of the perturbation", "", lo=0, hi=2**31 - 1),
    },
    "run": {
        "kernel": Key(
            "wendlandc4",
            "SPH kernel (Wendland C4's ~110 neighbours hold the torus longest at 4e4 particles and more; the "
            "cubic's ~60 are cheaper and hold better at 1e4: docs/benchmarks.md)",
            choices=tuple(KERNELS),
        ),
        "alpha": Key(
            6.0,
            "artificial viscosity (constant; 6 for the reconstructed viscosity, which a smooth shear does not "
            "feel; ~0.1 for the standard one, which is also a shear viscosity)",
            "",
            lo=0.0,
            hi=10.0,
        ),
        "viscosity": Key(
            "reconstructed",
            "velocity jump the viscosity sees: reconstructed (what a limited linear reconstruction leaves; the "
            "torus holds longest) or standard (the pair's, LP19; cheaper per step, but the torus "
            "spreads: docs/design-notes.md)",
            choices=tuple(VISCOSITIES),
        ),
        "alphau": Key(0.1, "artificial conductivity", "", lo=0.0, hi=10.0),
        "norbits": Key(3.0, "run time in orbital periods at rmax", "", lo=0.0, lo_open=True),
        "ndumps": Key(30, "number of dumps", "", lo=1, hi=100000),
    },
}  # fmt: skip

GROUP_DOCS = {"torus": "the torus and its hole (M = 1)", "run": "solver choices and output"}


def orbital_period(rmax: float, spin: float) -> float:
    """2 pi/Omega of the prograde circular orbit at rmax: 2 pi (r^(3/2) + a) (M = 1)."""
    return float(2 * np.pi * (rmax**1.5 + spin))


def make(values: Values, directory: Path) -> Scene:
    """Particles of the torus, the header entries and the .in settings."""
    t, run = values["torus"], values["run"]
    metric, spin, rin, rmax, gamma = t["metric"], t["spin"], t["rin"], t["rmax"], t["gamma"]
    _check(metric, spin, rin, rmax)
    core.set_metric(metric, 1.0, spin)
    hmax = float(np.exp(torus.log_enthalpy(rmax, np.pi / 2, rin, rmax, spin)))
    kappa = (hmax - 1) * (gamma - 1) / (gamma * t["rhomax"] ** (gamma - 1))

    def fields(x: np.ndarray) -> tuple[np.ndarray, ...]:
        return torus_fields(x, rin, rmax, spin, gamma, kappa)

    rextent, zextent = _extent(rin, rmax, spin)
    total, rhostar_max = _mass_and_peak(fields, rextent, zextent)
    mass = total / t["npart"]
    hfact = KERNELS[run["kernel"]].hfact
    rng = np.random.default_rng(t["seed"])
    x = _rings(fields, rextent, zextent, mass, rhostar_max, run["kernel"], hfact, gamma, t["nrelax"],
               (metric, 1.0, spin), rng)  # fmt: skip
    inside, rho, u, v, rhostar = fields(x)
    x, rho, u, v, rhostar = x[inside], rho[inside], u[inside], v[inside], rhostar[inside]
    n = len(x)
    if n < 100:
        raise ParamError(f"&torus npart = {t['npart']}: the rings hold only {n} particles")
    p = Particles.zeros(n, mass=mass)
    p.add_fluid()
    p.xyz[:] = x
    p.h[:] = hfact * (mass / rhostar) ** (1 / 3)
    p.vxyz[:] = v
    if t["perturb"] > 0:
        u = u * (1 + t["perturb"] * rng.uniform(-1, 1, n))
    f = p.fluid
    f["dens"][:] = rho
    f["u"][:] = u
    f["pr"][:] = (gamma - 1) * rho * u
    f["w"][:] = 1 + gamma * u
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], "entropy", f["rhostar"], p.pxyz, f["en"])
    period = orbital_period(rmax, spin)
    tmax = run["norbits"] * period
    header = {
        "ndim": 3,
        "periodic": np.zeros(3, dtype=np.int32),
        "xmin": np.array([-rextent, -rextent, -zextent]),
        "xmax": np.array([rextent, rextent, zextent]),
        "ien_type": "entropy",
        "gamma": gamma,
        "ieos": 2,
        "hfact": hfact,
        "mbh_msun": 1.0,
        "torus_rin": rin,
        "torus_rmax": rmax,
        "torus_kappa": kappa,
        "torus_rhomax": t["rhomax"],
        "torus_period": period,
    }
    run_values = {
        "run": {"tmax": tmax, "dtmax": tmax / run["ndumps"]},
        "metric": {"metric": metric, "mass1": 1.0, "spin": spin},
        "eos": {"ieos": 2, "gamma": gamma},
        **solver_groups(
            run["kernel"],
            hfact,
            "entropy",
            alpha=run["alpha"],
            viscosity=run["viscosity"],
            alphau=run["alphau"],
        ),
        "accretion": {"accradius1": spacetime(metric).default_accradius(spin)},
        # the inner edge sets the global step of the whole torus: individual steps halve the work
        "timestep": {"ind_timesteps": True},
    }
    return Scene(p, header, run_values)


def torus_fields(
    x: np.ndarray, rin: float, rmax: float, spin: float, gamma: float, kappa: float
) -> tuple[np.ndarray, ...]:
    """(inside, rho, u, v, rho*) of the FM torus at Cartesian points x (zero outside), in the
    metric the core holds (its Cartesian BL or KS coordinates)."""
    n = len(x)
    rho, u, v, rhostar = np.zeros(n), np.zeros(n), np.zeros((n, 3)), np.zeros(n)
    r, _ = core.metric_radius(x)
    # the torus formulae are evaluated only at r >= rin (Delta < 0 inside the horizon)
    outer = np.flatnonzero(r >= rin)
    theta = np.arccos(np.clip(x[outer, 2] / r[outer], -1.0, 1.0))
    rho_o, pr_o, _ = torus.state(r[outer], theta, rin, rmax, spin, gamma, kappa)
    gas = rho_o > 0
    inside = np.zeros(n, dtype=bool)
    inside[outer[gas]] = True
    rho[inside] = rho_o[gas]
    u[inside] = pr_o[gas] / ((gamma - 1) * rho_o[gas])
    omega = torus.angular_velocity(r[inside], theta[gas], rmax, spin)
    xi = x[inside]
    v[inside] = omega[:, None] * np.stack([-xi[:, 1], xi[:, 0], np.zeros(len(xi))], axis=1)
    m = int(inside.sum())
    if m:
        rs = np.zeros(m)
        core.set_eos(2, gamma)
        core.prim2cons(
            xi, v[inside], rho[inside], u[inside], "entropy", rs, np.zeros((m, 3)), np.zeros(m)
        )
        rhostar[inside] = rs
    return inside, rho, u, v, rhostar


def header_fields(header: dict, x: np.ndarray) -> tuple[np.ndarray, ...]:
    """torus_fields of the torus a dump header describes (the core's metric set from it)."""
    core.set_metric(header["metric"], header["mass1"], header["spin"])
    return torus_fields(
        x, header["torus_rin"], header["torus_rmax"], header["spin"], header["gamma"],
        header["torus_kappa"],
    )  # fmt: skip


def _check(metric: str, spin: float, rin: float, rmax: float) -> None:
    """Clear errors for a torus that does not exist or that this metric cannot hold."""
    why = spacetime(metric).spin_error(spin)
    if why:
        raise ParamError(f"&torus spin = {spin}: {why}")
    if not rin > spacetime(metric).horizon(spin):
        raise ParamError(f"&torus rin = {rin}: the inner edge must lie outside the horizon")
    if not rmax > rin:
        raise ParamError(f"&torus rmax = {rmax}: must exceed rin = {rin}")
    if not torus.log_enthalpy(rmax, np.pi / 2, rin, rmax, spin) > 0:
        raise ParamError(
            f"&torus rin = {rin}, rmax = {rmax}, spin = {spin}: no torus (ln h <= 0 at rmax); rin lies "
            "inside the cusp of this angular momentum, move rin out (a retrograde torus needs "
            "rin beyond the retrograde ISCO, 9M at a = -0.99)"
        )


def _extent(rin: float, rmax: float, spin: float) -> tuple[float, float]:
    """Half-widths (cylindrical radius, height) of a box holding the torus, in Cartesian units."""
    rout = torus.outer_edge(rin, rmax, spin)
    r, theta = np.meshgrid(np.linspace(rin, rout, 400), np.linspace(1e-3, np.pi / 2, 400))
    inside = torus.log_enthalpy(r, theta, rin, rmax, spin) > 0
    zmax = float((r * np.cos(theta))[inside].max())
    margin = 0.02 * rout
    return float(np.hypot(rout, spin)) + margin, zmax + margin


def _rings(
    fields, rextent, zextent, mass, rhostar_max, kernel, hfact, gamma, nrelax, metric, rng
) -> np.ndarray:
    """Positions of the particles on rings (module header): the meridional points, relaxed in 2D
    onto n2 = (rho*/m)^(2/3), each carrying N_k = 2 pi R_k rho*_k/(m n2_k) particles at phases
    2 pi (j + xi_k)/N_k, xi_k uniform in [0, 1)."""

    def rhostar(rz: np.ndarray) -> np.ndarray:
        return fields(np.stack([rz[:, 0], np.zeros(len(rz)), rz[:, 1]], axis=1))[4]

    def n2(xy: np.ndarray) -> np.ndarray:  # points (R, z, 0) of the relaxation
        return (rhostar(xy) / mass) ** (2 / 3)

    d0 = (mass / rhostar_max) ** (1 / 3)
    nr, nz = int(np.ceil(rextent / d0)), int(np.ceil(zextent / d0))
    idx = np.array(np.meshgrid(np.arange(nr), np.arange(-nz, nz), indexing="ij")).reshape(2, -1).T
    rz = (idx + 0.5) * d0
    rank = np.mod(0.5 + idx @ ROBERTS_2D, 1.0)  # Roberts' recurrence over the site indices
    keep = rank < (rhostar(rz) / rhostar_max) ** (2 / 3)
    npts = int(keep.sum())
    points = Particles.zeros(npts, mass=1.0)
    points.add_fluid()
    points.xyz[:, :2] = rz[keep]
    points.h[:] = hfact / np.sqrt(n2(points.xyz))
    result = relax(points, n2, kernel, hfact, gamma, nrelax, metric=metric, ndim=2)
    print(
        f"{npts} rings, meridional points relaxed onto (rho*/m)^(2/3): rms density error "
        f"{result.error_before:.3g} -> {result.error_after:.3g} in {result.iterations} iterations"
    )
    big_r, z = points.xyz[:, 0], points.xyz[:, 1]
    nphi = np.maximum(
        1, np.rint(2 * np.pi * big_r * rhostar(points.xyz) / (mass * points.fluid["rhostar"]))
    )
    nphi = nphi.astype(int)
    ring = np.repeat(np.arange(npts), nphi)
    j = np.arange(ring.size) - np.repeat(np.cumsum(nphi) - nphi, nphi)
    phi = 2 * np.pi * (j + rng.uniform(0, 1, npts)[ring]) / nphi[ring]
    return np.stack([big_r[ring] * np.cos(phi), big_r[ring] * np.sin(phi), z[ring]], axis=1)


def _mass_and_peak(fields, rextent: float, zextent: float) -> tuple[float, float]:
    """Rest mass M = int rho* 2 pi R dR dz of the torus, on a meridional grid (it is
    axisymmetric), and rho*_max."""
    nr, nz = 600, 600
    rr = (np.arange(nr) + 0.5) * rextent / nr
    zz = (np.arange(nz) + 0.5 - nz / 2) * 2 * zextent / nz
    big_r, z = np.meshgrid(rr, zz, indexing="ij")
    x = np.stack([big_r.ravel(), np.zeros(big_r.size), z.ravel()], axis=1)
    rhostar = fields(x)[4]
    mass = float(np.sum(rhostar * 2 * np.pi * x[:, 0]) * (rextent / nr) * (2 * zextent / nz))
    return mass, float(rhostar.max())


def exact_density(header: dict, r: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The FM density of the scene at BL (r, theta)."""
    return torus.state(
        r, theta, header["torus_rin"], header["torus_rmax"], header["spin"], header["gamma"],
        header["torus_kappa"],
    )[0]  # fmt: skip


def equatorial_profile(
    d, dr: float = 2.0, dz: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bin centres, median SPH density of the live gas within |z| < dz in each bin of metric
    radius r of width dr from rin, FM density at the centres); NaN where a bin holds < 4 particles."""
    h = d.header
    p = d.particles
    gas = p.alive & (p.itype == ITYPE_GAS)
    x, rho = p.xyz[gas], p.fluid["dens"][gas]
    core.set_metric(h["metric"], h["mass1"], h["spin"])
    r, _ = core.metric_radius(x)
    edges = np.arange(
        h["torus_rin"], torus.outer_edge(h["torus_rin"], h["torus_rmax"], h["spin"]) + dr, dr
    )
    eq = np.abs(x[:, 2]) < dz
    k = np.digitize(r[eq], edges) - 1
    prof = np.array(
        [
            np.median(rho[eq][k == i]) if np.sum(k == i) >= 4 else np.nan
            for i in range(len(edges) - 1)
        ]
    )
    centres = 0.5 * (edges[1:] + edges[:-1])
    return centres, prof, exact_density(h, centres, np.full(len(centres), np.pi / 2))


def profile_error(d) -> float:
    """Mean |rho_SPH/rho_FM - 1| of the equatorial profile over the bins where rho_FM > rhomax/10
    (the body of the torus; the steep edges are left out)."""
    _, prof, exact = equatorial_profile(d)
    return _body_deviation(prof, exact, exact, d.header["torus_rhomax"])


def profile_change(first, last) -> float:
    """Mean |rho_last/rho_first - 1| of the equatorial profiles of two dumps of one run, over the
    bins of the torus body (rho_FM > rhomax/10), as in profile_error."""
    _, ref, exact = equatorial_profile(first)
    return _body_deviation(equatorial_profile(last)[1], ref, exact, first.header["torus_rhomax"])


def _body_deviation(prof: np.ndarray, ref: np.ndarray, exact: np.ndarray, rhomax: float) -> float:
    """Mean |prof/ref - 1| over the bins where the FM density exact > rhomax/10 (NaN bins left out)."""
    body = exact > 0.1 * rhomax
    return float(np.nanmean(np.abs(prof[body] / ref[body] - 1)))


def density_maximum(d) -> float:
    """Mean SPH density of the densest 1 % of the live gas, over rhomax."""
    rho = np.sort(d.particles.fluid["dens"][d.particles.alive])
    return float(rho[-max(1, len(rho) // 100) :].mean() / d.header["torus_rhomax"])
