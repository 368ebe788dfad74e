"""Test-particle dynamics against exact GR results, and the integrator's order.

Error scales used in the tolerances: the default step takes 400 steps per local orbit
(C_force = 0.25), so the leapfrog's phase error per orbit is of order (2 pi/400)^2 = 2.5e-4
and the 4th-order (Yoshida) step's (2 pi/400)^4 = 6e-8, times constants of order 1-10.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import fit_sinusoid, observed_order, sample, state, unwrapped_azimuth

from grsph import core
from grsph.analytic import kerr
from grsph.analytic import schwarzschild as sw
from grsph.variants import METRICS

CIRCULAR = [
    ("schwarzschild", 0.0, True, 10.0),
    ("kerr", 0.9, True, 10.0),
    ("kerr", 0.9, False, 10.0),
    ("kerr", -0.9, True, 10.0),
    ("kerr", -0.9, False, 10.0),
    ("kerr", 0.9, True, 4.0),
    ("kerrschild", 0.9, True, 10.0),
    ("kerrschild", 0.9, False, 12.0),
]


def _setup(metric, spin, **integrator):
    core.set_metric(metric, 1.0, spin)
    core.set_integrator(accradius1=METRICS[metric].default_accradius(spin), **integrator)


@pytest.mark.parametrize(("metric", "spin", "prograde", "r"), CIRCULAR)
def test_circular_orbit_radius_and_period(metric, spin, prograde, r):
    """A circular orbit keeps its radius and returns to its start after 2 pi (r^3/2 +- a)."""
    _setup(metric, spin, iorder=4)
    om = float(kerr.omega_phi(r, spin, prograde))
    period = 2 * np.pi / abs(om)
    # co-rotating (prograde): 2 pi (r^3/2 + |a|); counter-rotating: 2 pi (r^3/2 - |a|), either sign of a
    assert period == pytest.approx(
        2 * np.pi * (r**1.5 + (abs(spin) if prograde else -abs(spin))), rel=1e-14
    )
    s = sample(*state(metric, spin, r, phdot=om), np.linspace(0, period, 201)[1:])
    # 4th order at 400 steps/orbit: radius and phase errors ~1e-8 (BL) to ~1e-6 (Kerr-Schild, larger constant)
    assert np.abs(s["r"][:, 0] / r - 1).max() < 1e-5
    phase = np.arctan2(s["x"][-1, 0, 1], s["x"][-1, 0, 0]) - np.arctan2(
        *state(metric, spin, r)[0][0, 1::-1]
    )
    assert abs(np.angle(np.exp(1j * phase))) / (2 * np.pi) < 1e-6  # relative period error


@pytest.mark.parametrize(
    ("metric", "spin", "prograde"),
    [
        ("schwarzschild", 0.0, True),
        ("kerr", 0.9, True),
        ("kerr", 0.9, False),
        ("kerrschild", 0.9, True),
    ],
)
def test_isco_separates_bound_from_plunging(metric, spin, prograde):
    """Nudged inward by 1e-4, a circular orbit at 1.03 r_isco stays bound 10 orbits; at 0.97 r_isco it plunges."""
    risco = kerr.r_isco(spin, prograde)
    _setup(metric, spin)
    for factor, bound in ((1.03, True), (0.97, False)):
        r = factor * risco
        om = float(kerr.omega_phi(r, spin, prograde))
        period = 2 * np.pi / abs(om)
        s = sample(
            *state(metric, spin, r, phdot=om * (1 - 1e-4)), np.arange(1, 1001) * period / 100
        )
        alive = s["alive"][:, 0]
        if bound:
            # linear epicycle of amplitude ~2e-4 r Omega^2/kappa^2 ~ 1e-2 r at this distance from the ISCO
            assert alive.all() and np.abs(s["r"][:, 0] / r - 1).max() < 0.05
        else:
            # kappa^2 < 0: the perturbation grows ~e^(1.1) per orbit and the particle is accreted
            assert not alive[-1]


def _phantom_precession(n_per_orbit: int, iorder: int) -> tuple[float, float]:
    """(numerical, exact) apsidal advance per radial period in degrees, PHANTOM's x0 = 90 orbit, dt = T_r/n."""
    core.set_metric("schwarzschild")
    xyz, vxyz, pxyz, h = (
        np.array([[90.0, 0, 0]]),
        np.array([[0, 0.0521157, 0]]),
        np.zeros((1, 3)),
        np.ones(1),
    )
    core.prim2cons_dust(xyz, vxyz, pxyz)
    energy, angmom = (1 - 2 / 90) / np.sqrt(1 - 2 / 90 - 0.0521157**2), pxyz[0, 1] * 90
    t_r = sw.radial_period(energy, angmom)
    core.set_integrator(dtfixed=t_r / n_per_orbit, iorder=iorder)
    # 1.25 radial periods, sampled every T_r/100 (a whole number of steps) to unwrap the azimuth
    s = sample(xyz, vxyz, pxyz, h, np.arange(1, 126) * t_r / 100)
    x, p, e = s["x"][-1, 0], s["p"][-1, 0], s["e"][-1, 0]
    # azimuth of the last apocentre from the osculating geodesic through the final state
    since = sw.azimuth_since_apocentre(np.linalg.norm(x), e, x[0] * p[1] - x[1] * p[0], inward=True)
    phi = unwrapped_azimuth(s["x"][:, 0])[-1] - since
    return np.degrees(phi - 2 * np.pi), np.degrees(sw.precession_per_orbit(energy, angmom))


def test_apsidal_precession_second_order():
    """Schwarzschild r_apo = 90, r_peri = 10: 82.3925 deg per radial period, error falling as dt^2."""
    ns = [1000, 2000, 4000, 8000]
    results = [_phantom_precession(n, 2) for n in ns]
    assert results[0][1] == pytest.approx(82.3925, abs=1e-4)
    errs = [abs(num - exact) for num, exact in results]
    assert 1.9 < observed_order(1 / np.array(ns), errs) < 2.1  # leapfrog: 2
    assert errs[-1] < 2e-3  # measured 1.06e-3 deg at T_r/8000


def test_apsidal_precession_fourth_order():
    """The Yoshida composition of the symmetric step shows order >= 3.8 on the same orbit."""
    ns = [500, 1000, 2000]
    errs = [abs(num - exact) for num, exact in (_phantom_precession(n, 4) for n in ns)]
    assert observed_order(1 / np.array(ns), errs) >= 3.8
    assert errs[-1] < 2e-4  # measured 6.4e-5 deg at T_r/2000


FREQUENCY_CASES = [
    ("kerr", 10.0, 0.5, True),
    ("kerr", 10.0, 0.9, True),
    ("kerr", 6.0, 0.9, True),
    ("kerr", 10.0, 0.9, False),
    ("kerr", 20.0, -0.5, True),
    ("schwarzschild", 8.0, 0.0, True),
]


@pytest.mark.parametrize(("metric", "r", "spin", "prograde"), FREQUENCY_CASES)
def test_epicyclic_and_vertical_frequencies(metric, r, spin, prograde):
    """Radially and vertically nudged circular orbits oscillate at kappa_r and Omega_theta (Okazaki et al. 1987)."""
    _setup(metric, spin, iorder=4)
    om = float(kerr.omega_phi(r, spin, prograde))
    kap = kerr.kappa_r(r, spin, prograde)
    times = np.arange(1, 501) * (2 * np.pi / kap) / 100  # 5 radial periods
    s = sample(*state(metric, spin, r, phdot=om * (1 + 1e-5)), times)
    w, r_mean = fit_sinusoid(times, s["r"][:, 0])
    # compare at the guiding-centre radius (the kick moves it by O(1e-5) r); amplitude effects O(1e-10)
    assert w == pytest.approx(kerr.kappa_r(r_mean, spin, prograde), rel=1e-5)
    omt = kerr.omega_theta(r, spin, prograde)
    times = np.arange(1, 501) * (2 * np.pi / omt) / 100
    s = sample(*state(metric, spin, r, th=np.pi / 2 - 1e-5, phdot=om), times)
    w, _ = fit_sinusoid(times, s["x"][:, 0, 2])
    assert w == pytest.approx(omt, rel=1e-5)  # measured <= 3e-7 at 4th order


def _nodal_frequencies(metric, spin, r, theta0, iorder):
    """(Omega_theta, Omega_phi) measured from the ascending-node crossings of an inclined circular orbit."""
    _setup(metric, spin, iorder=iorder)
    w_th, _ = kerr.spherical_orbit_frequencies(r, theta0, spin)
    energy, angmom, _ = kerr.spherical_orbit_constants(r, theta0, spin)
    dt, dphi = kerr.mino_rates(r, theta0, energy, angmom, spin)
    times = np.arange(1, 2001) * (2 * np.pi / w_th) / 200  # 10 polar periods
    s = sample(*state(metric, spin, r, th=theta0, phdot=dphi / dt), times)
    z, phi = s["x"][:, 0, 2], unwrapped_azimuth(s["x"][:, 0])
    up = np.nonzero((z[:-1] < 0) & (z[1:] >= 0))[0]
    frac = -z[up] / (
        z[up + 1] - z[up]
    )  # z and phi are odd/even about the node: linear interpolation error O(dt^3)
    t_node = times[up] + frac * (times[up + 1] - times[up])
    phi_node = phi[up] + frac * (phi[up + 1] - phi[up])
    k = np.arange(len(up))
    t_theta = np.polyfit(k, t_node, 1)[0]
    return (
        2 * np.pi / t_theta,
        np.polyfit(k, phi_node, 1)[0] / t_theta,
        np.abs(s["r"][:, 0] / r - 1).max(),
    )


@pytest.mark.parametrize(
    ("metric", "iorder", "tol"), [("kerr", 2, 2e-4), ("kerr", 4, 1e-6), ("kerrschild", 4, 5e-6)]
)
def test_lense_thirring_nodal_precession(metric, iorder, tol):
    """a = 1, r = 10, 45 deg inclined circular orbit: node advances at Omega_phi - Omega_theta (exact spherical orbit)."""
    r, theta0, spin = 10.0, np.radians(45.0), 1.0
    w_th_num, w_ph_num, rdev = _nodal_frequencies(metric, spin, r, theta0, iorder)
    w_th, w_ph = kerr.spherical_orbit_frequencies(r, theta0, spin)
    assert 2 * np.pi / (w_ph - w_th) == pytest.approx(
        3816.24, rel=1e-5
    )  # T_nod for a -> 1 (3819 at a = 0.999)
    # tol: phase error per orbit x (Omega/Omega_nod ~ 20); measured 4.6e-5 (2nd), 2.4e-8 and 4.5e-7 (4th)
    assert (w_ph_num - w_th_num) == pytest.approx(w_ph - w_th, rel=tol)
    assert (
        rdev < 50 * tol
    )  # the exact spherical-orbit start keeps r constant to the integration error


def test_kerr_and_kerrschild_give_the_same_frequencies():
    """One physical orbit, two coordinate systems: kappa_r, Omega_theta and Omega_phi agree (t_KS - t_BL is periodic)."""
    r, spin = 8.0, 0.9
    om = float(kerr.omega_phi(r, spin))
    found = {}
    for metric in ("kerr", "kerrschild"):
        _setup(metric, spin, iorder=4)
        times = np.arange(1, 801) * (2 * np.pi / om) / 100
        s = sample(*state(metric, spin, r, phdot=om * (1 + 1e-5)), times)
        w_r, _ = fit_sinusoid(times, s["r"][:, 0])
        w_phi = np.polyfit(times, unwrapped_azimuth(s["x"][:, 0]), 1)[0]
        s = sample(*state(metric, spin, r, th=np.pi / 2 - 1e-5, phdot=om), times)
        w_th, _ = fit_sinusoid(times, s["x"][:, 0, 2])
        found[metric] = np.array([w_r, w_th, w_phi])
    # each measured to ~1e-6 (4th order); the azimuth fit carries the epicycle, ~1e-5 relative
    np.testing.assert_allclose(found["kerr"], found["kerrschild"], rtol=2e-5)


@pytest.mark.parametrize("iorder", [2, 4])
def test_radial_infall_schwarzschild(iorder):
    """Infall from rest at r0 = 10 in BL coordinates follows t(r) of MTW 31.10 down to r = 2.2."""
    _setup("schwarzschild", 0.0, iorder=iorder)
    times = np.linspace(0, sw.infall_time_bl(2.2, 10.0), 400)[1:]
    s = sample(*state("schwarzschild", 0.0, 10.0), times)
    err = np.abs(sw.infall_time_bl(s["r"][:, 0], 10.0) - times).max()
    assert err < (
        1e-3 if iorder == 2 else 1e-6
    )  # measured 1.3e-4 and 2.4e-8 (400 steps per local orbit)


@pytest.mark.parametrize("spin", [0.0, 0.9])
def test_radial_infall_through_the_kerrschild_horizon(spin):
    """In Kerr-Schild a particle falls through r_+ in finite time with no NaN and is accreted at r = M."""
    _setup("kerrschild", spin)
    if spin == 0.0:
        times = np.linspace(0, sw.infall_time_ks(1.2, 10.0), 400)[1:]
        s = sample(*state("kerrschild", 0.0, 10.0), times)
        assert np.all(np.isfinite(s["x"])) and s["alive"].all()
        assert s["r"][:, 0].min() < 2.0 - 0.5  # well inside the horizon, still integrated
        # ingoing KS time, smooth through r = 2M (4th-order-free bound: measured 6e-5 at 2nd order)
        assert np.abs(sw.infall_time_ks(s["r"][:, 0], 10.0) - times).max() < 1e-3
    xyz, vxyz, pxyz, h = state("kerrschild", spin, 10.0)
    core.evolve_dust(0.0, 200.0, xyz, pxyz, vxyz, h)
    assert h[0] < 0 and core.metric_radius(xyz)[0][0] < 1.0 and np.all(np.isfinite(pxyz))


@pytest.mark.parametrize(
    ("metric", "kind", "iorder", "etol"),
    [
        ("kerr", "circular", 2, 1e-10),
        ("kerrschild", "circular", 2, 1e-8),
        ("kerr", "eccentric", 2, 1e-5),
        ("kerrschild", "eccentric", 2, 1e-4),
        ("kerrschild", "eccentric", 4, 1e-7),
    ],
)
def test_energy_and_angular_momentum_conserved_over_100_orbits(metric, kind, iorder, etol):
    """E = -p_t bounded (symplectic step, no drift) and L_z = x p_y - y p_x exact to round-off over 100 orbits."""
    spin = 0.9
    core.set_metric(metric, 1.0, spin)
    if kind == "circular":  # constant step; energy error O(dt^2) but bounded
        r = 10.0
        om = float(kerr.omega_phi(r, spin))
        st, period = state(metric, spin, r, phdot=om), 2 * np.pi / om
        core.set_integrator(iorder=iorder)
    else:  # rperi = 10, rapo = 30 with a fixed step (symplecticity needs it)
        energy, angmom = kerr.eccentric_equatorial_constants(10.0, 30.0, spin)
        dt, dphi = kerr.mino_rates(30.0, np.pi / 2, energy, angmom, spin)
        st, period = state(metric, spin, 30.0, phdot=dphi / dt), 2 * np.pi * 20.0**1.5
        core.set_integrator(dtfixed=period / 2000, iorder=iorder)
    s = sample(*st, np.arange(0, 101) * period)
    x, p, e = s["x"][:, 0], s["p"][:, 0], s["e"][:, 0]
    lz = x[:, 0] * p[:, 1] - x[:, 1] * p[:, 0]
    de = np.abs(e / e[0] - 1)
    assert de.max() < etol
    assert de[50:].max() < 2 * max(de[:50].max(), 1e-15)  # no secular drift
    # the step is a partitioned RK method: L_z (a p^T C x invariant) is conserved to round-off and ptol
    assert np.abs(lz / lz[0] - 1).max() < 1e-11


def test_minkowski_straight_lines_are_exact():
    """Without gravity a particle moves on a straight line at constant velocity, in one step per interval."""
    xyz, vxyz, pxyz, h = state("minkowski", 0.0, 5.0, th=1.0, ph=0.3)
    vxyz[:] = [0.3, -0.2, 0.5]
    core.prim2cons_dust(xyz, vxyz, pxyz)
    x0 = xyz.copy()
    n = core.evolve_dust(0.0, 100.0, xyz, pxyz, vxyz, h)
    assert n == 1
    np.testing.assert_allclose(xyz, x0 + 100.0 * np.array([[0.3, -0.2, 0.5]]), rtol=1e-15)


@pytest.mark.parametrize("iorder", [2, 4])
def test_kerr_schild_default_step_is_as_accurate_as_boyer_lindquist(iorder):
    """An eccentric Kerr orbit (a = 0.9, r_p = 8M, e = 0.5) at the default C_force: in Kerr-Schild coordinates (whose
    metric steps are 1/5, 1/3 of Boyer-Lindquist's for the leapfrog, the 4th-order step) the energy error over three
    radial periods is below 2.5 times Boyer-Lindquist's (measured 1.9, 0.32; 44 and 24 at equal steps) and the
    periapsis phase after one radial period is no worse (measured 0.29, 0.80 of it)."""
    spin, rp, ecc = 0.9, 8.0, 0.5
    energy, angmom, carter_q = kerr.orbit_constants(rp, ecc, 0.0, spin)
    ra = rp * (1 + ecc) / (1 - ecc)
    period, dphi = kerr.orbit_periods(energy, angmom, carter_q, spin, rp, ra)
    r0, th, ph, _, thd, phd = kerr.orbit_start(energy, angmom, carter_q, spin, ra * (1 - 1e-12))
    errors = {}
    for metric in ("kerr", "kerrschild"):
        _setup(metric, spin)
        core.set_integrator(iorder=iorder)
        s = sample(*state(metric, spin, r0, th, ph, 0.0, thd, phd), np.linspace(0, 3 * period, 301))
        e = s["e"][:, 0]
        turned = unwrapped_azimuth(s["x"][:, 0])[100] - unwrapped_azimuth(s["x"][:, 0])[0]
        errors[metric] = (np.abs(e / e[0] - 1).max(), abs(turned - dphi))
    assert errors["kerrschild"][0] < 2.5 * errors["kerr"][0], errors
    assert errors["kerrschild"][1] <= errors["kerr"][1], errors
