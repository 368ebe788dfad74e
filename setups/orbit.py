"""Test-particle orbits around a Schwarzschild or Kerr black hole (any of the four metrics).

Orbit types (Boyer-Lindquist radius r, polar angle theta; ``direction = prograde`` co-rotates
with the hole, L_z parallel to its spin, so L_z < 0 for a < 0: grsph.analytic.kerr):
- ``circular``: equatorial circular orbits at each r0, dphi/dt = s/(r^(3/2) + s a), s the sign of
  L_z (BPT72); inside the ISCO such an orbit is unstable, and set up only with a warning;
- ``perturbed_radial``: the circular orbit with dphi/dt scaled by (1 + perturbation), which
  oscillates radially at the epicyclic frequency kappa_r;
- ``perturbed_vertical``: the circular orbit started at theta = pi/2 - perturbation, which
  oscillates vertically at Omega_theta;
- ``inclined``: the exact spherical (constant-r) orbit whose highest point is at theta0, started
  there; it precesses about the spin axis at Omega_phi - Omega_theta (Lense-Thirring);
- ``eccentric``: the equatorial orbit with turning points rperi and rapo, started at apocentre;
- ``infall``: released from rest at each r0, falls radially (in the equatorial plane).
One particle per value of r0 (eccentric: one particle). Particle masses are 1/n, so .ev totals
are per-particle means; h = 1 is nominal (test particles have no smoothing length; h < 0 marks
accretion).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grsph.setups import Scene

from grsph import core
from grsph.analytic import coordinates, kerr
from grsph.params import METRIC_GROUP, Key, ParamError, Schema, Values
from grsph.particles import Particles
from grsph.variants import metric as spacetime

SUMMARY = (
    "test-particle orbits (circular, perturbed, inclined, eccentric, radial infall) in any metric"
)

ORBITS = ("circular", "eccentric", "infall", "inclined", "perturbed_radial", "perturbed_vertical")

FIGURE = "orbit"  #: what grsph-plot draws of its dumps (grsph.apps.plot.FIGURES)

SCHEMA: Schema = {
    "metric": {
        "metric": Key("kerr", METRIC_GROUP["metric"].doc, choices=METRIC_GROUP["metric"].choices),
        "spin": Key(0.9, METRIC_GROUP["spin"].doc, lo=-1.0, hi=1.0),
    },
    "orbit": {
        "orbit": Key("eccentric", "kind of orbit", choices=ORBITS),
        "r0": Key(
            [10.0],
            "BL radius of each orbit (release radius for infall); one particle each",
            "GM/c^2",
            lo=0.0,
            lo_open=True,
            multi=True,
        ),
        "rperi": Key(10.0, "pericentre radius (eccentric)", "GM/c^2", lo=0.0, lo_open=True),
        "rapo": Key(90.0, "apocentre radius (eccentric)", "GM/c^2", lo=0.0, lo_open=True),
        "theta0": Key(
            45.0,
            "polar angle of the highest point (inclined); inclination = 90 - theta0",
            "degrees",
            lo=0.0,
            hi=90.0,
            lo_open=True,
        ),
        "phi0": Key(0.0, "starting azimuth", "degrees"),
        "direction": Key(
            "prograde",
            "orbit sense relative to the hole's spin: prograde co-rotates (L_z parallel to the "
            "spin, so L_z < 0 when spin < 0)",
            choices=("prograde", "retrograde"),
        ),
        "perturbation": Key(
            1e-5,
            "relative kick (perturbed_radial) or polar offset in radians (perturbed_vertical)",
            "",
            lo=0.0,
            hi=0.1,
        ),
    },
    "output": {
        "norbits": Key(
            5.0,
            "run length in orbital periods of the outermost orbit (Keplerian estimate for eccentric)",
            "",
            lo=0.0,
            lo_open=True,
        ),
        "ndumps": Key(
            100,
            "outputs per orbital period (a .ev and an orbit.traj row each)",
            "",
            lo=1,
            hi=100000,
        ),
        "nfulldump": Key(
            10,
            "a full dump every nfulldump outputs (the paths are drawn from orbit.traj)",
            "",
            lo=1,
            hi=100000,
        ),
        "mbh": Key(
            1e6,
            "black-hole mass, for the cgs units of the dumps only",
            "solar masses",
            lo=0.0,
            lo_open=True,
        ),
    },
}

GROUP_DOCS = {"metric": "the spacetime", "orbit": "the orbits", "output": "run length and units"}


def _check_radius(
    r: float,
    metric: str,
    spin: float,
    prograde: bool,
    what: str,
    circular: bool,
    warnings: list[str] | None = None,
) -> None:
    """Refuse a radius with no orbit of its kind; note a circular orbit inside the ISCO in
    ``warnings`` (legal, and unstable: it leaves at the first perturbation)."""
    rh = spacetime(metric).horizon(spin)
    racc = spacetime(metric).default_accradius(spin)
    if not spacetime(metric).curved:
        return
    if circular and r <= kerr.r_photon(spin, prograde):
        raise ParamError(
            f"&orbit {what} = {r}: no circular orbit inside the photon orbit "
            f"r_ph = {kerr.r_photon(spin, prograde):.6g} (spin {spin}, "
            f"{'prograde' if prograde else 'retrograde'})"
        )
    if r <= racc:
        raise ParamError(
            f"&orbit {what} = {r}: must lie outside the accretion radius "
            f"{racc:.6g} (horizon r_+ = {rh:.6g})"
        )
    risco = kerr.r_isco(spin, prograde)
    if circular and warnings is not None and r < risco:
        warnings.append(
            f"&orbit {what} = {r}: inside the ISCO r_isco = {risco:.6g} (spin {spin}, "
            f"{'prograde' if prograde else 'retrograde'}); this circular orbit is unstable"
        )


def _bl_states(values: Values, warnings: list[str]) -> tuple[list[tuple[float, ...]], float]:
    """Per particle (r, theta, phi, rdot, thdot, phdot) in BL, and the reference period."""
    metric, spin = values["metric"]["metric"], values["metric"]["spin"]
    o = values["orbit"]
    kind = o["orbit"]
    prograde = o["direction"] == "prograde"
    a = spin if metric != "minkowski" else 0.0
    phi0 = np.radians(o["phi0"])
    states = []
    if kind == "eccentric":
        if not o["rperi"] < o["rapo"]:
            raise ParamError(
                f"&orbit: rperi = {o['rperi']} must be smaller than rapo = {o['rapo']}"
            )
        _check_radius(o["rperi"], metric, a, prograde, "rperi", circular=False)
        energy, angmom = kerr.eccentric_equatorial_constants(o["rperi"], o["rapo"], a, prograde)
        dt, dphi = kerr.mino_rates(o["rapo"], np.pi / 2, energy, angmom, a)
        states.append((o["rapo"], np.pi / 2, phi0, 0.0, 0.0, dphi / dt))
        semi = 0.5 * (o["rperi"] + o["rapo"])
        return states, 2 * np.pi * semi**1.5
    for r in o["r0"]:
        equatorial_circular = kind in ("circular", "perturbed_radial", "perturbed_vertical")
        _check_radius(
            r,
            metric,
            a,
            prograde,
            "r0",
            circular=kind != "infall",
            warnings=warnings if equatorial_circular else None,
        )
        if kind == "infall":
            states.append((r, np.pi / 2, phi0, 0.0, 0.0, 0.0))
        elif kind == "inclined":
            th0 = np.radians(o["theta0"])
            energy, angmom, _ = kerr.spherical_orbit_constants(r, th0, a, prograde)
            dt, dphi = kerr.mino_rates(r, th0, energy, angmom, a)
            states.append((r, th0, phi0, 0.0, 0.0, dphi / dt))
        else:
            om = float(kerr.omega_phi(r, a, prograde))
            theta = np.pi / 2
            if kind == "perturbed_radial":
                om *= 1 + o["perturbation"]
            elif kind == "perturbed_vertical":
                theta -= o["perturbation"]
            states.append((r, theta, phi0, 0.0, 0.0, om))
    rmax = max(o["r0"])
    if kind == "infall":
        return states, np.pi * np.sqrt(rmax**3 / 2)  # twice the free-fall proper time
    return states, 2 * np.pi / abs(float(kerr.omega_phi(rmax, a, prograde)))


def make(values: Values, directory: Path) -> Scene:
    """Build the particles of the orbit scene from resolved .setup values."""
    metric, spin = values["metric"]["metric"], values["metric"]["spin"]
    why = spacetime(metric).spin_error(spin)
    if why:
        raise ParamError(f"&metric spin = {spin}: {why}")
    warnings: list[str] = []
    states, period = _bl_states(values, warnings)
    p = Particles.zeros(len(states), mass=1.0 / len(states))
    for i, (r, th, ph, rdot, thdot, phdot) in enumerate(states):
        p.xyz[i], p.vxyz[i] = coordinates.bl_to_cartesian(
            metric, spin, r, th, ph, rdot, thdot, phdot
        )
    core.set_metric(metric, 1.0, spin)
    core.prim2cons_dust(p.xyz, p.vxyz, p.pxyz)
    out = values["output"]
    run = {
        "run": {
            "tmax": out["norbits"] * period,
            "dtmax": period / out["ndumps"],
            "nfulldump": out["nfulldump"],
            "traj": True,
        },
        "metric": {"metric": metric, "mass1": 1.0, "spin": spin},
        "accretion": {"accradius1": spacetime(metric).default_accradius(spin)},
    }
    return Scene(p, {"mbh_msun": out["mbh"]}, run, warnings)
