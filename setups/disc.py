"""A thin accretion disc around a Kerr hole, tilted to its equator (PHANTOM's `grdisc` set-up:
M_BH = 1e6 M_sun, M_disc = 10 M_sun, r_in = 4, r_out = 160, a = 0.9, H/R = 0.05 at r_in).

Surface density Sigma = Sigma_0 (R/R_ref)^-p (1 - sqrt(R_in/R)) (the last factor with ``smooth``,
a zero-torque inner edge; Pringle 1981), isothermal sound speed c_s = c_s,ref (R/R_ref)^-q with
H/R = honr at R_ref (H = c_s/Omega_K), and a Gaussian vertical profile rho = Sigma/(sqrt(2 pi) H)
exp(-z^2/2H^2); u = c_s^2/(gamma - 1), so that P = rho c_s^2 and H is the profile's hydrostatic
scale height. Equal-mass particles are stratified in mass along R (the inverse of the cumulative
mass at (i + 1/2)/N), with the azimuth and the height from Roberts' 2D additive recurrence (a
quasi-random sequence: the disc starts smooth, without the Poisson noise of random placement).
Each particle turns about the disc's axis at Omega^2 = Omega_phi(r)^2 + (1/(rho R)) dP/dR (the
prograde circular-orbit frequency of Kerr, Omega_phi = 1/(r^(3/2) + a), with the pressure
gradient of the midplane profile), r its Boyer-Lindquist radius; its position and velocity are
set in Boyer-Lindquist (r, theta, phi) and mapped to the metric's Cartesian coordinates exactly
(grsph.analytic.coordinates). The disc's axis is the hole's spin axis tilted by ``tilt`` about x.

The rings' tilt and twist (``ring_axes``): the direction of sum m n x dn/dt over the particles of
each shell of Boyer-Lindquist radius, n the unit vector of the particle's BL angles; a test
particle's circular orbit at r precesses about the spin axis at the nodal rate
Omega_nod = Omega_phi - Omega_theta (Lense-Thirring's 2a/r^3 far out; exact_nodal_rate).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grsph.setups import Scene
from scipy.special import erfinv

from grsph import core
from grsph.analytic import coordinates, kerr
from grsph.lattice import roberts_2d
from grsph.params import Key, ParamError, Schema, Values, solver_groups
from grsph.particles import Particles
from grsph.variants import KERNELS, VISCOSITIES

SUMMARY = "thin disc around a spinning hole, tilted to its equator (PHANTOM's grdisc), for Lense-Thirring precession"

FIGURE = "disc"  #: what grsph-plot draws of its dumps (grsph.apps.plot.FIGURES)

SCHEMA: Schema = {
    "disc": {
        "metric": Key("kerr", "Cartesian form of the Kerr metric: kerr (Boyer-Lindquist) or kerrschild",
                      choices=("kerr", "kerrschild")),
        "spin": Key(0.9, "dimensionless spin a/M of the hole", "", lo=-1.0, hi=1.0),
        "mbh_msun": Key(1.0e6, "mass of the hole (sets the cgs units)", "M_sun", lo=0.0, lo_open=True),
        "mdisc_msun": Key(10.0, "mass of the disc", "M_sun", lo=0.0, lo_open=True),
        "rin": Key(4.0, "inner radius of the disc", "M", lo=0.0, lo_open=True),
        "rout": Key(160.0, "outer radius of the disc", "M", lo=0.0, lo_open=True),
        "rref": Key(4.0, "reference radius of the power laws (where H/R = honr)", "M", lo=0.0, lo_open=True),
        "p_index": Key(1.5, "surface density Sigma ~ R^-p", "", lo=-2.0, hi=4.0),
        "q_index": Key(0.75, "sound speed c_s ~ R^-q", "", lo=0.0, hi=2.0),
        "honr": Key(0.05, "aspect ratio H/R at rref", "", lo=1e-4, hi=0.5),
        "smooth": Key(True, "Sigma times (1 - sqrt(rin/R)): a zero-torque inner edge"),
        "tilt": Key(3.0, "inclination of the disc to the hole's equator (about x)", "deg", lo=0.0, hi=180.0),
        "gamma": Key(5.0 / 3.0, "adiabatic index", "", lo=1.0, hi=3.0, lo_open=True),
        "npart": Key(100000, "number of particles", "", lo=100, hi=100_000_000),
    },
    "run": {
        "kernel": Key("cubic", "SPH kernel (PHANTOM's default, as its grdisc)", choices=tuple(KERNELS)),
        "alpha": Key(0.368205218, "artificial viscosity (grdisc's: a Shakura-Sunyaev alpha of about 0.1 at "
                     "its resolution)", "", lo=0.0, hi=10.0),
        "viscosity": Key("standard", "velocity jump the viscosity sees", choices=tuple(VISCOSITIES)),
        "alphau": Key(0.0, "artificial conductivity (0, as grdisc)", "", lo=0.0, hi=10.0),
        "accradius": Key(4.0, "accretion radius (grdisc: 4M)", "M", lo=0.0),
        "tmax": Key(2000.0, "end time", "M", lo=0.0, lo_open=True),
        "ndumps": Key(20, "number of dumps", "", lo=1, hi=100000),
        "ind_timesteps": Key(True, "individual timesteps (grdisc's; the inner edge sets the global step)"),
    },
}  # fmt: skip

GROUP_DOCS = {"disc": "the disc and its hole (M = 1)", "run": "solver choices and output"}


def surface_density(R: np.ndarray, d: dict) -> np.ndarray:
    """Sigma(R) up to its normalisation (zero outside [rin, rout])."""
    R = np.asarray(R, dtype=float)
    sigma = (R / d["rref"]) ** (-d["p_index"])
    if d["smooth"]:
        sigma = sigma * (1 - np.sqrt(d["rin"] / np.maximum(R, d["rin"])))
    return np.where((R >= d["rin"]) & (R <= d["rout"]), sigma, 0.0)


def sound_speed(R: np.ndarray, d: dict) -> np.ndarray:
    """Isothermal sound speed c_s(R) with H/R = honr at rref (H = c_s/Omega_K, Omega_K = R^-3/2)."""
    return (
        d["honr"] * d["rref"] ** -0.5 * (np.asarray(R, dtype=float) / d["rref"]) ** (-d["q_index"])
    )


def exact_nodal_rate(r: np.ndarray, spin: float) -> np.ndarray:
    """Nodal precession rate Omega_phi - Omega_theta of a prograde circular orbit at BL radius r."""
    return kerr.omega_phi(r, spin) - kerr.omega_theta(r, spin)


def _tilted(tilt_deg: float) -> np.ndarray:
    """Rotation by tilt about the x axis (the disc frame to the hole's)."""
    i = np.radians(tilt_deg)
    return np.array([[1, 0, 0], [0, np.cos(i), -np.sin(i)], [0, np.sin(i), np.cos(i)]])


def make(values: Values, directory: Path) -> Scene:
    """Particles of the disc, the header entries and the .in settings."""
    d, run = values["disc"], values["run"]
    if not d["rout"] > d["rin"]:
        raise ParamError(f"&disc rout = {d['rout']}: must exceed rin = {d['rin']}")
    if d["rin"] <= kerr.horizon(d["spin"]) * 1.05:
        raise ParamError(
            f"&disc rin = {d['rin']}: must lie outside the horizon ({kerr.horizon(d['spin']):.3g}M)"
        )
    n = d["npart"]
    mdisc = d["mdisc_msun"] / d["mbh_msun"]  # code units: M_BH = 1
    # radii: the inverse cumulative mass at the midpoints of n equal-mass intervals
    grid = np.geomspace(d["rin"], d["rout"], 20001)
    dm = 2 * np.pi * grid * surface_density(grid, d)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (dm[1:] + dm[:-1]) * np.diff(grid))])
    sigma0 = mdisc / cum[-1]
    R = np.interp((np.arange(n) + 0.5) / n * cum[-1], cum, grid)
    seq = roberts_2d(n)
    psi = 2 * np.pi * seq[:, 0]
    cs = sound_speed(R, d)
    H = cs * R**1.5
    z = H * np.sqrt(2) * erfinv(np.clip(2 * seq[:, 1] - 1, -0.9973, 0.9973))  # |z| < 3H
    r = np.hypot(R, z)

    # angular velocity: Kerr's circular orbit with the midplane's pressure gradient
    def rho_mid(x: np.ndarray) -> np.ndarray:
        return sigma0 * surface_density(x, d) / (np.sqrt(2 * np.pi) * sound_speed(x, d) * x**1.5)

    dlnp = np.gradient(
        np.log(np.maximum(rho_mid(grid) * sound_speed(grid, d) ** 2, 1e-300)), np.log(grid)
    )
    omega2 = kerr.omega_phi(r, d["spin"]) ** 2 + cs**2 / R**2 * np.interp(R, grid, dlnp)
    if np.any(omega2 <= 0):
        raise ParamError(
            "&disc: the pressure gradient exceeds gravity somewhere (lower honr or p_index)"
        )
    omega = np.sqrt(omega2)
    # disc-frame position and velocity, turned to the hole's frame, then BL angles and rates
    rot = _tilted(d["tilt"])
    X = np.column_stack([R * np.cos(psi), R * np.sin(psi), z]) @ rot.T
    V = np.column_stack([-omega * R * np.sin(psi), omega * R * np.cos(psi), np.zeros(n)]) @ rot.T
    th = np.arccos(np.clip(X[:, 2] / r, -1, 1))
    ph = np.arctan2(X[:, 1], X[:, 0])
    thdot = -V[:, 2] / (r * np.sin(th))  # r fixed: d(cos th)/dt = V_z/r
    phdot = (X[:, 0] * V[:, 1] - X[:, 1] * V[:, 0]) / (X[:, 0] ** 2 + X[:, 1] ** 2)
    p = Particles.zeros(n, mass=mdisc / n)
    p.add_fluid()
    for k in range(n):
        p.xyz[k], p.vxyz[k] = coordinates.bl_to_cartesian(
            d["metric"], d["spin"], r[k], th[k], ph[k], 0.0, thdot[k], phdot[k]
        )
    f = p.fluid
    f["dens"][:] = rho_mid(R) * np.exp(-0.5 * (z / H) ** 2)
    f["u"][:] = cs**2 / (d["gamma"] - 1)
    f["pr"][:] = f["dens"] * cs**2
    f["w"][:] = 1 + f["u"] + f["pr"] / f["dens"]
    hfact = KERNELS[run["kernel"]].hfact
    core.set_metric(d["metric"], 1.0, d["spin"])
    core.set_eos(2, d["gamma"])
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], "entropy", f["rhostar"], p.pxyz, f["en"])
    p.h[:] = hfact * (p.massoftype[0] / f["rhostar"]) ** (1 / 3)
    box = 1.1 * d["rout"]
    header = {
        "ndim": 3,
        "periodic": np.zeros(3, dtype=np.int32),
        "xmin": np.full(3, -box),
        "xmax": np.full(3, box),
        "ien_type": "entropy",
        "gamma": d["gamma"],
        "ieos": 2,
        "hfact": hfact,
        "mbh_msun": d["mbh_msun"],
        "disc_rin": d["rin"],
        "disc_rout": d["rout"],
        "disc_tilt": d["tilt"],
        "disc_honr": d["honr"],
    }
    run_values = {
        "run": {"tmax": run["tmax"], "dtmax": run["tmax"] / run["ndumps"]},
        "metric": {"metric": d["metric"], "mass1": 1.0, "spin": d["spin"]},
        "eos": {"ieos": 2, "gamma": d["gamma"]},
        **solver_groups(run["kernel"], hfact, "entropy", alpha=run["alpha"], viscosity=run["viscosity"], alphau=run["alphau"]),
        "accretion": {"accradius1": run["accradius"]},
        "timestep": {"ind_timesteps": run["ind_timesteps"]},
    }  # fmt: skip
    return Scene(p, header, run_values)


def bl_unit_vectors(xyz: np.ndarray, metric: str, spin: float) -> tuple[np.ndarray, np.ndarray]:
    """(r, n): Boyer-Lindquist radius and the unit vector of the BL angles (theta, phi) at points
    xyz of the metric's Cartesian coordinates (Kerr-Schild's phi differs from BL's by atan(a/r))."""
    with core.saved_settings():
        core.set_metric(metric, 1.0, spin)
        r, _ = core.metric_radius(xyz)
    cth = np.clip(xyz[:, 2] / r, -1, 1)
    ph = np.arctan2(xyz[:, 1], xyz[:, 0])
    if metric == "kerrschild":
        ph = ph - np.arctan2(spin, r)
    sth = np.sqrt(1 - cth**2)
    return r, np.column_stack([sth * np.cos(ph), sth * np.sin(ph), cth])


def ring_axes(d, edges: np.ndarray) -> dict[str, np.ndarray]:
    """Tilt (to the spin axis) and twist (the azimuth of the rings' axis) in radians of the live
    gas in shells of BL radius between ``edges``: the direction of sum m n x dn/dt, n the unit
    vector of each particle's BL angles (dn/dt by a finite step along its velocity). Also the
    shells' mid radii, particle counts, and ``nodal``: the rate the twist would turn at if the
    particles were test particles (exact_nodal_rate at each radius, weighted by |m n x dn/dt|)."""
    p = d.particles
    live = p.h > 0
    metric, spin = str(d.header["metric"]), float(d.header["spin"])
    x, v = p.xyz[live], p.vxyz[live]
    r, n0 = bl_unit_vectors(x, metric, spin)
    eps = 1e-4 * r / np.maximum(np.linalg.norm(v, axis=1), 1e-300)
    _, n1 = bl_unit_vectors(x + eps[:, None] * v, metric, spin)
    lvec = np.cross(n0, (n1 - n0) / eps[:, None]) * p.massoftype[p.itype[live] - 1][:, None]
    shell = np.digitize(r, edges) - 1
    nring = len(edges) - 1
    total = np.zeros((nring, 3))
    inside = (shell >= 0) & (shell < nring)
    np.add.at(total, shell[inside], lvec[inside])
    count = np.bincount(shell[inside], minlength=nring)
    norm = np.linalg.norm(total, axis=1)
    with np.errstate(invalid="ignore"):
        tilt = np.arccos(np.clip(total[:, 2] / norm, -1, 1))
        # what the shell's twist would turn at if its particles were test particles: their
        # nodal rates weighted by their angular momenta (the twist of a sum of small turns)
        lmag = np.linalg.norm(lvec, axis=1)
        nodal = np.bincount(shell[inside], lmag[inside] * exact_nodal_rate(r[inside], spin), nring)
        nodal /= np.bincount(shell[inside], lmag[inside], nring)
    twist = np.arctan2(total[:, 1], total[:, 0])
    return {
        "r": 0.5 * (edges[1:] + edges[:-1]),
        "tilt": tilt,
        "twist": twist,
        "count": count,
        "nodal": nodal,
    }


def largest_tilt_change(first, last, edges: np.ndarray | None = None) -> float:
    """The largest change of the rings' tilt (degrees) between two dumps of a disc, in shells of BL
    radius between ``edges`` (default: 20 logarithmic shells from 4M to 160M, grdisc's extent)."""
    edges = np.geomspace(4, 160, 21) if edges is None else edges
    tilt = ring_axes(last, edges)["tilt"] - ring_axes(first, edges)["tilt"]
    return float(np.degrees(np.nanmax(np.abs(tilt))))
