"""A polytropic star in hydrostatic equilibrium under its own gravity (the star of a tidal
disruption; PHANTOM's `star` set-up with relax-o-matic).

The star is a polytrope of index n (Lane-Emden, grsph.analytic.polytrope) of mass mstar and
radius rstar in solar units, made of gas of adiabatic index gamma (the entropy K = P/rho^gamma
follows the profile; it is constant when gamma = 1 + 1/n). The code units are those of a hole
of munit_msun solar masses, G = c = 1 (lengths GM/c^2, times GM/c^3), so that the star's dump is
in the units of the tidal disruption it will meet; the header states them (udist, umass, utime
in cgs) with the star's mass, radius and dynamical time sqrt(R^3/(G M)) in code units.

Equal-mass particles are placed on a cubic lattice (or uniformly at random) in the unit sphere
and stretched radially so that the mass inside each radius follows the profile
(grsph.spheres.stretched_shell), then relaxed into equilibrium in flat space, at rest, under
their pressure and self-gravity (grsph.relax.relax_star): it stops when E_kin/|E_pot| falls
below tol_ekin or after maxits iterations, and the header records how it ended. The relaxed
star is the initial dump, which other scenes can start from (a star is relaxed once). The run
(.in) evolves it in isolation for ndyn dynamical times with self-gravity; with a hole (metric),
the star starts at rest at distance r0 from it (far away, it should behave as in flat space).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from grsph.setups import Scene

from grsph import core
from grsph.analytic.polytrope import PolytropicStar
from grsph.dump import read_dump, units_cgs
from grsph.params import Key, ParamError, Schema, Values, solver_groups
from grsph.particles import Particles
from grsph.relax import mass_coordinates, relax_star, star_density_error
from grsph.spheres import stretched_shell
from grsph.variants import KERNELS, METRICS
from grsph.variants import metric as spacetime

SUMMARY = "a polytropic star (n = 1.5 by default) relaxed into equilibrium under self-gravity"

FIGURE = "star"  #: what grsph-plot draws of its dumps (grsph.apps.plot.FIGURES)

RSUN_CM = 6.959500e10  #: PHANTOM's solar radius [cm]

SCHEMA: Schema = {
    "star": {
        "mstar": Key(1.0, "mass of the star", "M_sun", lo=0.0, lo_open=True),
        "rstar": Key(1.0, "radius of the star", "R_sun", lo=0.0, lo_open=True),
        "n": Key(1.5, "polytropic index of the structure (Lane-Emden)", "", lo=0.5, hi=4.5),
        "gamma": Key(5.0 / 3.0, "adiabatic index of the gas", "", lo=1.0, hi=3.0, lo_open=True),
        "npart": Key(20000, "number of particles, about", "", lo=100, hi=100_000_000),
        "lattice": Key(
            "cubic",
            "initial arrangement stretched onto the profile: a cubic lattice, or uniformly random",
            choices=("cubic", "random"),
        ),
        "seed": Key(1, "random seed (lattice = random)", "", lo=0),
        "munit_msun": Key(
            1e6,
            "mass of the code unit M (lengths GM/c^2, times GM/c^3): that of the hole the star "
            "will meet",
            "M_sun",
            lo=0.0,
            lo_open=True,
        ),
    },
    "relax": {
        "relax": Key(True, "relax the star into equilibrium (grsph.relax.relax_star)"),
        "tol_ekin": Key(
            1e-7, "stop when E_kin/|E_pot| of the shifts is below this", "", lo=0.0, lo_open=True
        ),
        "maxits": Key(1000, "stop after this many iterations at most", "", lo=1, hi=1_000_000),
        "relaxed_dump": Key(
            "",
            "start from the star of this dump (a star scene's, relaxed: it is moved to &place, "
            "not relaxed again; its star must be the one &star describes); '' = build it here",
        ),
    },
    "place": {
        "metric": Key("minkowski", "spacetime of the run", choices=tuple(METRICS)),
        "spin": Key(0.0, "dimensionless spin a/M (kerr, kerrschild)", "", lo=-1.0, hi=1.0),
        "r0": Key(
            1e4, "distance of the star (at rest) from the hole (curved metrics)", "M", lo=10.0
        ),
    },
    "run": {
        "kernel": Key(
            "cubic", "SPH kernel (PHANTOM's stars use the cubic)", choices=tuple(KERNELS)
        ),
        "hfact": Key(1.2, "h = hfact (m/rho*)^(1/3)", "", lo=0.5, hi=3.0),
        "tree_accuracy": Key(0.5, "opening angle of the gravity tree", "", lo=0.0, hi=1.0),
        "ndyn": Key(
            10.0, "run length in dynamical times sqrt(R^3/(G M))", "", lo=0.0, lo_open=True
        ),
        "ndumps": Key(10, "number of dumps", "", lo=1, hi=100000),
    },
}

GROUP_DOCS = {
    "star": "the star and the code units",
    "relax": "relaxation into equilibrium (relax-o-matic)",
    "place": "where the star is",
    "run": "solver choices and output",
}


def make(values: Values, directory: Path) -> Scene:
    """The (relaxed) star, its header entries and the .in settings."""
    s, rl, pl, run = values["star"], values["relax"], values["place"], values["run"]
    units = units_cgs(s["munit_msun"])
    radius = s["rstar"] * RSUN_CM / units["udist"]
    star = PolytropicStar(s["n"], s["mstar"] / s["munit_msun"], radius, s["gamma"])
    metric = pl["metric"]
    curved = METRICS[metric].curved
    why = spacetime(metric).spin_error(pl["spin"])
    if why:
        raise ParamError(f"&place spin = {pl['spin']}: {why}")
    if curved and pl["r0"] < 10 * radius:
        raise ParamError(
            f"&place r0 = {pl['r0']}: the star (radius {radius:.4g} M) must start far from the hole"
        )
    if 2 * star.mass / radius > 1e-2:
        raise ParamError(
            f"&star: 2GM/(R c^2) = {2 * star.mass / radius:.3g}: the star is too compact for Newtonian "
            "self-gravity (a star of mstar M_sun and rstar R_sun, in units of munit_msun)"
        )
    header: dict = {}
    warnings: list[str] = []
    if rl["relaxed_dump"]:
        p, header = relaxed_star(
            rl["relaxed_dump"], star, s["munit_msun"], run["kernel"], run["hfact"]
        )
    else:
        p = _particles(star, s["npart"], s["lattice"], s["seed"], run["hfact"])
        res = relax_star(
            p, star, run["kernel"], run["hfact"], run["tree_accuracy"], rl["tol_ekin"],
            rl["maxits"] if rl["relax"] else 0, progress=sys.stderr.isatty(),
        )  # fmt: skip
        if rl["relax"]:
            if not res.converged:
                warnings.append(
                    f"the relaxation stopped at maxits = {rl['maxits']} with E_kin/|E_pot| = "
                    f"{res.ekin_epot:.2e} (tol_ekin = {rl['tol_ekin']:g}; density error "
                    f"{100 * res.density_error:.2f} %): raise maxits for a quieter star"
                )
            header.update(
                relax_iterations=res.iterations,
                relax_converged=int(res.converged),
                relax_ekin_epot=res.ekin_epot,
                relax_error_before=res.error_before,
            )
    pmass = float(p.massoftype[0])
    header["star_density_error"] = star_density_error(
        p.fluid["dens"], mass_coordinates(p.xyz, pmass), star
    )
    centre = np.array([pl["r0"], 0.0, 0.0]) if curved else np.zeros(3)
    place(p, centre, np.zeros(3), metric, pl["spin"], star.gamma)
    tdyn = star.dynamical_time
    tmax = run["ndyn"] * tdyn
    header.update(
        ndim=3,
        periodic=np.zeros(3, dtype=np.int32),
        xmin=-np.ones(3),
        xmax=np.ones(3),
        ien_type="entropy",
        gamma=star.gamma,
        ieos=2,
        hfact=run["hfact"],
        mbh_msun=s["munit_msun"],
        **units,
        star_n=star.n,
        star_mass=star.mass,
        star_radius=star.radius,
        star_tdyn=tdyn,
        star_centre=centre,
        star_mstar_msun=s["mstar"],
        star_rstar_rsun=s["rstar"],
    )
    run_values = {
        "run": {"tmax": tmax, "dtmax": tmax / run["ndumps"]},
        "metric": {"metric": metric, "mass1": 1.0, "spin": pl["spin"]},
        "eos": {"ieos": 2, "gamma": star.gamma},
        **solver_groups(run["kernel"], run["hfact"], "entropy"),
        "gravity": {"selfgravity": True, "tree_accuracy": run["tree_accuracy"]},
        "accretion": {"accradius1": spacetime(metric).default_accradius(pl["spin"])},
    }
    return Scene(p, header, run_values, warnings)


def _particles(
    star: PolytropicStar, npart: int, lattice: str, seed: int, hfact: float
) -> Particles:
    """About npart equal-mass particles at rest stretched onto the star's profile (module header),
    h from the profile's density."""
    if lattice == "cubic":
        x = stretched_shell(0.0, star.radius, star.density, npart)
    else:
        rng = np.random.default_rng(seed)
        u = rng.normal(size=(npart, 3))
        u /= np.linalg.norm(u, axis=1)[:, None]
        m = rng.uniform(0.0, star.mass, npart)  # the mass coordinate of each: uniform in mass
        x = u * star.radius_of_mass(m)[:, None]
    n = len(x)
    p = Particles.zeros(n, mass=star.mass / n)
    p.add_fluid()
    p.xyz[:] = x
    rho = star.density(np.linalg.norm(x, axis=1))
    p.h[:] = hfact * (star.mass / n / np.maximum(rho, 1e-3 * star.central_density)) ** (1 / 3)
    return p


#: what a relaxed star's dump keeps of its relaxation (copied into the headers of its reuses)
RELAX_KEYS = ("relax_iterations", "relax_converged", "relax_ekin_epot", "relax_error_before")


def relaxed_star(
    path: str, star: PolytropicStar, munit_msun: float, kernel: str, hfact: float
) -> tuple[Particles, dict]:
    """The particles of the star in dump ``path`` about their centre of mass, at rest, with their
    flat-space state, and the header entries of its relaxation; ParamError if it is not the star
    &star describes, or was relaxed with another kernel or hfact (its equilibrium is that SPH's)."""
    d = read_dump(path)
    h = d.header
    if h.get("scene") != "star":
        raise ParamError(
            f"&relax relaxed_dump = '{path}': not a star scene's dump (scene = {h.get('scene')!r})"
        )
    mine = {"star_n": star.n, "star_mass": star.mass, "star_radius": star.radius, "gamma": star.gamma,
            "mbh_msun": munit_msun}  # fmt: skip
    for key, value in mine.items():
        if not np.isclose(float(h.get(key, np.nan)), value, rtol=1e-9, atol=0.0):
            raise ParamError(
                f"&relax relaxed_dump = '{path}': its {key} = {h.get(key)}, but &star gives {value:.10g}: "
                "relax the star you mean, or set &star to the dump's"
            )
    solver = {"kernel": d.params.get("kernel", {}).get("kernel"), "hfact": h.get("hfact")}
    for key, value in {"kernel": kernel, "hfact": hfact}.items():
        if solver[key] != value:
            raise ParamError(
                f"&relax relaxed_dump = '{path}': relaxed with {key} = {solver[key]!r}, but &run gives "
                f"{value!r}: a star is in equilibrium for the SPH it was relaxed with"
            )
    p = d.particles
    if METRICS[str(h["metric"])].curved or d.time != 0.0:
        raise ParamError(
            f"&relax relaxed_dump = '{path}': expected the initial dump of a star set up in minkowski "
            f"(it is at t = {d.time:g} in {h['metric']})"
        )
    p.xyz -= p.xyz.mean(axis=0)
    return p, {k: h[k] for k in RELAX_KEYS if k in h}


def place(
    p: Particles, centre: np.ndarray, velocity: np.ndarray, metric: str, spin: float, gamma: float
) -> None:
    """Move the star (its flat-space state) so that its centre of mass is at ``centre`` in
    ``metric`` (the relaxation's shifts need not keep it in place), every particle with the
    coordinate velocity ``velocity``: rho* and p_i from rho, u and v there, the entropy kept."""
    f = p.fluid
    p.xyz += centre - p.xyz.mean(axis=0)
    p.vxyz[:] = velocity
    core.set_metric(metric, 1.0, spin)
    core.set_eos(2, gamma)
    entropy = f["en"].copy()
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], "entropy", f["rhostar"], p.pxyz, f["en"])
    f["en"][:] = entropy  # K itself: through u (~1e-6 of the rest mass) it comes back to 1e-10 only


def exact_solution(header: dict, r: np.ndarray, t: float) -> np.ndarray:
    """The star's equilibrium density at distance r from its centre (static: t is not used)."""
    star = PolytropicStar(
        float(header["star_n"]), float(header["star_mass"]), float(header["star_radius"]),
        float(header["gamma"]),
    )  # fmt: skip
    return star.density(r)


def structure(d) -> dict[str, float]:
    """What tells a star's equilibrium from its motion, for tests and the record of a run: the
    central density (median SPH density of the innermost 2 % of the mass), the radii holding
    50 % and 90 % of the mass, and the largest speed |v|, each about the centre of mass."""
    p = d.particles
    live = p.alive
    x = p.xyz[live] - p.xyz[live].mean(axis=0)
    r = np.linalg.norm(x, axis=1)
    order = np.argsort(r)
    n = len(r)
    inner = order[: max(1, n // 50)]
    return {
        "rho_c": float(np.median(p.fluid["dens"][live][inner])),
        "r50": float(r[order[n // 2]]),
        "r90": float(r[order[(9 * n) // 10]]),
        "vmax": float(np.linalg.norm(p.vxyz[live], axis=1).max()),
    }
