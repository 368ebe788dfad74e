"""A small-amplitude relativistic sound wave in a periodic 1D box, for convergence studies.

Background rho0, P0 at rest; the right-moving linear wave rho = rho0 (1 + A sin k(x - c_s t)),
P = P0 (rho/rho0)^gamma (isentropic), v = c_s A sin k(x - c_s t), with the relativistic sound
speed c_s^2 = gamma P0/(rho0 w0) (linearised SR continuity gives v = c_s drho/rho0, as in
Newtonian hydrodynamics). Equal-mass particles are placed at the quantiles of rho(x) so that
the summed density follows the wave. Dissipation is off by default (alpha = alphau = 0), as the
test is of the inviscid scheme; the exact solution is ``exact_solution(header, x, t)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grsph.setups import Scene
from scipy.optimize import brentq

from grsph import core
from grsph.params import Key, Schema, Values, solver_groups
from grsph.particles import Particles
from grsph.variants import ENERGY_VARIABLES, KERNELS

SUMMARY = "small-amplitude relativistic sound wave in a periodic 1D box (convergence, conservation)"

FIGURE = "profile"  #: what grsph-plot draws of its dumps (grsph.apps.plot.FIGURES)

SCHEMA: Schema = {
    "wave": {
        "rho0": Key(1.0, "background rest-mass density", "", lo=0.0, lo_open=True),
        "p0": Key(1.0, "background pressure (P0 = rho0: c_s = 0.69)", "", lo=0.0, lo_open=True),
        "amplitude": Key(1e-4, "relative density amplitude A", "", lo=0.0, hi=0.5),
        "gamma": Key(5.0 / 3.0, "adiabatic index", "", lo=1.0, hi=3.0, lo_open=True),
        "nx": Key(64, "particles in the box [0, 1)", "", lo=8, hi=10_000_000),
    },
    "run": {
        "kernel": Key("quintic", "SPH kernel", choices=tuple(KERNELS)),
        "ien_type": Key("entropy", "evolved energy variable", choices=tuple(ENERGY_VARIABLES)),
        "alpha": Key(0.0, "artificial viscosity in the .in file", "", lo=0.0, hi=10.0),
        "alphau": Key(0.0, "artificial conductivity in the .in file", "", lo=0.0, hi=10.0),
        "nperiods": Key(1.0, "run length in wave periods 1/c_s", "", lo=0.0, lo_open=True),
        "ndumps": Key(10, "number of dumps", "", lo=1, hi=100000),
    },
}

GROUP_DOCS = {"wave": "the background and the wave", "run": "solver choices and output"}


def sound_speed(rho0: float, p0: float, gamma: float) -> float:
    """Relativistic sound speed of the background."""
    w0 = 1 + gamma / (gamma - 1) * p0 / rho0
    return float(np.sqrt(gamma * p0 / (rho0 * w0)))


def exact_solution(header: dict, x: np.ndarray, t: float) -> dict[str, np.ndarray]:
    """rho, v, p, u of the linear wave at x and t."""
    rho0, p0, amp, gamma = header["rho0"], header["p0"], header["amplitude"], header["gamma"]
    cs = sound_speed(rho0, p0, gamma)
    phase = np.sin(2 * np.pi * (np.asarray(x) - cs * t))
    rho = rho0 * (1 + amp * phase)
    p = p0 * (rho / rho0) ** gamma
    return {"rho": rho, "v": cs * amp * phase, "p": p, "u": p / ((gamma - 1) * rho)}


def make(values: Values, directory: Path) -> Scene:
    """Particles of the sound wave, the header entries and the .in settings."""
    wv, run = values["wave"], values["run"]
    nx, amp, k = wv["nx"], wv["amplitude"], 2 * np.pi
    # equal masses at the quantiles of rho: x + A/k (1 - cos kx) = (i + 1/2)/nx
    x = np.array(
        [
            brentq(
                lambda s, q=(i + 0.5) / nx: s + amp / k * (1 - np.cos(k * s)) - q,
                0.0,
                1.0,
                xtol=1e-15,
            )
            for i in range(nx)
        ]
    )
    header = {"rho0": wv["rho0"], "p0": wv["p0"], "amplitude": amp, "gamma": wv["gamma"]}
    p = Particles.zeros(nx, mass=wv["rho0"] / nx)
    p.add_fluid()
    p.xyz[:, 0] = x
    prof = exact_solution(header, x, 0.0)
    f = p.fluid
    f["dens"][:], f["pr"][:], f["u"][:] = prof["rho"], prof["p"], prof["u"]
    f["w"][:] = 1 + wv["gamma"] / (wv["gamma"] - 1) * f["pr"] / f["dens"]
    p.vxyz[:, 0] = prof["v"]
    hfact = KERNELS[run["kernel"]].hfact
    p.h[:] = hfact / nx
    core.set_metric("minkowski")
    core.set_eos(2, wv["gamma"])
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], run["ien_type"], f["rhostar"], p.pxyz, f["en"])
    tmax = run["nperiods"] / sound_speed(wv["rho0"], wv["p0"], wv["gamma"])
    header.update(
        {
            "ndim": 1,
            "periodic": np.array([1, 0, 0], dtype=np.int32),
            "xmin": np.zeros(3),
            "xmax": np.ones(3),
            "ien_type": run["ien_type"],
            "ieos": 2,
            "hfact": hfact,
            "mbh_msun": 1.0,
        }
    )
    run_values = {
        "run": {"tmax": tmax, "dtmax": tmax / run["ndumps"]},
        "metric": {"metric": "minkowski", "mass1": 1.0, "spin": 0.0},
        "eos": {"ieos": 2, "gamma": wv["gamma"]},
        **solver_groups(
            run["kernel"], hfact, run["ien_type"], alpha=run["alpha"], alphau=run["alphau"]
        ),
        "accretion": {"accradius1": 0.0},
    }
    return Scene(p, header, run_values)
