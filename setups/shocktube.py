"""Special-relativistic shock tube (Marti & Mueller 2003 problems, Sod, any left/right states),
in 1D or as a 2D/3D slab periodic across the tube.

Particles of equal mass: nx spacings of the left state in [xleft, x0], the right state's
spacing set by its density (rho* = Gamma rho), so the mass per particle is the same everywhere.
In a slab both states sit on lattices of nearly isotropic spacing, close-packed by default (fcc
layers with rows along x, as PHANTOM's srshock) or cubic; the cross section is about nyz
right-state spacings wide, filled by the left lattice at its ideal spacings, and the right
lattice is stretched across to the same section (its x spacing set to keep the mass). The cubic
lattice fails in 3D: each lattice plane is a sheet whose in-plane neighbours fall inside the
kernel's inflection point once a rarefaction stretches it along x (MM1: 3.8-fold), and the
sheets buckle into clumps (MM1's plateau 38 % too dense at nx = 50); the close-packed rows, each
offset by half a spacing along x from the next, do not. Beyond each end, fixed particles of
the same state (PHANTOM's boundary type 3) form walls as deep as the kernel's reach. Presets
(Marti & Mueller 2003, Living Rev. Relativ. 6, 7, Sec. 6.2):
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
from grsph.lattice import close_packed, cubic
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

#: the least hfact of a 2D or 3D slab (measured in 3D). With the quintic kernel at its usual 1.0
#: (and 1.1), the close-packed lattice compressed behind MM1's shock goes unstable and throws
#: particles sideways:
#: rms transverse speed 0.0087 at nx = 100, nyz = 6 to t = 0.2 (0.0082 at 1.1), against 0.0017 at
#: 1.2 and 0.0003 at 1.3 (0.0003 at 1.2 with nyz = 12; PHANTOM's srshock at 1.0: 0.0041), with
#: L1(rho) 0.116 / 0.114 / 0.109 / 0.111; the price is 1.7 times the neighbours (wall 24 s / 32 s).
SLAB_HFACT = 1.2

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
        "lattice": Key(
            "closepacked",
            "slab lattice (ndim > 1): closepacked (fcc layers, as PHANTOM's srshock), or cubic",
            choices=("closepacked", "cubic"),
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
        "hfact": Key(
            0.0,
            "h = hfact (m/rho*)^(1/d); 0: the kernel's own in 1D and at least SLAB_HFACT = 1.2 in a "
            "slab (the quintic's 1.0 lets the shocked lattice of a 3D slab go unstable)",
            "",
            lo=0.0,
            hi=3.0,
        ),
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


def _cross_section(
    dx: float, lattice: str, ndim: int, sides: tuple[float, float], stretch: bool
) -> tuple[tuple[int, int], tuple[float, float]]:
    """Rows along y and layers along z, (ny, nz) and (dy, dz), of a lattice of spacing dx along x
    across a slab with these sides: at the lattice's ideal spacings, as many as fill about the
    sides (stretch False), or stretched to fill them exactly (stretch True). A close-packed
    lattice keeps an even number of rows and a multiple of three layers, so that it is periodic."""
    if ndim == 1:
        return (1, 1), (1.0, 1.0)
    close = lattice == "closepacked"
    ideal = (dx * np.sqrt(0.75), dx * np.sqrt(6.0) / 3) if close else (dx, dx)
    multiple = (2, 3) if close else (1, 1)
    counts = [
        m * max(1, round(side / (m * d))) for side, d, m in zip(sides, ideal, multiple, strict=True)
    ]
    spacings = [side / c for side, c in zip(sides, counts, strict=True)] if stretch else list(ideal)
    if ndim == 2:  # one layer
        counts[1], spacings[1] = 1, 1.0
    return (counts[0], counts[1]), (spacings[0], spacings[1])


def _positions(
    lattice: str, ndim: int, start: float, n: int, nwall: int, right: bool, dx: float, cross
) -> np.ndarray:
    """Points (n, 3) of one state: n planes of spacing dx from ``start`` (rightwards), plus nwall
    wall planes beyond its outer end, each plane the cross section (counts, spacings) across."""
    (ny, nz), (dy, dz) = cross
    build = close_packed if lattice == "closepacked" else cubic
    i0 = 0 if right else -nwall
    x = build(n + nwall, ny, nz, (dx, dy, dz), i0)
    x[:, 0] += start
    x[:, ndim:] = 0.0
    return x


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
    hfact = run["hfact"] or (
        max(KERNELS[kernel].hfact, SLAB_HFACT) if ndim > 1 else KERNELS[kernel].hfact
    )
    lattice = st["lattice"] if ndim > 1 else "cubic"
    dxl = (st["x0"] - st["xleft"]) / st["nx"]
    dens_l, dens_r = left.rho * _lorentz(left.v), right.rho * _lorentz(right.v)  # rho* at t = 0
    width = st["nyz"] * dxl * (dens_l / dens_r) ** (1.0 / ndim)  # nyz right-state spacings
    cross_l = _cross_section(dxl, lattice, ndim, (width, width), stretch=False)
    sides = (cross_l[0][0] * cross_l[1][0], cross_l[0][1] * cross_l[1][1])
    cross_r = _cross_section(width / st["nyz"], lattice, ndim, sides, stretch=True)
    area_l, area_r = (np.prod(c[1][: ndim - 1]) for c in (cross_l, cross_r))
    mass = dens_l * dxl * area_l  # rho* dV, equal for every particle
    dxr = mass / (dens_r * area_r)
    nwall = int(np.ceil(KERNELS[kernel].radkern * hfact)) + 2
    nxr = round((st["xright"] - st["x0"]) / dxr)
    x = np.concatenate(
        [
            _positions(lattice, ndim, st["xleft"], st["nx"], nwall, False, dxl, cross_l),
            _positions(lattice, ndim, st["x0"], nxr, nwall, True, dxr, cross_r),
        ]
    )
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
    p.h[:] = hfact * np.where(is_left, dxl * area_l, dxr * area_r) ** (1 / ndim)
    core.set_metric("minkowski")
    core.set_eos(2, gamma)
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], ien, f["rhostar"], p.pxyz, f["en"])
    tmax = run["tmax"] or PRESETS.get(st["preset"], {"tmax": 0.4})["tmax"]
    header = {
        "ndim": ndim,
        "periodic": np.array([0, int(ndim > 1), int(ndim > 2)], dtype=np.int32),
        "xmin": np.array([st["xleft"], 0.0, 0.0]),
        "xmax": np.array([st["xright"], *sides]),
        "ien_type": ien,
        "gamma": gamma,
        "ieos": 2,
        "hfact": hfact,
        "mbh_msun": 1.0,
        **riemann_header(left, right, st["x0"]),
    }
    run_values = {
        "run": {"tmax": tmax, "dtmax": tmax / run["ndumps"]},
        "metric": {"metric": "minkowski", "mass1": 1.0, "spin": 0.0},
        "eos": {"ieos": 2, "gamma": gamma},
        **solver_groups(kernel, hfact, ien),
        "accretion": {"accradius1": 0.0},
    }
    return Scene(p, header, run_values)


def riemann_header(left: State, right: State, x0: float) -> dict[str, float]:
    """The header entries exact_solution reads besides gamma: the two states and the
    discontinuity's position."""
    return {
        "x0": x0,
        **{f"{k}_left": getattr(left, k) for k in ("rho", "v", "p")},
        **{f"{k}_right": getattr(right, k) for k in ("rho", "v", "p")},
    }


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
