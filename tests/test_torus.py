"""The Fishbone-Moncrief torus: the exact solution (grsph.analytic.torus) against the reference numbers
of docs/theory.md and Kerr orbits, the torus scene's set-up, and the SPH torus's equilibrium over
orbits (two orbits at 1e4 particles here; three at 8e4 in the slow tier)."""

from __future__ import annotations

import numpy as np
import pytest
from grsph.setups import torus as scene

from grsph import core, params
from grsph.analytic import torus
from grsph.evfile import read_ev
from grsph.scene import setup_and_run


@pytest.mark.parametrize(
    ("spin", "ell", "dell", "hmax", "dh"),
    [(0.9375, 4.2812844685, 5e-11, 1.0169983, 5e-8), (0.0, 4.6188022, 5e-8, 1.00076, 5e-6)],
)
def test_fm_torus_matches_the_reference_numbers(spin, ell, dell, hmax, dh):
    """r_in = 6, r_max = 12: l, the enthalpy at r_max (to half a unit of their last printed digit) and the equatorial
    outer edge (42.0 and 15.05, to 0.01) as tabulated."""
    assert torus.angular_momentum(12.0, spin) == pytest.approx(ell, abs=dell)
    assert np.exp(torus.log_enthalpy(12.0, np.pi / 2, 6.0, 12.0, spin)) == pytest.approx(
        hmax, abs=dh
    )
    rout = 42.0 if spin else 15.05
    assert torus.outer_edge(6.0, 12.0, spin) == pytest.approx(rout, abs=0.01)


@pytest.mark.parametrize(("spin", "rin"), [(0.0, 6.0), (0.9375, 6.0), (-0.5, 9.0)])
def test_fm_torus_pressure_maximum_is_a_circular_orbit(spin, rin):
    """Between r_in and 30M the enthalpy peaks at r_max = 12 on the equator, and the gas there turns at the Keplerian
    Omega = 1/(r^(3/2) + a) (BL), to 1e-12: l is the circular orbit's u^t u_phi (FM76 eq. 3.8). (Retrograde
    a = -0.5: r_in = 9, outside its ISCO at 7.55M.)"""
    r = np.linspace(rin, 30.0, 20001)
    lnh = torus.log_enthalpy(r, np.pi / 2, rin, 12.0, spin)
    assert r[np.argmax(lnh)] == pytest.approx(12.0, abs=2e-3)
    a, r0 = spin, 12.0
    _, _, uphi = torus.state(np.array([r0]), np.array([np.pi / 2]), rin, 12.0, spin, 13 / 9, 1e-3)
    # equatorial BL metric: g_tt = -(1 - 2/r), g_tphi = -2a/r, g_phiphi = r^2 + a^2 + 2a^2/r
    gtt, gtp, gpp = -(1 - 2 / r0), -2 * a / r0, r0**2 + a * a + 2 * a * a / r0
    # u^t from g_tt ut^2 + 2 g_tphi ut uphi + g_phiphi uphi^2 = -1
    qa, qb, qc = gtt, 2 * gtp * uphi[0], gpp * uphi[0] ** 2 + 1
    ut = (-qb - np.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    assert uphi[0] / ut == pytest.approx(1 / (r0**1.5 + a), rel=1e-12)


def test_fm_torus_density_vanishes_outside():
    """rho = 0 outside ln h > 0 and inside r_in; P = kappa rho^gamma inside."""
    r = np.array([5.0, 12.0, 60.0])
    rho, p, _ = torus.state(r, np.full(3, np.pi / 2), 6.0, 12.0, 0.9375, 13 / 9, 1e-3)
    assert rho[0] == 0 and rho[2] == 0 and rho[1] > 0
    assert p[1] == pytest.approx(1e-3 * rho[1] ** (13 / 9), rel=1e-14)


def test_fm_angular_velocity_at_rmax_is_keplerian():
    """Omega = u^phi/u^t of the torus gas at r_max on the equator equals the circular-orbit
    1/(r^(3/2) + a), to 1e-12, prograde and retrograde."""
    for spin, rmax in ((0.9375, 12.0), (0.99, 12.0), (-0.99, 20.0)):
        omega = torus.angular_velocity(rmax, np.pi / 2, rmax, spin)
        assert omega == pytest.approx(1 / (rmax**1.5 + spin), rel=1e-12)


# ---- the torus scene -------------------------------------------------------------------------


def test_torus_setup_places_the_fm_torus(tmp_path):
    """The initial dump holds the FM torus on rings: equal-mass particles whose total rest mass matches a
    meridional quadrature of rho* to 3 % (the rings' counts are rounded, the surface points see half a kernel),
    rho and u = (h - 1)/gamma of the FM solution at each particle, dx/dt = Omega (-y, x, 0); the particles of each
    ring share R and z and are evenly spaced in phi (so the shear only slides rings past one another); and their
    3D SPH density follows rho* to 15 % rms (measured 12.6 % at 5e3 particles with the scene's Wendland C4,
    dominated by the surface)."""
    from grsph.dump import read_dump
    from grsph.scene import setup

    files = setup("torus", ["npart=5000"], tmp_path)
    d = read_dump(files.dumpfile)
    p, h = d.particles, d.header
    core.set_metric("kerr", 1.0, 0.9375)
    r, _ = core.metric_radius(p.xyz)
    theta = np.arccos(p.xyz[:, 2] / r)
    assert np.all(r >= 6.0) and np.all(p.fluid["dens"] > 0)
    assert np.allclose(p.fluid["dens"], scene.exact_density(h, r, theta), rtol=1e-12)
    lnh = torus.log_enthalpy(r, theta, 6, 12, 0.9375)
    assert np.allclose(p.fluid["u"], (np.exp(lnh) - 1) / (4 / 3), rtol=1e-10)
    omega = torus.angular_velocity(r, theta, 12.0, 0.9375)
    assert np.allclose(p.vxyz[:, 0], -omega * p.xyz[:, 1], rtol=1e-12, atol=0)
    assert np.allclose(p.vxyz[:, 1], omega * p.xyz[:, 0], rtol=1e-12, atol=0)
    big_r, z = np.meshgrid(np.linspace(0.01, 45, 900), np.linspace(-21, 21, 840), indexing="ij")
    x = np.stack([big_r.ravel(), 0 * big_r.ravel(), z.ravel()], axis=1)
    rhostar = scene.header_fields(h, x)[4]
    mass = np.sum(rhostar * 2 * np.pi * x[:, 0]) * (45 - 0.01) / 899 * 42 / 839
    assert p.mass.sum() == pytest.approx(mass, rel=0.03)
    # rings: one (R, z) per ring, the phases of its particles evenly spaced
    cyl = np.round(np.stack([np.hypot(p.xyz[:, 0], p.xyz[:, 1]), p.xyz[:, 2]], axis=1), 9)
    _, ring, count = np.unique(cyl, axis=0, return_inverse=True, return_counts=True)
    ring = ring.ravel()
    assert len(count) > 50 and count.min() >= 1
    phi = np.arctan2(p.xyz[:, 1], p.xyz[:, 0])
    for k in np.flatnonzero(count > 1)[::7]:
        gaps = np.diff(np.sort(phi[ring == k]))
        assert np.allclose(gaps, 2 * np.pi / count[k], rtol=1e-9)
    core.set_kernel(params.read(files.infile, params.RUN_SCHEMA)["kernel"]["kernel"], 3)
    core.set_density_params(h["hfact"], 1e-4)
    core.set_boundaries(np.zeros(3, dtype=bool), h["xmin"], h["xmax"])
    hh, sph, om = p.h.copy(), np.zeros(p.n), np.zeros(p.n)
    core.density(p.xyz, float(p.massoftype[0]), hh, sph, om)
    rms = np.sqrt(np.mean((sph / p.fluid["rhostar"] - 1) ** 2))
    print(f"{len(count)} rings, 3D SPH density against rho*: rms {rms:.3f}")
    assert rms < 0.15


def _torus_run(tmp_path, name, settings):
    """Set up and run the torus in tmp_path/name; returns (dumps in order, .ev columns)."""
    from grsph.dump import read_dump

    _, result = setup_and_run("torus", settings, tmp_path / name)
    return [read_dump(f) for f in result.dumps], read_ev(tmp_path / name / "torus.ev")


@pytest.mark.release_only(
    reason="2e4 particles over half an orbit (38 s in the debug build); the debug tier runs the same torus code in the hard-case tori and test_timesteps.py's torus"
)
def test_torus_profile_error_falls_with_resolution(tmp_path):
    """The default torus (a = 0.9375, r_in = 6, r_max = 12, Kerr BL, reconstructed viscosity) with the cubic kernel
    over half an orbit at r_max: the equatorial density profile departs from the FM solution less at 2e4 particles
    than at 5e3. Measured: mean relative error 0.090 / 0.061 at 5e3 / 2e4 after half an orbit with the scene's
    individual timesteps (0.090 / 0.055 with global steps); bounds 0.07 at 2e4
    and a fall by 0.8. (The cubic, as its smaller h resolves the steep FM edges better at these resolutions: with
    the scene's Wendland C4, 0.077 / 0.066, its larger h settling the torus further from FM in the first half
    orbit at 2e4: 0.029 at t = 0.)"""
    errors = {}
    for n in (5000, 20000):
        dumps, _ = _torus_run(
            tmp_path, f"n{n}", [f"npart={n}", "norbits=0.5", "ndumps=2", "kernel=cubic"]
        )
        errors[n] = scene.profile_error(dumps[-1])
        assert dumps[-1].time == pytest.approx(0.5 * scene.orbital_period(12.0, 0.9375))
    print(f"profile errors after half an orbit: {errors}")
    assert errors[20000] < 0.07
    assert errors[20000] < 0.8 * errors[5000]


def _core_entropy_rise(first, last) -> float:
    """Mean relative rise of K = P/rho^gamma from ``first`` to ``last`` over the particles denser than
    0.7 rhomax in ``first``."""
    g = first.header["gamma"]
    k0 = first.particles.fluid["pr"] / first.particles.fluid["dens"] ** g
    k1 = last.particles.fluid["pr"] / last.particles.fluid["dens"] ** g
    core_ = (
        first.particles.fluid["dens"] > 0.7 * first.header["torus_rhomax"]
    ) & last.particles.alive
    return float(np.mean(k1[core_] / k0[core_]) - 1)


@pytest.mark.release_only(
    reason="1e4 particles over two orbits (65 s in the debug build); the debug tier runs the same torus code in the hard-case tori and test_timesteps.py's torus"
)
def test_torus_holds_equilibrium_for_two_orbits(tmp_path):
    """The reconstructed viscosity at alpha = 6 (the scene's) with the cubic kernel at 1e4 particles on rings, from
    the first dump (0.1 orbit): after one orbit at r_max the density maximum has changed by less than 9 % (it
    breathes by 2-4 % about its mean, the rings' meridional settling), the equatorial profile is within 0.10 of FM
    and the dense core (rho > 0.7 rhomax) has gained less than 4 % in entropy K; after two, the density maximum is
    within 10 % and the core has gained less than 5 %. Measured with the scene's individual timesteps -6.1 %, 0.087,
    +1.2 % and -8.7 %, +3.8 % (global steps: -5.9 %, 0.087, +1.2 % and -8.3 %, +3.7 %; seeds 2, 3 gave -8.8 %,
    -8.6 % over two orbits). The cubic, as at this resolution it holds better than the scene's
    Wendland C4 (-6.4 %, 0.090, +1.3 %; -10.9 %, +4.0 %), whose larger h resolves the inner edge less well. The
    standard viscosity (alpha = 0.1) spreads the torus: -6.0 %, 0.077, +1.5 % after one orbit,
    -18 %, +10 % after two; the lattice placement grsph had before: -9.4 %, 0.124, +9.1 % after one."""
    dumps, _ = _torus_run(
        tmp_path, "two", ["npart=10000", "norbits=2", "ndumps=20", "kernel=cubic"]
    )
    first, one, two = dumps[0], dumps[9], dumps[-1]  # the run's dumps: t = 0.1, 0.2, ..., 2 orbits
    assert one.time == pytest.approx(scene.orbital_period(12.0, 0.9375))
    ddmax = [scene.density_maximum(d) / scene.density_maximum(first) - 1 for d in (one, two)]
    heat = [_core_entropy_rise(first, d) for d in (one, two)]
    perr = scene.profile_error(one)
    print(f"one orbit: density maximum {ddmax[0]:+.3f}, profile {perr:.3f}, core K {heat[0]:+.3f}; "
          f"two: density maximum {ddmax[1]:+.3f}, core K {heat[1]:+.3f}")  # fmt: skip
    assert abs(ddmax[0]) < 0.09
    assert perr < 0.10
    assert heat[0] < 0.04
    assert abs(ddmax[1]) < 0.10
    assert heat[1] < 0.05


@pytest.mark.parametrize(
    ("metric", "spin", "rin", "rmax"),
    [("kerr", 0.99, 6.0, 12.0), ("kerr", -0.99, 12.0, 20.0), ("kerrschild", 0.9375, 6.0, 12.0)],
)
def test_hard_case_tori_stay_physical(tmp_path, metric, spin, rin, rmax):
    """Hard cases: tori around a = +-0.99 holes (the retrograde one outside its 9M ISCO) and the default torus in
    Kerr-Schild coordinates, 4000 particles (the scene's solver) for two orbits at r_max while the tori spread and
    feed the hole, with the scene's individual timesteps: no NaN, no negative pressure, no cons2prim failure (the
    run reaches tmax; a particle on a long step of its own that plunges inside the accretion radius stops there in
    Boyer-Lindquist coordinates and is accreted at its step's end, where it once went on through the a = -0.99
    horizon; in Kerr-Schild it runs on to its step's end, or to half the accretion radius); L_z, accreted gas included,
    conserved to 3e-4 (pair forces at unequal times: measured 9.3e-5, 3.3e-5, 4.1e-5; with global steps, pairwise
    forces in an axisymmetric metric keep it to 1e-11, test_timesteps.py) and the worst drift of sum m e, accreted
    gas included, below 2e-3 (the entropy form with dissipation conserves it only to the accuracy of the step:
    measured 1.8e-6 (a = 0.99), 3.3e-4 (a = -0.99), 1.2e-5 (Kerr-Schild), with the work each removal takes from
    the live gas counted with the accreted energy; 1.3e-4, 2.2e-4, 7.5e-4 without it)."""
    dumps, ev = _torus_run(
        tmp_path, "hard",
        [f"metric={metric}", f"spin={spin}", f"rin={rin}", f"rmax={rmax}", "npart=4000", "norbits=2",
         "ndumps=2"],
    )  # fmt: skip
    d = dumps[-1]
    p = d.particles
    assert d.time == pytest.approx(2 * scene.orbital_period(rmax, spin))
    for name in ("dens", "pr", "u", "en"):
        assert np.all(np.isfinite(p.fluid[name])), name
    assert np.all(np.isfinite(p.xyz)) and p.fluid["pr"][p.alive].min() >= 0
    dl = np.abs(ev["angmomz"] / ev["angmomz"][0] - 1).max()
    de = np.abs(ev["etot"] / ev["etot"][0] - 1).max()
    print(f"{metric} a = {spin}: worst |dE/E| = {de:.2e}, |dL/L| = {dl:.2e}, profile error "
          f"{scene.profile_error(d):.3f}, accreted {int((~p.alive).sum())}")  # fmt: skip
    assert dl < 3e-4
    assert de < 2e-3


@pytest.mark.slow(
    reason="8e4 particles over three orbits at r_max: 6-7 min on 2 cores in the release build, several times that in the debug build, which with make test's other 7 min and make debug's would leave the CI too little of its 30 min"
)
def test_torus_holds_equilibrium_for_three_orbits(tmp_path):
    """The equilibrium: at every dump over three orbits at r_max (8e4 particles, Wendland C4 kernel,
    reconstructed viscosity at alpha = 6) the density maximum and the equatorial density profile differ by less than
    5 % from the first dump (0.25 orbit, after the rings' meridional settling, which moves the maximum by 2-4 %).
    5 % is above that settling and far below what a spreading torus loses (the standard viscosity at 4e4: -22 %,
    profile 0.15). Measured with the scene's individual timesteps: worst -1.0 % and 0.044 (end: -0.9 %, 0.037;
    profile 0.036 -> 0.060 from FM, the start being the smoothing of the steep FM edges; energy 6.1e-6; global
    steps: worst -1.1 % and 0.045, end -1.1 %, 0.036, 0.061); the cubic kernel at 4e4 does not hold (-4.1 %,
    profile change 0.063 at the end). 21 min alone on the 2 cores with global steps when it was written; with the
    individual ones 370 s alone (2.68e7 particle-updates, bins 3-7), 3.4x faster."""
    dumps, _ = _torus_run(
        tmp_path,
        "eq",
        ["npart=80000", "norbits=3", "ndumps=12", "kernel=wendlandc4", "viscosity=reconstructed", "alpha=6"],
    )  # fmt: skip
    first = dumps[0]  # the run's dumps: t = 0.25, 0.5, ..., 3 orbits
    assert dumps[-1].time == pytest.approx(3 * scene.orbital_period(12.0, 0.9375))
    dmax0 = scene.density_maximum(first)
    ddmax = np.array([scene.density_maximum(d) / dmax0 - 1 for d in dumps])
    change = np.array([scene.profile_change(first, d) for d in dumps])
    print(
        f"three orbits: density maximum {ddmax[-1]:+.3f} (worst {ddmax[np.argmax(abs(ddmax))]:+.3f}), profile change "
        f"{change[-1]:.3f} (worst {change.max():.3f}), profile error (from FM) {scene.profile_error(first):.3f} -> "
        f"{scene.profile_error(dumps[-1]):.3f}"
    )
    assert np.abs(ddmax).max() < 0.05
    assert change.max() < 0.05


def test_plot_draws_the_torus_against_fm(tmp_path, monkeypatch):
    """grsph-plot DUMP on a torus dump draws its meridional slice and equatorial profile with the FM solution (PNG)."""
    from grsph.apps import cli

    setup_and_run("torus", ["npart=2000", "nrelax=0", "norbits=0.02", "ndumps=1"], tmp_path)
    monkeypatch.chdir(tmp_path)
    assert cli.plot_main(["torus_00001.h5", "--exact", "-o", "t.png"]) == 0
    assert (tmp_path / "t.png").stat().st_size > 20000
