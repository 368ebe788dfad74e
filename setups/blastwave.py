"""Spherical relativistic blast wave in a 3D box (LP19's `srblast`, their Sec. 5).

A cubic lattice of npartx^3 equal-mass particles fills a box of side `boxsize` (1) centred on
`centre`, rho = 1 everywhere at rest, P = pin inside r < rblast and pout outside (0 by
default), gamma 5/3. In Minkowski (the default) the box is periodic, as in LP19; with a hole
(`metric`, `spin`) the box has free surfaces and falls while the blast expands (a hard case:
there is no equilibrium, only the requirement that the run stays physical). There is no exact
solution; the tests check that the run stays physical (no NaN, P >= 0, no cons2prim failure),
that it keeps its spherical symmetry in flat spacetime, and record the largest Lorentz factor.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grsph.setups import Scene
from scipy.special import expit

from grsph import core
from grsph.lattice import close_packed_box, cubic_box
from grsph.params import Key, ParamError, Schema, Values, solver_groups
from grsph.particles import Particles
from grsph.variants import KERNELS, METRICS
from grsph.variants import metric as spacetime

SUMMARY = "3D spherical relativistic blast wave (P = 100 inside r = 0.125) in a periodic box"

FIGURE = "blast"  #: what grsph-plot draws of its dumps (grsph.apps.plot.FIGURES)

SCHEMA: Schema = {
    "blast": {
        "pin": Key(100.0, "pressure inside the blast radius", "", lo=0.0, lo_open=True),
        "pout": Key(0.0, "pressure outside (0: cold)", "", lo=0.0),
        "rho0": Key(1.0, "rest-mass density", "", lo=0.0, lo_open=True),
        "rblast": Key(0.125, "blast radius", "", lo=0.0, hi=0.5, lo_open=True),
        "gamma": Key(5.0 / 3.0, "adiabatic index", "", lo=1.0, hi=3.0, lo_open=True),
        "npartx": Key(
            40,
            "particles per side of the box (along x for the close-packed lattice)",
            "",
            lo=4,
            hi=1000,
        ),
        "lattice": Key(
            "cubic",
            "particle lattice: cubic, or closepacked (fcc layers, as PHANTOM's srblast and LP19)",
            choices=("cubic", "closepacked"),
        ),
        "smoothfac": Key(
            0.0,
            "width of the blast's edge in particle spacings: u falls as 1/(1 + exp((r - rblast)/(smoothfac dx))) (0: a step; PHANTOM's srblast: 0.1)",
            "",
            lo=0.0,
            hi=10.0,
        ),
        "boxsize": Key(1.0, "side of the box", "", lo=0.0, lo_open=True),
        "metric": Key("minkowski", "spacetime", choices=tuple(METRICS)),
        "spin": Key(0.0, "dimensionless spin a/M (kerr, kerrschild)", "", lo=-1.0, hi=1.0),
        "centre": Key(
            [0.0, 0.0, 0.0], "centre of the blast and of the box (x, y, z)", "M", multi=True
        ),
    },
    "run": {
        "kernel": Key("quintic", "SPH kernel", choices=tuple(KERNELS)),
        "alphau": Key(
            1.0,
            "artificial conductivity (PHANTOM's srblast .in has 0.1, which sharpens the shell: docs/pictures.md)",
            "",
            lo=0.0,
            hi=10.0,
        ),
        "tmax": Key(0.2, "end time", "", lo=0.0, lo_open=True),
        "ndumps": Key(10, "number of dumps", "", lo=1, hi=100000),
    },
}

GROUP_DOCS = {"blast": "the blast", "run": "solver choices and output"}


def make(values: Values, directory: Path) -> Scene:
    """Particles of the blast wave, the header entries and the .in settings."""
    b, run = values["blast"], values["run"]
    nx, side, metric = b["npartx"], b["boxsize"], b["metric"]
    centre = np.asarray(b["centre"], dtype=float)
    if centre.shape != (3,):
        raise ParamError(f"&blast centre = {b['centre']}: expected three values x, y, z")
    why = spacetime(metric).spin_error(b["spin"])
    if why:
        raise ParamError(f"&blast spin = {b['spin']}: {why}")
    if not 2 * b["rblast"] < side:
        raise ParamError(
            f"&blast rblast = {b['rblast']}: the blast must fit in the box (boxsize = {side})"
        )
    racc = spacetime(metric).default_accradius(b["spin"])
    if metric != "minkowski" and np.linalg.norm(centre) - np.sqrt(3) / 2 * side <= racc:
        raise ParamError(
            f"&blast centre = {list(centre)}: the box must lie outside the accretion radius {racc:.3g}M"
        )
    x = (close_packed_box if b["lattice"] == "closepacked" else cubic_box)(nx, side)
    n = len(x)
    p = Particles.zeros(n, mass=b["rho0"] * side**3 / n)
    p.add_fluid()
    p.xyz[:] = x + centre
    f = p.fluid
    r = np.linalg.norm(x, axis=1)
    f["dens"][:] = b["rho0"]
    uin, uout = (b[k] / ((b["gamma"] - 1) * b["rho0"]) for k in ("pin", "pout"))
    if b["smoothfac"] > 0:  # PHANTOM's srblast: a Fermi-function edge smoothfac spacings wide
        width = b["smoothfac"] * side / nx
        f["u"][:] = (uin - uout) * expit(-(r - b["rblast"]) / width) + uout
    else:
        f["u"][:] = np.where(r < b["rblast"], uin, uout)
    f["pr"][:] = (b["gamma"] - 1) * f["dens"] * f["u"]
    f["w"][:] = 1 + b["gamma"] / (b["gamma"] - 1) * f["pr"] / f["dens"]
    hfact = KERNELS[run["kernel"]].hfact
    p.h[:] = hfact * (side**3 / n) ** (1 / 3)
    core.set_metric(metric, 1.0, b["spin"])
    core.set_eos(2, b["gamma"])
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], "entropy", f["rhostar"], p.pxyz, f["en"])
    header = {
        "ndim": 3,
        "periodic": np.full(3, int(metric == "minkowski"), dtype=np.int32),
        "xmin": centre - 0.5 * side,
        "xmax": centre + 0.5 * side,
        "ien_type": "entropy",
        "gamma": b["gamma"],
        "ieos": 2,
        "hfact": hfact,
        "mbh_msun": 1.0,
    }
    run_values = {
        "run": {"tmax": run["tmax"], "dtmax": run["tmax"] / run["ndumps"]},
        "metric": {"metric": metric, "mass1": 1.0, "spin": b["spin"]},
        "eos": {"ieos": 2, "gamma": b["gamma"]},
        **solver_groups(run["kernel"], hfact, "entropy", alphau=run["alphau"]),
        "accretion": {"accradius1": racc},
    }
    return Scene(p, header, run_values)


def shell_radii(xyz: np.ndarray, dens: np.ndarray, centre, ndir: int = 48) -> np.ndarray:
    """The radius of the densest gas in each of ``ndir`` cones about the blast's centre (cone
    axes on a Fibonacci sphere, each particle in the cone of its nearest axis): the density-
    weighted mean radius of each cone's densest 10 % of particles. Its spread over the cones
    measures how spherical the shell stays."""
    k = np.arange(ndir) + 0.5
    cos_t = 1 - 2 * k / ndir
    phi = np.pi * (1 + np.sqrt(5)) * k
    sin_t = np.sqrt(1 - cos_t**2)
    axes = np.column_stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t])
    rel = xyz - np.asarray(centre, dtype=float)
    r = np.linalg.norm(rel, axis=1)
    cone = np.argmax(rel @ axes.T, axis=1)
    radii = np.empty(ndir)
    for c in range(ndir):
        mine = np.flatnonzero(cone == c)
        top = mine[dens[mine] >= np.quantile(dens[mine], 0.9)]
        radii[c] = np.average(r[top], weights=dens[top])
    return radii
