"""Spherical accretion onto a Schwarzschild hole (LP19's `grbondi`; Michel 1972, docs/theory.md).

``solution = michel``: the steady sonic-point flow of a polytrope (K = 1, sonic radius rc, 8M by
default), LP19's injection test: the region from the accretion radius out to rinject (18.1M)
starts on the exact solution, in shells of particles on geodesic spheres, and new shells are
injected at rinject on the exact solution forever (grsph.inject; the nboundary outermost shells
are held on it as a boundary).

``solution = geodesic``: a shell of gas between rin and rout on the pressureless, marginally
bound inflow (u^r = -sqrt(2M/r), rho = rho0 r^(-3/2)/sqrt(2M)), with the tiny adiabatic internal
energy u = en0 rho^(gamma - 1) of PHANTOM's set-up, so that every particle follows its radial
geodesic and the density stays on the steady profile. The particles start on a cubic lattice
in the shell, stretched radially so that their number density follows rho* = rho u^t.
Either Cartesian form of the a = 0 metric: ``schwarzschild`` (Boyer-Lindquist; accretion at
2.1M, outside the coordinate singularity) or ``kerrschild`` (regular at the horizon: the gas
crosses r = 2M and is accreted at r = M).
The exact solution is grsph.analytic.bondi.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grsph.setups import Scene

from grsph import core
from grsph.analytic import bondi
from grsph.inject import MichelInflow
from grsph.params import Key, ParamError, Schema, Values, solver_groups
from grsph.particles import ITYPE_GAS, Particles
from grsph.spheres import shell_mass, stretched_shell
from grsph.variants import ENERGY_VARIABLES, KERNELS

SUMMARY = (
    "spherical accretion onto a Schwarzschild hole: geodesic shell, or Michel flow with injection"
)

FIGURE = "radial"  #: what grsph-plot draws of its dumps (grsph.apps.plot.FIGURES)

SCHEMA: Schema = {
    "bondi": {
        "solution": Key(
            "geodesic",
            "flow: geodesic (pressureless shell) or michel (sonic-point flow, injected)",
            choices=("geodesic", "michel"),
        ),
        "metric": Key(
            "schwarzschild",
            "coordinates of the a = 0 hole: schwarzschild (Boyer-Lindquist) or kerrschild",
            choices=bondi.COORDINATES,
        ),
        "rin": Key(7.0, "inner radius of the shell (geodesic)", "M", lo=2.2),
        "rout": Key(8.0, "outer radius of the shell (geodesic)", "M", lo=2.3),
        "npart": Key(10000, "number of particles, about (geodesic)", "", lo=100, hi=100_000_000),
        "rc": Key(
            8.0,
            "sonic radius (michel): above (3 gamma - 2)/(2 (gamma - 1)) M, 2.25M for gamma 5/3",
            "M",
            lo=1.5,
            lo_open=True,
        ),
        "rinject": Key(18.1, "injection radius (michel)", "M", lo=3.0),
        "nfreq": Key(
            7, "shells are geodesic spheres of 10 nfreq^2 + 2 particles (michel)", "", lo=1, hi=1000
        ),
        "nboundary": Key(
            3,
            "boundary shells held on the exact solution outside rinject (michel)",
            "",
            lo=1,
            hi=10,
        ),
        "rho0": Key(
            1.0, "density normalisation: rho = rho0 r^(-3/2)/sqrt(2M)", "", lo=0.0, lo_open=True
        ),
        "en0": Key(
            1e-9, "internal energy normalisation: u = en0 rho^(gamma-1)", "", lo=0.0, lo_open=True
        ),
        "gamma": Key(5.0 / 3.0, "adiabatic index", "", lo=1.0, hi=3.0, lo_open=True),
        "ien_type": Key(
            "entropy",
            "evolved energy variable (energy: sum m e conserved, accreted gas included)",
            choices=tuple(ENERGY_VARIABLES),
        ),
        "accradius": Key(
            0.0, "accretion radius (0: 2.1M in schwarzschild, M in kerrschild)", "M", lo=0.0
        ),
    },
    "run": {
        "kernel": Key(
            "quintic",
            "SPH kernel (LP19 used the quintic)",
            choices=tuple(KERNELS),
        ),
        "tmax": Key(
            0.0,
            "end time (0: michel 360M as LP19; geodesic 2 free-fall times at rout, by when the "
            "shell has fallen in: the default one is gone by 24.6M)",
            "M",
            lo=0.0,
        ),
        "ndumps": Key(20, "number of dumps", "", lo=1, hi=100000),
    },
}

GROUP_DOCS = {"bondi": "the flow and its hole (M = 1)", "run": "solver choices and output"}
ACCRADIUS = {"schwarzschild": 2.1, "kerrschild": 1.0}


def freefall_time(r: float, m: float = 1.0) -> float:
    """t_ff = sqrt(3 pi/(32 M/r^3)), PHANTOM's grbondi unit of time."""
    return float(np.sqrt(3 * np.pi / (32 * m / r**3)))


def make(values: Values, directory: Path) -> Scene:
    """Particles, the header entries and the .in settings of the chosen flow."""
    b, run = values["bondi"], values["run"]
    coords = b["metric"]
    accradius = b["accradius"] or ACCRADIUS[coords]
    hfact = KERNELS[run["kernel"]].hfact
    core.set_metric(coords)
    core.set_eos(2, b["gamma"])
    if b["solution"] == "michel":
        p, header, hydro = _michel(b, coords, accradius, hfact)
        tmax = run["tmax"] or 360.0  # LP19's
    else:
        p, header, hydro = _geodesic_shell(b, coords, hfact)
        tmax = run["tmax"] or 2 * freefall_time(b["rout"])
    header.update(
        {
            "ndim": 3,
            "periodic": np.zeros(3, dtype=np.int32),
            "ien_type": b["ien_type"],
            "gamma": b["gamma"],
            "ieos": 2,
            "hfact": hfact,
            "mbh_msun": 1.0,
            "bondi_solution": b["solution"],
        }
    )
    run_values = {
        "run": {"tmax": tmax, "dtmax": tmax / run["ndumps"]},
        "metric": {"metric": coords, "mass1": 1.0, "spin": 0.0},
        "eos": {"ieos": 2, "gamma": b["gamma"]},
        **solver_groups(run["kernel"], hfact, b["ien_type"], **hydro),
        "accretion": {"accradius1": accradius},
    }
    return Scene(p, header, run_values)


def _michel(b: Values, coords: str, accradius: float, hfact: float) -> tuple[Particles, dict, dict]:
    """The Michel flow from the accretion radius out to rinject, and its boundary shells."""
    rmin = bondi.min_sonic_radius(b["gamma"])
    if not b["rc"] > rmin * (1 + 1e-12):
        raise ParamError(
            f"&bondi rc = {b['rc']}: a transonic flow with gamma = {b['gamma']:g} needs "
            f"rc > (3 gamma - 2)/(2 (gamma - 1)) M = {rmin:g}M"
        )
    if not b["rinject"] > b["rc"]:
        raise ParamError(
            f"&bondi rinject = {b['rinject']}: inject outside the sonic radius rc = {b['rc']}"
        )
    inflow = MichelInflow(
        rinj=b["rinject"], rc=b["rc"], gamma=b["gamma"], nfreq=b["nfreq"], nboundary=b["nboundary"],
        coords=coords, rmin=accradius, hfact=hfact, ien_type=b["ien_type"],
    )  # fmt: skip
    p = inflow.initial()
    header = {
        **inflow.header_entries(),
        "xmin": np.full(3, -b["rinject"]),
        "xmax": np.full(3, b["rinject"]),
    }
    # no dissipation: the flow is smooth and transonic, without shocks; the viscosity (no switch
    # yet) brakes its steady convergence: at nfreq = 10, t = 30, L1(rho) over 3-15M was 11 % with
    # alpha = 1, alphau = 0.1 and 6 % without, and the accretion rate 22 % low against 1 %
    return p, header, {"alpha": 0.0, "alphau": 0.0}


def _geodesic_shell(b: Values, coords: str, hfact: float) -> tuple[Particles, dict, dict]:
    """The pressureless shell between rin and rout on the geodesic inflow."""
    rin, rout = b["rin"], b["rout"]
    if not rout > rin:
        raise ParamError(f"&bondi rout = {rout}: must exceed rin = {rin}")

    def rhostar(r):
        return bondi.geodesic(r, coords=coords).rhostar

    x = stretched_shell(rin, rout, rhostar, b["npart"])
    r = np.linalg.norm(x, axis=1)
    n = len(x)
    mass = shell_mass(rin, rout, rhostar)
    flow = bondi.geodesic(r, coords=coords, rho0=b["rho0"], en0=b["en0"], gamma=b["gamma"])
    mass *= b["rho0"]
    p = Particles.zeros(n, mass=mass / n)
    p.add_fluid()
    p.xyz[:] = x
    p.vxyz[:] = (flow.drdt / r)[:, None] * x
    f = p.fluid
    f["dens"][:] = flow.rho
    f["u"][:] = flow.u
    f["pr"][:] = (b["gamma"] - 1) * flow.rho * flow.u
    f["w"][:] = 1 + b["gamma"] * flow.u
    p.h[:] = hfact * (mass / n / flow.rhostar) ** (1 / 3)
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], b["ien_type"], f["rhostar"], p.pxyz, f["en"])
    header = {
        "xmin": np.full(3, -rout),
        "xmax": np.full(3, rout),
        "bondi_rho0": b["rho0"],
        "bondi_en0": b["en0"],
        "bondi_rin": rin,
        "bondi_rout": rout,
    }
    # no dissipation: the flow has no shocks, and the viscosity (no switch yet) would act on
    # its steady convergence and brake the gas (e off by 10-20 % by r = 2.2M at 3000 particles)
    return p, header, {"alpha": 0.0, "alphau": 0.0}


def exact_solution(header: dict, r: np.ndarray, t: float) -> bondi.Flow:
    """The steady flow of the scene at radii r (a geodesic shell occupies a moving range of r)."""
    if header["bondi_solution"] == "michel":
        k = bondi.michel_constants(header["bondi_rc"], header["gamma"])
        return bondi.michel(r, k, header["metric"])
    return bondi.geodesic(
        r,
        coords=header["metric"],
        rho0=header["bondi_rho0"],
        en0=header["bondi_en0"],
        gamma=header["gamma"],
    )


def l1_errors(d, rmin: float = 3.0, rmax: float = 15.0) -> dict[str, float]:
    """Mean relative errors of rho, v_r and u of the live gas between rmin and rmax against the
    scene's exact solution (each particle counts once: the L1 norm per particle)."""
    p = d.particles
    gas = p.alive & (p.itype == ITYPE_GAS)
    x = p.xyz[gas]
    r = np.linalg.norm(x, axis=1)
    inside = (r > rmin) & (r < rmax)
    vr = np.einsum("ni,ni->n", p.vxyz[gas], x)[inside] / r[inside]
    exact = exact_solution(d.header, r[inside], d.time)
    return {
        "rho": float(np.mean(np.abs(p.fluid["dens"][gas][inside] / exact.rho - 1))),
        "v": float(np.mean(np.abs(vr / exact.drdt - 1))),
        "u": float(np.mean(np.abs(p.fluid["u"][gas][inside] / exact.u - 1))),
    }
