"""Special-relativistic shock tube (Marti & Mueller 2003 problems, Sod, any left/right states),
in 1D or as a 2D/3D slab periodic across the tube.

Particles of equal mass: nx spacings of the left state in [xleft, x0], the right state's
spacing set by its density (rho* = Gamma rho), so the mass per particle is the same everywhere.
In a slab both states sit on cubic lattices of nearly isotropic spacing; the width across the
tube is nyz right-state spacings, rounded to a whole number of left-state spacings (the right
lattice is stretched across by at most half a spacing and its x spacing set to keep the mass). Beyond each end, fixed particles of the same state (PHANTOM's boundary type 3) form
walls as deep as the kernel's reach. Presets (Marti & Mueller 2003, Living Rev. Relativ. 6, 7, Sec. 6.2):
- ``mm1``: rho, P = (10, 40/3) | (1, 1e-6), gamma 5/3 (mildly relativistic; LP19's first tube)
- ``mm2``: (1, 1000) | (1, 0.01), gamma 5/3 (blast wave, Lorentz factor 3.59 in the shell)
- ``sod_nr``: (1, 1e-4) | (0.125, 1e-5), gamma 1.4: Sod's problem with c_s ~ 1e-2, the
  Newtonian limit (compare with the classical solution at t sqrt(1e-4))
- ``custom``: the rhol, pl, vxl / rhor, pr, vxr keys.
The exact solution is ``exact_solution(header, x, t)`` (grsph.analytic.riemann).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grsph.setups import Scene

from grsph import core
from grsph.analytic.riemann import State, solve_newtonian, solve_sr
from grsph.params import Key, ParamError, Schema, Values, solver_groups
from grsph.particles import ITYPE_BOUNDARY, Particles
from grsph.variants import ENERGY_VARIABLES, KERNELS

SUMMARY = "relativistic shock tube in 1D: Marti & Mueller problems 1 and 2, a Newtonian-limit Sod, or any states"

PRESETS = {
    "mm1": dict(
        rhol=10.0, pl=40.0 / 3.0, vxl=0.0, rhor=1.0, pr=1e-6, vxr=0.0, gamma=5.0 / 3.0, tmax=0.4
    ),
    "mm2": dict(
        rhol=1.0, pl=1000.0, vxl=0.0, rhor=1.0, pr=0.01, vxr=0.0, gamma=5.0 / 3.0, tmax=0.4
    ),
    "sod_nr": dict(rhol=1.0, pl=1e-4, vxl=0.0, rhor=0.125, pr=1e-5, vxr=0.0, gamma=1.4, tmax=20.0),
}

FIGURE = "profile"  #: what grsph-plot draws of its dumps (grsph.apps.plot.FIGURES)

SCHEMA: Schema = {
    "shocktube": {
        "preset": Key(
            "mm1",
            "left/right states: mm1, mm2, sod_nr, or custom (the keys below)",
            choices=("mm1", "mm2", "sod_nr", "custom"),
        ),
        "rhol": Key(10.0, "left rest-mass density (custom)", "", lo=0.0, lo_open=True),
        "pl": Key(40.0 / 3.0, "left pressure (custom)", "", lo=0.0, lo_open=True),
        "vxl": Key(0.0, "left velocity (custom)", "c", lo=-0.999999, hi=0.999999),
        "rhor": Key(1.0, "right rest-mass density (custom)", "", lo=0.0, lo_open=True),
        "pr": Key(1e-6, "right pressure (custom)", "", lo=0.0, lo_open=True),
        "vxr": Key(0.0, "right velocity (custom)", "c", lo=-0.999999, hi=0.999999),
        "gamma": Key(5.0 / 3.0, "adiabatic index (custom)", "", lo=1.0, hi=3.0, lo_open=True),
        "xleft": Key(-0.5, "left end of the tube", ""),
        "xright": Key(0.5, "right end of the tube", ""),
        "x0": Key(0.0, "initial discontinuity", ""),
        "nx": Key(400, "particles of the left state between xleft and x0", "", lo=4, hi=10_000_000),
        "ndim": Key(
            1, "dimensions: 1, or 2/3 for a slab periodic across the tube", "", choices=(1, 2, 3)
        ),
        "nyz": Key(
            6,
            "slab width across the tube, in particle spacings of the right state (ndim > 1)",
            "",
            lo=1,
            hi=10000,
        ),
    },
    "run": {
        "kernel": Key(
            "quintic",
            "SPH kernel (LP19 used the quintic)",
            choices=tuple(KERNELS),
        ),
        "ien_type": Key("entropy", "evolved energy variable", choices=tuple(ENERGY_VARIABLES)),
        "tmax": Key(0.0, "end time (0: the preset's, 0.4 for mm1 and mm2)", "", lo=0.0),
        "ndumps": Key(10, "number of dumps", "", lo=1, hi=100000),
    },
}

GROUP_DOCS = {"shocktube": "the two states and the tube", "run": "solver choices and output"}


def states(values: Values) -> tuple[State, State, float]:
    """Left and right states and gamma from the resolved .setup values."""
    st = values["shocktube"]
    src = PRESETS.get(st["preset"], st)
    return (
        State(src["rhol"], src["vxl"], src["pl"]),
        State(src["rhor"], src["vxr"], src["pr"]),
        src["gamma"],
    )


def _lattice(a: float, b: float, dx: float, nwall: int, right: bool) -> np.ndarray:
    """Positions at spacing dx filling [a, b], plus nwall wall layers beyond the outer end."""
    n = round((b - a) / dx)
    k = np.arange(0, n + nwall) if right else np.arange(-nwall, n)
    return a + (k + 0.5) * dx


def _slab(x: np.ndarray, dy: float, width: float, ndim: int) -> np.ndarray:
    """Positions (n, 3): the x values repeated on a lattice of spacing dy across a slab of that width."""
    if ndim == 1:
        return np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    ny = round(width / dy)
    ys = (np.arange(ny) + 0.5) * dy
    cross = np.array(np.meshgrid(ys, ys if ndim == 3 else [0.0], indexing="ij")).reshape(2, -1).T
    out = np.zeros((len(x) * len(cross), 3))
    out[:, 0] = np.repeat(x, len(cross))
    out[:, 1:] = np.tile(cross, (len(x), 1))
    return out


def _lorentz(v: float) -> float:
    return 1.0 / np.sqrt(1.0 - v * v)


def make(values: Values, directory: Path) -> Scene:
    """Particles of the shock tube, the header entries and the .in settings."""
    st, run = values["shocktube"], values["run"]
    left, right, gamma = states(values)
    if not st["xleft"] < st["x0"] < st["xright"]:
        raise ParamError(
            f"&shocktube: need xleft < x0 < xright, got {st['xleft']}, {st['x0']}, {st['xright']}"
        )
    kernel, ien = run["kernel"], run["ien_type"]
    ndim = st["ndim"]
    hfact = KERNELS[kernel].hfact
    dxl = (st["x0"] - st["xleft"]) / st["nx"]
    dens_l, dens_r = left.rho * _lorentz(left.v), right.rho * _lorentz(right.v)  # rho* at t = 0
    if ndim == 1:
        width, dyl, dyr = 1.0, 1.0, 1.0
    else:
        dxr_iso = dxl * (dens_l / dens_r) ** (1.0 / ndim)
        nyl = max(1, round(st["nyz"] * dxr_iso / dxl))
        width = nyl * dxl
        dyl, dyr = dxl, width / st["nyz"]
    mass = dens_l * dxl * dyl ** (ndim - 1)  # rho* dV, equal for every particle
    dxr = mass / (dens_r * dyr ** (ndim - 1))
    nwall = int(np.ceil(KERNELS[kernel].radkern * hfact)) + 2
    xl = _lattice(st["xleft"], st["x0"], dxl, nwall, right=False)
    xr = _lattice(st["x0"], st["xright"], dxr, nwall, right=True)
    x = np.concatenate([_slab(xl, dyl, width, ndim), _slab(xr, dyr, width, ndim)])
    p = Particles.zeros(len(x), mass=mass)
    p.add_fluid()
    p.xyz[:] = x
    is_left = x[:, 0] < st["x0"]
    p.itype[(x[:, 0] < st["xleft"]) | (x[:, 0] > st["xright"])] = ITYPE_BOUNDARY
    p.massoftype[ITYPE_BOUNDARY - 1] = mass
    f = p.fluid
    f["dens"][:] = np.where(is_left, left.rho, right.rho)
    f["pr"][:] = np.where(is_left, left.p, right.p)
    f["u"][:] = f["pr"] / ((gamma - 1) * f["dens"])
    f["w"][:] = 1 + gamma / (gamma - 1) * f["pr"] / f["dens"]
    p.vxyz[:, 0] = np.where(is_left, left.v, right.v)
    p.h[:] = hfact * np.where(
        is_left, (dxl * dyl ** (ndim - 1)) ** (1 / ndim), (dxr * dyr ** (ndim - 1)) ** (1 / ndim)
    )
    core.set_metric("minkowski")
    core.set_eos(2, gamma)
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], ien, f["rhostar"], p.pxyz, f["en"])
    tmax = run["tmax"] or PRESETS.get(st["preset"], {"tmax": 0.4})["tmax"]
    header = {
        "ndim": ndim,
        "periodic": np.array([0, int(ndim > 1), int(ndim > 2)], dtype=np.int32),
        "xmin": np.array([st["xleft"], 0.0, 0.0]),
        "xmax": np.array([st["xright"], width, width]),
        "ien_type": ien,
        "gamma": gamma,
        "ieos": 2,
        "hfact": hfact,
        "x0": st["x0"],
        "mbh_msun": 1.0,
        **{f"{k}_left": getattr(left, k) for k in ("rho", "v", "p")},
        **{f"{k}_right": getattr(right, k) for k in ("rho", "v", "p")},
    }
    run_values = {
        "run": {"tmax": tmax, "dtmax": tmax / run["ndumps"]},
        "metric": {"metric": "minkowski", "mass1": 1.0, "spin": 0.0},
        "eos": {"ieos": 2, "gamma": gamma},
        **solver_groups(kernel, hfact, ien),
        "accretion": {"accradius1": 0.0},
    }
    return Scene(p, header, run_values)


def exact_solution(header: dict, x: np.ndarray, t: float) -> dict[str, np.ndarray]:
    """rho, v, p, u of the exact Riemann solution at x and t (SR; the Newtonian one for sod_nr)."""
    left = State(header["rho_left"], header["v_left"], header["p_left"])
    right = State(header["rho_right"], header["v_right"], header["p_right"])
    sol = solve_sr(left, right, header["gamma"])
    return (
        sol.sample(x, t, header["x0"])
        if t > 0
        else {
            "rho": np.where(x < header["x0"], left.rho, right.rho),
            "v": np.where(x < header["x0"], left.v, right.v),
            "p": np.where(x < header["x0"], left.p, right.p),
        }
    )


def newtonian_solution(header: dict, x: np.ndarray, t: float) -> dict[str, np.ndarray]:
    """The classical (Newtonian) Riemann solution of the same states (for the sod_nr limit)."""
    left = State(header["rho_left"], header["v_left"], header["p_left"])
    right = State(header["rho_right"], header["v_right"], header["p_right"])
    return solve_newtonian(left, right, header["gamma"]).sample(x, t, header["x0"])


def l1_errors(dump, window: float = 0.4) -> dict[str, float]:
    """L1 errors of rho, v_x and P against the exact solution over -window < x - x0 < window (fluid
    particles only), each particle weighted by its volume m/rho*."""
    x = dump.xyz[:, 0]
    m = (np.abs(x - dump.header["x0"]) < window) & (dump.itype != ITYPE_BOUNDARY)
    f = dump.particles.fluid
    vol = dump.mass[m] / f["rhostar"][m]
    exact = exact_solution(dump.header, x[m], dump.time)
    got = {"rho": f["dens"][m], "v": dump.vxyz[m, 0], "p": f["pr"][m]}
    return {k: float(np.sum(np.abs(got[k] - exact[k]) * vol) / np.sum(vol)) for k in got}
