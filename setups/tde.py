"""A tidal disruption: a relaxed polytropic star on an exact Kerr geodesic through the tidal
radius of a spinning hole (PHANTOM's `grtde` set-up, with the orbit made exact).

The star is the `star` scene's (1 M_sun, 1 R_sun, n = 1.5, gamma = 5/3 by default): relaxed into
equilibrium on first use and kept beside the set-up as star_<parameters>_00000.h5 (with its own
.setup and .in), reused by every later set-up of the same star. The hole has mass mbh_msun (the code
unit: G = c = M_BH = 1) and spin a; the tidal radius is r_t = R_* (M_BH/M_*)^(1/3), and the orbit's
pericentre r_p = r_t/beta is the Boyer-Lindquist radius of the geodesic's turning point, not a
Newtonian element. The constants of motion (E, L_z, Q) are solved for r_p, the eccentricity e
(1: parabolic, E = 1) and the inclination iota to the hole's equator, cos(iota) = L_z/sqrt(L_z^2 + Q)
(grsph.analytic.kerr.orbit_constants); orbits that plunge are refused, naming the limit. The star's
centre starts on the incoming branch at r0 (in units of r_t, or at apocentre for bound orbits), as
it crosses the equator northwards at azimuth phi_node (its ascending node), and every particle is
given the centre's coordinate velocity dx/dt (its geodesic's, mapped exactly to the metric's
Cartesian coordinates); across the star, R_* << r0, the geodesics of its particles differ from the
centre's by the tidal field, which the run itself then applies. The run: GR hydrodynamics in the
fixed metric with the star's Newtonian self-gravity (``selfgravity = .false.``: the "mock"
disruption of a star without it), individual timesteps, an accretion radius.

The header records the orbit (tde_E, tde_L, tde_Q, tde_rp, tde_ra, tde_rt, tde_r0, its radial
period and azimuth per radial period for bound orbits, the time to pericentre) and the spread of
specific orbital energy frozen in at pericentre, Delta-epsilon = G M_BH R_*/r_t^2.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
from grsph.setups import Scene
from grsph.setups.star import RSUN_CM, place, relaxed_star

from grsph import core
from grsph.analytic import coordinates, kerr
from grsph.analytic.polytrope import PolytropicStar
from grsph.dump import units_cgs
from grsph.params import Key, ParamError, Schema, Values, solver_groups
from grsph.variants import KERNELS
from grsph.variants import metric as spacetime

SUMMARY = "tidal disruption of a relaxed star on an exact Kerr orbit of any spin, eccentricity and inclination"

FIGURE = "tde"  #: what grsph-plot draws of its dumps (grsph.apps.plot.FIGURES)

SCHEMA: Schema = {
    "star": {
        "mstar": Key(1.0, "mass of the star", "M_sun", lo=0.0, lo_open=True),
        "rstar": Key(1.0, "radius of the star", "R_sun", lo=0.0, lo_open=True),
        "n": Key(1.5, "polytropic index of its structure", "", lo=0.5, hi=4.5),
        "gamma": Key(5.0 / 3.0, "adiabatic index of its gas", "", lo=1.0, hi=3.0, lo_open=True),
        "npart": Key(20000, "number of particles, about", "", lo=100, hi=100_000_000),
        "relaxed_dump": Key("", "a relaxed star scene's dump to use; '' = the one kept here for this star "
                            "(star_<parameters>_00000.h5, relaxed on first use)"),
    },
    "hole": {
        "mbh_msun": Key(1.0e6, "mass of the hole (the code unit of mass)", "M_sun", lo=0.0, lo_open=True),
        "spin": Key(0.0, "dimensionless spin a/M", "", lo=-1.0, hi=1.0),
        "metric": Key("kerr", "Cartesian form of the Kerr metric: kerr (Boyer-Lindquist) or kerrschild "
                      "(through the horizon)", choices=("kerr", "kerrschild")),
    },
    "orbit": {
        "beta": Key(5.0, "penetration factor r_t/r_p (r_p the geodesic pericentre)", "", lo=0.0, lo_open=True),
        "ecc": Key(0.8, "eccentricity (r_a - r_p)/(r_a + r_p) in BL radius; 1 = parabolic", "", lo=0.0, hi=1.0),
        "inclination": Key(0.0, "inclination to the hole's equator, cos(i) = L_z/sqrt(L_z^2 + Q); > 90 retrograde",
                           "deg", lo=0.0, hi=180.0),
        "phi_node": Key(0.0, "azimuth of the ascending node, where the star starts", "deg", lo=-360.0, hi=360.0),
        "start": Key("apocentre", "where the star starts: apocentre (bound orbits, as PHANTOM's grtde) or r0",
                     choices=("apocentre", "r0")),
        "r0": Key(3.0, "starting distance on the incoming branch (start = r0, and parabolic orbits)", "r_t",
                  lo=0.0, lo_open=True),
    },
    "run": {
        "kernel": Key("cubic", "SPH kernel (the star's relaxation used it)", choices=tuple(KERNELS)),
        "hfact": Key(1.2, "h = hfact (m/rho*)^(1/3)", "", lo=0.5, hi=3.0),
        "selfgravity": Key(True, "the star's Newtonian self-gravity (.false.: the mock disruption)"),
        "tree_accuracy": Key(0.5, "opening angle of the gravity tree", "", lo=0.0, hi=1.0),
        "accradius": Key(0.0, "accretion radius (0: the metric's default, just outside the horizon)", "M", lo=0.0),
        "C_force": Key(0.25, "force timestep factor (PHANTOM's 0.25; Kerr-Schild's metric sub-steps are a fifth "
                       "of Boyer-Lindquist's at the same C_force, for the same orbital accuracy: "
                       "docs/design-notes.md)", "", lo=0.0, hi=10.0, lo_open=True),
        "tmax": Key(0.0, "end time (0: twice the time to pericentre)", "M", lo=0.0),
        "ndumps": Key(50, "number of dumps", "", lo=1, hi=100000),
    },
}  # fmt: skip

GROUP_DOCS = {
    "star": "the star (relaxed once, then reused)",
    "hole": "the black hole (M_BH = 1 in code units)",
    "orbit": "the star's orbit, exact in Kerr",
    "run": "solver choices and output",
}


def star_settings(values: Values) -> list[str]:
    """The `star` scene's settings for this scene's star (its relaxation in flat space)."""
    s, h, run = values["star"], values["hole"], values["run"]
    return [f"mstar={s['mstar']!r}", f"rstar={s['rstar']!r}", f"n={s['n']!r}", f"gamma={s['gamma']!r}",
            f"npart={s['npart']}", f"munit_msun={h['mbh_msun']!r}", f"kernel={run['kernel']}",
            f"hfact={run['hfact']!r}", f"tree_accuracy={run['tree_accuracy']!r}"]  # fmt: skip


def star_prefix(values: Values) -> str:
    """The file prefix of the relaxed star kept for this scene's star."""
    s, h, run = values["star"], values["hole"], values["run"]
    return (f"star_m{s['mstar']:g}_r{s['rstar']:g}_n{s['n']:g}_g{s['gamma']:.4g}_N{s['npart']}"
            f"_{run['kernel']}_h{run['hfact']:g}_M{h['mbh_msun']:g}").replace("+", "")  # fmt: skip


def relaxed_star_dump(values: Values, directory: Path) -> tuple[Path, bool]:
    """The relaxed star's dump for this scene, and whether it was made now: the one named in
    &star relaxed_dump, else star_<parameters>_00000.h5 in ``directory``, set up (relaxed) by the
    star scene on first use."""
    from grsph.scene import setup

    given = values["star"]["relaxed_dump"]
    if given:
        path = Path(given) if Path(given).is_absolute() else directory / given
        if not path.is_file():
            raise ParamError(f"&star relaxed_dump = '{given}': no such file in {directory}")
        return path, False
    prefix = star_prefix(values)
    path = directory / f"{prefix}_00000.h5"
    if path.is_file():
        return path, False
    setup("star", star_settings(values), directory, prefix)
    return path, True


def make(values: Values, directory: Path) -> Scene:
    """The star on its orbit, the header entries and the .in settings."""
    s, h, o, run = values["star"], values["hole"], values["orbit"], values["run"]
    spin, metric = h["spin"], h["metric"]
    units = units_cgs(h["mbh_msun"])
    radius = s["rstar"] * RSUN_CM / units["udist"]
    mass = s["mstar"] / h["mbh_msun"]
    star = PolytropicStar(s["n"], mass, radius, s["gamma"])
    rt = radius * (1.0 / mass) ** (1.0 / 3.0)
    rp = rt / o["beta"]
    incl = np.radians(o["inclination"])
    try:
        energy, angmom, carter_q = kerr.orbit_constants(rp, o["ecc"], incl, spin)
    except ValueError as exc:
        raise ParamError(
            f"&orbit beta = {o['beta']:g} (r_p = {rp:.4g}M, r_t = {rt:.4g}M): {exc}"
        ) from None
    bound = o["ecc"] < 1
    ra = rp * (1 + o["ecc"]) / (1 - o["ecc"]) if bound else np.inf
    r0 = ra if bound and o["start"] == "apocentre" else o["r0"] * rt
    if r0 > ra * (1 + 1e-12):
        raise ParamError(f"&orbit r0 = {o['r0']:g} r_t = {r0:.4g}M lies beyond the apocentre {ra:.4g}M: "
                         "start = 'apocentre', or a smaller r0")  # fmt: skip
    if r0 < rp:
        raise ParamError(
            f"&orbit r0 = {o['r0']:g} r_t = {r0:.4g}M lies inside the pericentre {rp:.4g}M"
        )
    if r0 < 2 * radius + rp:
        raise ParamError(
            f"&orbit: the star (radius {radius:.3g}M) starts at {r0:.4g}M, too close to its pericentre"
        )
    r0 = min(r0, ra * (1 - 1e-12)) if bound else r0  # just inside the turning point: R(r0) >= 0
    bl = kerr.orbit_start(energy, angmom, carter_q, spin, r0, np.radians(o["phi_node"]))
    centre, velocity = coordinates.bl_to_cartesian(metric, spin, *bl)
    star_dump, made = relaxed_star_dump(values, directory)
    p, relax_header = relaxed_star(str(star_dump), star, h["mbh_msun"], run["kernel"], run["hfact"])
    place(p, centre, velocity, metric, spin, star.gamma)
    notes = [f"relaxed the star into {star_dump.name} (kept: later set-ups of this star reuse it)" if made
             else f"the star from {star_dump.name}"]  # fmt: skip
    t_peri = pericentre_time(centre, velocity, metric, spin, rp)
    orbit_note = (f"orbit: r_t = {rt:.5g}M, pericentre {rp:.6g}M, E = {energy:.10g}, L_z = {angmom:.8g}, "
                  f"Q = {carter_q:.8g}; starts at r = {r0:.6g}M, reaches pericentre at t = {t_peri:.6g}M")  # fmt: skip
    header = {}
    if bound:
        period, dphi = kerr.orbit_periods(energy, angmom, carter_q, spin, rp, ra)
        orbit_note += (f"; apocentre {ra:.6g}M, radial period {period:.6g}M, azimuth per radial period "
                       f"{np.degrees(dphi):.6g} deg (precession {np.degrees(abs(dphi)) - 360:.6g} deg)")  # fmt: skip
        header |= {"tde_period": period, "tde_dphi": dphi}
    notes.append(orbit_note)
    racc = run["accradius"] or spacetime(metric).default_accradius(spin)
    warnings = []
    if racc > rp - 2 * radius:
        warnings.append(f"&run accradius = {racc:.4g}M reaches into the star's path at pericentre "
                        f"(r_p - 2 R_* = {rp - 2 * radius:.4g}M): gas is accreted as it passes")  # fmt: skip
    tmax = run["tmax"] or 2 * t_peri
    header |= {
        "ndim": 3,
        "periodic": np.zeros(3, dtype=np.int32),
        "xmin": -np.ones(3),
        "xmax": np.ones(3),
        "ien_type": "entropy",
        "gamma": star.gamma,
        "ieos": 2,
        "hfact": run["hfact"],
        "mbh_msun": h["mbh_msun"],
        **units,
        **relax_header,
        "star_n": star.n,
        "star_mass": star.mass,
        "star_radius": star.radius,
        "star_tdyn": star.dynamical_time,
        "star_mstar_msun": s["mstar"],
        "star_rstar_rsun": s["rstar"],
        "tde_beta": o["beta"],
        "tde_ecc": o["ecc"],
        "tde_inclination": o["inclination"],
        "tde_rt": rt,
        "tde_rp": rp,
        "tde_ra": ra if bound else -1.0,
        "tde_r0": r0,
        "tde_E": energy,
        "tde_L": angmom,
        "tde_Q": carter_q,
        "tde_tperi": t_peri,
        "tde_deps": radius / rt**2,
        "tde_centre_x": centre,
        "tde_centre_v": velocity,
    }
    run_values = {
        "run": {"tmax": tmax, "dtmax": tmax / run["ndumps"]},
        "metric": {"metric": metric, "mass1": 1.0, "spin": spin},
        "eos": {"ieos": 2, "gamma": star.gamma},
        **solver_groups(run["kernel"], run["hfact"], "entropy"),
        "gravity": {"selfgravity": run["selfgravity"], "tree_accuracy": run["tree_accuracy"]},
        "accretion": {"accradius1": racc},
        "timestep": {
            "ind_timesteps": True,
            "C_force": run["C_force"],
        },
    }
    return Scene(p, header, run_values, warnings, notes)


def pericentre_time(
    centre: np.ndarray, velocity: np.ndarray, metric: str, spin: float, rp: float
) -> float:
    """The coordinate time the centre's geodesic takes to reach its pericentre rp: the test-particle
    integrator (the run's own) in steps of 1/400 of (r0 - rp)/|v|, then a ternary search for the
    radius' minimum over the last two steps, to 1e-6 of a step."""
    with core.saved_settings():
        core.set_metric(metric, 1.0, spin)
        xyz, vxyz = centre[None, :].copy(), velocity[None, :].copy()
        pxyz, h = np.zeros((1, 3)), np.ones(1)
        core.prim2cons_dust(xyz, vxyz, pxyz)

        def radius_at(state: tuple, t0: float, t1: float) -> tuple[float, tuple]:
            x, pp, v = (a.copy() for a in state)
            if t1 > t0:
                core.evolve_dust(t0, t1, x, pp, v, h)
            return float(core.metric_radius(x)[0][0]), (x, pp, v)

        r0 = float(core.metric_radius(xyz)[0][0])
        dt = max(r0 - rp, 1.0) / max(float(np.linalg.norm(velocity)), 1e-3) / 400
        t, r, state = 0.0, r0, (xyz, pxyz, vxyz)
        before = (t, state)
        while True:
            rnext, nxt = radius_at(state, t, t + dt)
            if rnext > r:  # the minimum lies between t - dt and t + dt
                break
            before, (t, r, state) = (t, state), (t + dt, rnext, nxt)
        t0, state0 = before
        lo, hi = t0, t + dt
        while hi - lo > 1e-6 * dt:
            m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
            if radius_at(state0, t0, m1)[0] < radius_at(state0, t0, m2)[0]:
                hi = m2
            else:
                lo = m1
        return 0.5 * (lo + hi)


def specific_energies(d) -> tuple[np.ndarray, np.ndarray]:
    """(epsilon, m) of the live gas: the specific orbital energy epsilon = -u_t - 1 (geodesic
    energy without the rest mass; bound to the hole where < 0) and the particle masses."""
    from grsph.evfile import energy_and_lorentz

    p = d.particles
    with core.saved_settings():
        core.set_metric(str(d.header["metric"]), 1.0, float(d.header["spin"]))
        _, _, minus_ut = energy_and_lorentz(p)
    live = p.alive
    return minus_ut[live] - 1.0, p.mass[live]


def energy_distribution(d, nbins: int = 60, width: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    """(epsilon/Delta-epsilon at the bin centres, dM/d(epsilon) in units of M_*/Delta-epsilon) of the
    debris about the star's orbital energy E - 1, over +-width Delta-epsilon."""
    eps, m = specific_energies(d)
    deps = float(d.header["tde_deps"])
    centre = float(d.header["tde_E"]) - 1.0
    edges = centre + deps * np.linspace(-width, width, nbins + 1)
    hist, _ = np.histogram(eps, edges, weights=m)
    mstar = float(d.header["star_mass"])
    x = 0.5 * (edges[1:] + edges[:-1])
    return (x - centre) / deps, hist / np.diff(edges) / (mstar / deps)


def fallback_rate(d, nbins: int = 60, geodesic: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(t, dM/dt) of the bound debris returning to pericentre, mapped from its specific energies,
    times from the star's pericentre passage t_peri; dM/dt in M_*/(GM/c^3). The return time of
    debris of energy epsilon is Kepler's, t - t_peri = 2 pi GM/(-2 epsilon)^(3/2), or (geodesic)
    the radial period of the Kerr geodesic with energy E = 1 + epsilon and the star's L_z and Q
    (kerr.return_time, on a grid of energies and interpolated in log |epsilon|): the debris leaves
    pericentre with the star's angular momentum to within R_*/r_p, and relativity makes the return
    of the most bound debris, whose apocentres are closest to the hole, differ most from Kepler's."""
    eps, m = specific_energies(d)
    bound = eps < 0
    if not bound.any():
        return np.zeros(0), np.zeros(0)
    if geodesic:
        period = geodesic_return_times(d, eps[bound])
    else:
        period = 2 * np.pi / (-2 * eps[bound]) ** 1.5
    ok = np.isfinite(period)
    t_return = float(d.header["tde_tperi"]) + period[ok]
    edges = np.geomspace(t_return.min(), t_return.max() * 1.0001, nbins + 1)
    hist, _ = np.histogram(t_return, edges, weights=m[bound][ok])
    return np.sqrt(edges[1:] * edges[:-1]), hist / np.diff(edges) / float(d.header["star_mass"])


def geodesic_return_times(d, eps: np.ndarray, ngrid: int = 64, eps_far: float = 1e-5) -> np.ndarray:
    """Radial periods of the Kerr geodesics with E = 1 + eps (< 0) and the star's L_z and Q,
    computed on a grid in log(-eps) and interpolated (NaN where no bound orbit has them: debris
    that would plunge). Beyond -eps < eps_far (apocentres beyond ~1e5 M, where relativity changes
    the period by less than 1e-4) Kepler's period with the first post-Newtonian correction
    scaled from eps_far, T/T_Kepler - 1 proportional to -eps."""
    from grsph.analytic import kerr

    angmom, carter_q, spin = (float(d.header[k]) for k in ("tde_L", "tde_Q", "spin"))
    x = -np.asarray(eps, dtype=float)
    lo, hi = max(x.min(), eps_far), max(x.max(), eps_far)
    grid = np.geomspace(lo, hi, ngrid) if hi > lo else np.array([lo])
    periods = np.full(len(grid), np.nan)
    for k, g in enumerate(grid):
        with contextlib.suppress(ValueError):
            periods[k] = kerr.return_time(1 - g, angmom, carter_q, spin)
    ratio = periods * (2 * grid) ** 1.5 / (2 * np.pi)  # geodesic over Kepler
    if len(grid) > 1:
        ratio = np.interp(np.log(np.maximum(x, lo)), np.log(grid), ratio)
    ratio = np.where(x < lo, 1 + (ratio - 1) * x / lo, ratio)
    return ratio * 2 * np.pi / (2 * x) ** 1.5


def orbital_normal(d) -> np.ndarray:
    """The unit normal of the debris' orbital plane: the direction of sum m x x v."""
    p = d.particles
    live = p.alive
    lvec = (p.mass[live, None] * np.cross(p.xyz[live], p.vxyz[live])).sum(axis=0)
    return lvec / np.linalg.norm(lvec)
