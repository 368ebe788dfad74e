"""The tidal-disruption scene (setups/tde.py): exact Kerr orbits for the star's centre, the star on
them, energy through pericentre, and its figure."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.special import ellipk

from grsph import core
from grsph.analytic import kerr
from grsph.apps.cli import plot_main
from grsph.dump import read_dump
from grsph.evfile import energy_and_lorentz, read_ev
from grsph.params import ParamError
from grsph.scene import setup, setup_and_run


@pytest.fixture(scope="module")
def star_dump(tmp_path_factory):
    """A small relaxed star (1000 particles, 300 relaxation iterations) for every scene here."""
    where = tmp_path_factory.mktemp("star")
    files = setup("star", ["npart=1000", "maxits=300"], where, "small")
    return str(files.dumpfile)


def test_orbit_constants_solve_for_the_turning_points():
    """(E, L_z, Q) make r_p (and r_a) roots of R(r) with R'(r_p) > 0, cos(i) = L_z/sqrt(L_z^2 + Q); in the equator
    they equal the bound-orbit solver's, and in Schwarzschild the azimuth per radial period is the exact
    4 sqrt(p/(p - 6 + 2e)) K(4e/(p - 6 + 2e)) (Cutler, Kennefick & Poisson 1994) to 1e-12."""
    for a, incl, ecc in (
        (0.0, 0.0, 0.8),
        (0.9, 0.0, 0.8),
        (0.9, 60.0, 0.5),
        (-0.99, 120.0, 0.3),
        (0.9, 30.0, 1.0),
    ):
        rp = 12.0
        energy, angmom, q = kerr.orbit_constants(rp, ecc, np.radians(incl), a)
        assert abs(kerr.radial_potential(rp, energy, angmom, q, a)) < 1e-10 * rp**4
        if ecc < 1:
            ra = rp * (1 + ecc) / (1 - ecc)
            assert abs(kerr.radial_potential(ra, energy, angmom, q, a)) < 1e-10 * ra**4
        assert np.degrees(np.arccos(angmom / np.hypot(angmom, np.sqrt(q)))) == pytest.approx(
            incl, abs=1e-9
        )
    e, lz = kerr.eccentric_equatorial_constants(9.0, 81.0, 0.9)
    mine = kerr.orbit_constants(9.0, 0.8, 0.0, 0.9)
    assert abs(mine[0] - e) < 1e-13 and abs(mine[1] - lz) < 1e-11 and mine[2] == 0
    rp, ecc = 9.42, 0.8
    p = rp * (1 + ecc)
    energy, angmom, q = kerr.orbit_constants(rp, ecc, 0.0, 0.0)
    _, dphi = kerr.orbit_periods(energy, angmom, q, 0.0, rp, p / (1 - ecc))
    exact = 4 * np.sqrt(p / (p - 6 + 2 * ecc)) * ellipk(4 * ecc / (p - 6 + 2 * ecc))
    assert abs(dphi - exact) < 1e-12 * exact


def test_geodesic_return_times():
    """radial_turning_points recovers the r_p, r_a of orbit_constants to 1e-12 (any spin, inclination), and the radial
    period (the debris' return time) exceeds Kepler's 2 pi/(-2 epsilon)^(3/2) by a relative 1.5-3.5 M/a_orbit
    (a_orbit = M/(-2 epsilon); measured 1.9-3.1, the most for a retrograde a = -0.9), the first post-Newtonian
    order, so that it tends to it far out."""
    for a in (0.0, 0.9, -0.9):
        for rp, ecc, incl in ((10.0, 0.5, 0.0), (6.0, 0.9, 60.0), (20.0, 0.99, 30.0)):
            energy, angmom, q = kerr.orbit_constants(rp, ecc, np.radians(incl), a)
            ra = rp * (1 + ecc) / (1 - ecc)
            found = kerr.radial_turning_points(energy, angmom, q, a)
            assert abs(found[0] / rp - 1) < 1e-12 and abs(found[1] / ra - 1) < 1e-12
            period = kerr.return_time(energy, angmom, q, a)
            m_over_a = -2 * (energy - 1)
            excess = (period / (2 * np.pi / m_over_a**1.5) - 1) / m_over_a
            assert 1.5 < excess < 3.5, (a, rp, ecc, excess)
    with pytest.raises(ValueError, match="no bound orbit"):
        kerr.radial_turning_points(1.01, 4.0, 0.0, 0.0)


def test_plunging_orbits_are_refused_naming_the_limit(star_dump, tmp_path):
    """beta = 20 parabolic around a = 0 puts r_p = 2.4M inside the marginally bound radius 4M: refused, naming it."""
    with pytest.raises(ParamError, match="marginally bound radius, 4M"):
        setup("tde", [f"relaxed_dump={star_dump}", "npart=1000", "beta=20", "ecc=1"], tmp_path)


def _track(
    header: dict, metric: str, spin: float, tend: float, nout: int
) -> tuple[np.ndarray, ...]:
    """t, r, phi (unwrapped, of the Cartesian coordinates) of a test particle from the scene's centre state."""
    core.set_metric(metric, 1.0, spin)
    core.set_leapfrog(iorder=4)
    core.set_timestep(c_force=0.02)
    xyz = np.asarray(header["tde_centre_x"], float)[None, :].copy()
    vxyz = np.asarray(header["tde_centre_v"], float)[None, :].copy()
    pxyz, h = np.zeros((1, 3)), np.ones(1)
    core.prim2cons_dust(xyz, vxyz, pxyz)
    times = np.linspace(0, tend, nout + 1)
    r, phi = [], []
    for t0, t1 in itertools.pairwise(times):
        core.evolve_dust(t0, t1, xyz, pxyz, vxyz, h)
        r.append(core.metric_radius(xyz)[0][0])
        phi.append(np.arctan2(xyz[0, 1], xyz[0, 0]))
    return times[1:], np.array(r), np.unwrap(np.array(phi))


def _minima(t: np.ndarray, r: np.ndarray, phi: np.ndarray) -> list[tuple[float, float, float]]:
    """(time, radius, azimuth) of each minimum of r, by parabolas through the three samples about it."""
    out = []
    for k in range(1, len(r) - 1):
        if r[k] < r[k - 1] and r[k] <= r[k + 1]:
            c = np.polyfit(t[k - 1 : k + 2] - t[k], r[k - 1 : k + 2], 2)
            dt = -c[1] / (2 * c[0])
            cphi = np.polyfit(t[k - 1 : k + 2] - t[k], phi[k - 1 : k + 2], 2)
            out.append((t[k] + dt, np.polyval(c, dt), np.polyval(cphi, dt)))
    return out


def exact_azimuth_between_pericentres(hdr: dict, a: float) -> float:
    """The BL azimuth the scene's geodesic turns between its first two pericentres, from its start at apocentre on
    its ascending node: Lambda_r <Phi_r> + the integral of L/sin^2(theta) over that Mino-time interval, the polar
    phase followed from the node (cos(theta) = z_- cos(psi), psi = -pi/2 there); equatorial orbits: the header's
    azimuth per radial period."""
    energy, angmom, q = (float(hdr[k]) for k in ("tde_E", "tde_L", "tde_Q"))
    rp, ra = float(hdr["tde_rp"]), float(hdr["tde_ra"])
    lam_r, _, mean_phir = kerr.radial_mino_averages(energy, angmom, q, a, rp, ra)
    if q == 0:
        return float(hdr["tde_dphi"])
    psi = np.linspace(-np.pi / 2, -np.pi / 2 + 40 * np.pi, 400001)
    z2, dlam = kerr.polar_mino_rate(energy, angmom, q, a, psi)
    dpsi = np.diff(psi)
    lam = np.concatenate([[0], np.cumsum(0.5 * (dlam[1:] + dlam[:-1]) * dpsi)])
    f = angmom / (1 - z2) * dlam
    phi_th = np.concatenate([[0], np.cumsum(0.5 * (f[1:] + f[:-1]) * dpsi)])
    p1, p2 = np.interp(
        [lam_r / 2, 1.5 * lam_r], lam, phi_th
    )  # from apocentre: pericentres at Lambda_r/2, 3/2
    return lam_r * mean_phir + (p2 - p1)


@pytest.mark.parametrize("metric", ["kerr", "kerrschild"])
@pytest.mark.parametrize("spin,incl", [(0.0, 0.0), (0.9, 0.0), (0.9, 60.0)])
def test_the_scene_orbit_reaches_its_pericentre_and_precesses_exactly(
    star_dump, tmp_path, metric, spin, incl
):
    """A test particle from the scene's own initial state (beta = 5, e = 0.8, from apocentre) reaches the geodesic
    pericentre r_p = r_t/5 to 1e-6 relative (4th-order leapfrog, sampled 3e-4 of an orbit apart; measured 4e-8) at
    the time the set-up reports (to 1e-4 of an orbit), and turns by the exact azimuth per radial period between its
    first two pericentres to 1e-4 rad (inclined: with its polar phase; in Kerr-Schild the shift of phi at equal r
    cancels; measured 4e-11 equatorial, 2e-5 inclined, the sampling's); the time between them is
    the radial period to 1e-5 (1e-4 inclined)."""
    files = setup("tde", [f"relaxed_dump={star_dump}", "npart=1000", f"spin={spin}", f"inclination={incl}",
                          f"metric={metric}"], tmp_path)  # fmt: skip
    hdr = read_dump(files.dumpfile).header
    period = float(hdr["tde_period"])
    t, r, phi = _track(hdr, metric, spin, 1.6 * period, 5000)
    first, second = _minima(t, r, phi)[:2]
    exact_dphi = exact_azimuth_between_pericentres(hdr, spin)
    print(
        f"r_p {first[1] / float(hdr['tde_rp']) - 1:.1e}, dphi {second[2] - first[2] - exact_dphi:.1e}"
    )
    assert (
        abs(first[1] / float(hdr["tde_rp"]) - 1) < 1e-6
        and abs(second[1] / float(hdr["tde_rp"]) - 1) < 1e-6
    )
    assert abs(first[0] - float(hdr["tde_tperi"])) < 1e-4 * period
    # inclined: the polar motion's a^2 E cos^2(theta) in dt/dlambda averages to the radial period only over many
    # orbits, so one orbit's time differs from it by ~ a^2 z_max^2 Lambda_theta / T_r (measured 1.8e-5 at 60 deg)
    assert abs((second[0] - first[0]) / period - 1) < (1e-5 if incl == 0.0 else 1e-4)
    assert abs((second[2] - first[2]) - exact_dphi) < 1e-4


def test_tde_run_conserves_energy_through_pericentre(star_dump, tmp_path):
    """beta = 5, e = 0.8 around a = 0.9 with self-gravity (1000 particles) from apocentre through pericentre to t =
    2 t_peri: the total energy (gas + self-gravity + accreted) stays within 0.02 Delta-epsilon of the start (the
    issue's target; measured 4e-3 at 2000 particles around a = 0), all the gas stays bound to the hole, and the
    debris' energies spread over about Delta-epsilon = G M_BH R_*/r_t^2 (rms within a factor 3)."""
    d, _ = setup_and_run(
        "tde", [f"relaxed_dump={star_dump}", "npart=1000", "spin=0.9", "ndumps=4"], tmp_path
    )
    from grsph.setups.tde import specific_energies

    ev = read_ev(tmp_path / "tde.ev")
    hdr = d.header
    scale = float(hdr["star_mass"]) * float(hdr["tde_deps"])
    drift = np.abs(ev["etot"] - ev["etot"][0]).max() / scale
    print(f"energy drift {drift:.2e} Delta-epsilon")
    assert drift < 0.02
    assert ev["munbound"][-1] == 0 and ev["mbound"][-1] == pytest.approx(ev["mass"][-1])
    eps, m = specific_energies(d)
    spread = np.sqrt(np.average((eps - np.average(eps, weights=m)) ** 2, weights=m)) / float(
        hdr["tde_deps"]
    )
    print(f"rms energy spread {spread:.2f} Delta-epsilon")
    assert 1 / 3 < spread < 3
    assert plot_main([str(tmp_path / "tde_00004.h5")]) == 0
    assert (tmp_path / "tde_00004.png").stat().st_size > 10000


def _geodesic_positions(hdr: dict, metric: str, spin: float, times) -> np.ndarray:
    """Positions of the scene's centre geodesic at ``times`` (the test-particle integrator)."""
    core.set_metric(metric, 1.0, spin)
    xyz = np.asarray(hdr["tde_centre_x"], float)[None, :].copy()
    vxyz = np.asarray(hdr["tde_centre_v"], float)[None, :].copy()
    pxyz, h = np.zeros((1, 3)), np.ones(1)
    core.prim2cons_dust(xyz, vxyz, pxyz)
    out, t = [], 0.0
    for tout in times:
        if tout > t:
            core.evolve_dust(t, tout, xyz, pxyz, vxyz, h)
        t = tout
        out.append(xyz[0].copy())
    return np.array(out)


def test_weak_encounter_follows_the_geodesic_and_the_star_survives(star_dump, tmp_path):
    """beta = 0.5, parabolic, a = 0.9 (1000 particles): on the way in and through pericentre the star's centre of mass
    stays on its centre's geodesic to 0.05 R_* (measured 0.009 R_* at pericentre around a = 0; the tidal field shifts
    it at second order in R_*/r), and after pericentre all its mass is still bound to itself (kinetic energy about its
    centre of mass + self-gravity + u < 0 for every particle; bound fraction > 0.99)."""
    setup_and_run("tde", [f"relaxed_dump={star_dump}", "npart=1000", "beta=0.5", "ecc=1", "spin=0.9", "ndumps=4"],
                  tmp_path)  # fmt: skip
    dumps = [read_dump(tmp_path / f"tde_{k:05d}.h5") for k in range(5)]
    hdr = dumps[0].header
    geo = _geodesic_positions(hdr, "kerr", 0.9, [d.time for d in dumps])
    radius = float(hdr["star_radius"])
    for d, x in zip(dumps[:3], geo[:3], strict=True):  # start, halfway in, pericentre
        p = d.particles
        com = (p.mass[:, None] * p.xyz).sum(axis=0) / p.mass.sum()
        assert np.linalg.norm(com - x) < 0.05 * radius, d.time
    p = dumps[-1].particles
    vcom = (p.mass[:, None] * p.vxyz).sum(axis=0) / p.mass.sum()
    e = 0.5 * np.sum((p.vxyz - vcom) ** 2, axis=1) + p.fluid["phi"] + p.fluid["u"]
    assert p.mass[e < 0].sum() / p.mass.sum() > 0.99


@pytest.mark.parametrize("selfgravity", [True, False])
def test_full_disruption_binds_half_and_freezes_the_tidal_spread(star_dump, tmp_path, selfgravity):
    """beta = 1, parabolic, a = 0 (1000 particles) to twice the time to pericentre: half the mass bound to the hole
    (0.45-0.55; measured 0.50 with self-gravity and without), and at pericentre the debris' rms specific energy
    spread is the frozen-in tidal one, the rms radial extent of an n = 1.5 star (0.32 R_*) times G M_BH/r_t^2, i.e.
    0.32 Delta-epsilon, to 25 % with self-gravity (measured 0.318) and within a factor 2 without (the mock
    disruption, whose star also expands under its own pressure: measured 0.425)."""
    from grsph.setups.tde import specific_energies

    settings = [f"relaxed_dump={star_dump}", "npart=1000", "beta=1", "ecc=1", "ndumps=4",
                f"selfgravity={'true' if selfgravity else 'false'}"]  # fmt: skip
    d, _ = setup_and_run("tde", settings, tmp_path)
    eps, m = specific_energies(d)
    assert 0.45 < m[eps < 0].sum() / m.sum() < 0.55
    peri = read_dump(tmp_path / "tde_00002.h5")
    assert peri.time == pytest.approx(float(peri.header["tde_tperi"]), rel=1e-6)
    eps, m = specific_energies(peri)
    rms = np.sqrt(np.average((eps - np.average(eps, weights=m)) ** 2, weights=m)) / float(
        peri.header["tde_deps"]
    )
    print(f"self-gravity {selfgravity}: rms spread at pericentre {rms:.3f} Delta-epsilon")
    if selfgravity:
        assert abs(rms / 0.32 - 1) < 0.25
    else:
        assert 0.5 < rms / 0.32 < 2
    # geodesic return times of the bound debris: later than Kepler's, by the first post-Newtonian order
    from grsph.setups.tde import fallback_rate, geodesic_return_times

    eps, m = specific_energies(d)
    eps = eps[eps < 0]
    excess = (geodesic_return_times(d, eps) / (2 * np.pi / (-2 * eps) ** 1.5) - 1) / (-2 * eps)
    assert np.all((excess > 1.0) & (excess < 3.5)), (excess.min(), excess.max())
    t, mdot = fallback_rate(d, geodesic=True)
    assert len(t) and np.all(mdot >= 0) and mdot.max() > 0


@pytest.mark.parametrize("spin", [0.99, -0.99])
def test_hard_cases_spinning_holes_inclined_kerr_schild(star_dump, tmp_path, spin):
    """A hard case: beta = 8, parabolic, inclined 60 deg to the equator of an a = +-0.99 hole in Kerr-Schild
    coordinates (1000 particles, pericentre 5.9M, to twice the time to it): no NaN, no cons2prim failure, and the
    total energy within 0.02 Delta-epsilon (measured 0.006 with Kerr-Schild metric steps a fifth of Boyer-Lindquist's)."""
    d, _ = setup_and_run("tde", [f"relaxed_dump={star_dump}", "npart=1000", "beta=8", "ecc=1", f"spin={spin}",
                                 "inclination=60", "metric=kerrschild", "r0=2", "ndumps=4"], tmp_path)  # fmt: skip
    f = d.particles.fluid
    assert all(np.all(np.isfinite(f[k])) for k in ("dens", "u", "pr", "en")) and np.all(
        np.isfinite(d.xyz)
    )
    ev = read_ev(tmp_path / "tde.ev")
    scale = float(d.header["star_mass"]) * float(d.header["tde_deps"])
    assert np.abs(ev["etot"] - ev["etot"][0]).max() < 0.02 * scale


def test_debris_through_the_kerr_schild_horizon_stays_physical(star_dump, tmp_path):
    """A hard case: beta = 11 parabolic around a = 0 in Kerr-Schild (pericentre 4.3M, just outside the marginally
    bound 4M): about 40 % of the gas falls through the horizon and is accreted at r = 1M inside it; the run stays
    finite, the rest mass is accounted for (live + accreted = the star's, to round-off), and the energy to 0.5
    Delta-epsilon of the star's, the accreted energy counted with the pdV work each removal takes from the live gas
    (step_sph.f90: add_removal_work; measured 0.28 against a work of about 3: without it the loss itself is the
    error; 0.67 when a particle stopped where it crossed the accretion radius; docs/theory.md)."""
    d, _ = setup_and_run("tde", [f"relaxed_dump={star_dump}", "npart=1000", "beta=11", "ecc=1",
                                 "metric=kerrschild", "r0=2", "ndumps=4"], tmp_path)  # fmt: skip
    f = d.particles.fluid
    live = d.particles.alive
    assert all(np.all(np.isfinite(f[k][live])) for k in ("dens", "u", "pr", "en"))
    ev = read_ev(tmp_path / "tde.ev")
    mstar = float(d.header["star_mass"])
    scale = mstar * float(d.header["tde_deps"])
    assert 0.2 < ev["macc"][-1] / mstar < 0.6
    assert abs(ev["mass"][-1] + ev["macc"][-1] - mstar) < 1e-12 * mstar
    assert np.abs(ev["etot"] - ev["etot"][0]).max() < 0.5 * scale
    energy, _, _ = energy_and_lorentz(d.particles)
    dead = ~live
    own = np.sum(d.particles.mass[dead] * energy[dead])  # the accreted gas's e alone
    print(
        f"energy {(ev['etot'][-1] - ev['etot'][0]) / scale:.3f}, removal work {(ev['eacc'][-1] - own) / scale:.3f} Delta-epsilon"
    )
    assert ev["eacc"][-1] - own > 6 * abs(ev["etot"][-1] - ev["etot"][0])


def test_every_key_of_the_scene_changed(tmp_path):
    """grsph-setup tde with every .setup key away from its default (an n = 3, gamma = 4/3 star of 0.5 M_sun and
    0.6 R_sun relaxed here, a 1e5 M_sun hole of spin -0.5 in Kerr-Schild, beta = 2, e = 0.5 from r0 = 1.2 r_t,
    30 deg inclined with its node at 45 deg, the quintic kernel, no self-gravity) sets up and runs: the header's
    orbit is the one solved for those elements, the star starts on its node at r0, the .in holds the choices."""
    settings = ["mstar=0.5", "rstar=0.6", "n=3", "gamma=1.3333333333333333", "npart=300", "mbh_msun=1e5",
                "spin=-0.5", "metric=kerrschild", "beta=2", "ecc=0.5", "inclination=30", "phi_node=45",
                "start=r0", "r0=1.2", "kernel=quintic", "hfact=1.0", "selfgravity=false", "tree_accuracy=0.3",
                "accradius=3", "C_force=0.1", "tmax=50", "ndumps=2"]  # fmt: skip
    d, _ = setup_and_run("tde", settings, tmp_path)
    h = d.header
    rp = float(h["tde_rt"]) / 2
    energy, angmom, q = kerr.orbit_constants(rp, 0.5, np.radians(30), -0.5)
    assert (h["tde_E"], h["tde_L"], h["tde_Q"]) == pytest.approx((energy, angmom, q), rel=1e-12)
    assert float(h["tde_r0"]) == pytest.approx(1.2 * float(h["tde_rt"]), rel=1e-12)
    x0 = np.asarray(h["tde_centre_x"])
    assert abs(x0[2]) < 1e-9 and np.degrees(np.arctan2(x0[1], x0[0])) == pytest.approx(
        45
        + np.degrees(
            np.arctan2(-0.5, float(h["tde_r0"]))
        )  # Kerr-Schild: phi_KS - phi = atan(a/r), abs=1e-6
    )
    values = d.params
    assert values["kernel"]["kernel"] == "quintic" and values["gravity"]["selfgravity"] is False
    assert values["accretion"]["accradius1"] == 3 and values["timestep"]["C_force"] == 0.1
    assert values["metric"] == {"metric": "kerrschild", "mass1": 1.0, "spin": -0.5}
    assert d.time == pytest.approx(50) and np.all(np.isfinite(d.particles.fluid["dens"]))


@pytest.mark.slow(
    reason="a 1e4-particle star relaxed (about 1.5 min) and disrupted (about 1.5 min) on 2 cores"
)
def test_full_disruption_at_1e4_particles(tmp_path):
    """beta = 1, parabolic, a = 0, 1e4 particles to twice the time to pericentre: half the mass bound (0.45-0.55;
    measured 0.500), the width of dM/d(epsilon), half the range holding the central 98 % of the mass, within
    1-1.5 Delta-epsilon (measured 1.14; 0.63 at pericentre, where the rms is the frozen-in 0.32: measured 0.325),
    and the total energy within 0.02 Delta-epsilon (measured 4e-4)."""
    from grsph.setups.tde import specific_energies

    d, _ = setup_and_run("tde", ["npart=10000", "beta=1", "ecc=1", "ndumps=4"], tmp_path)
    eps, m = specific_energies(d)
    deps = float(d.header["tde_deps"])
    x = (eps - (float(d.header["tde_E"]) - 1)) / deps
    order = np.argsort(x)
    cum = np.cumsum(m[order]) / m.sum()
    lo, hi = x[order][np.searchsorted(cum, [0.01, 0.99])]
    assert 0.45 < m[eps < 0].sum() / m.sum() < 0.55
    assert 1.0 < (hi - lo) / 2 < 1.5
    ev = read_ev(tmp_path / "tde.ev")
    assert np.abs(ev["etot"] - ev["etot"][0]).max() < 0.02 * float(d.header["star_mass"]) * deps
