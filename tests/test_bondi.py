"""SPH gas on the Schwarzschild metric (metric source term, sub-steps, accretion) against the
exact geodesic (pressureless, E = 1) Bondi inflow of grsph.analytic.bondi."""

from __future__ import annotations

import f90nml
import numpy as np
import pytest
from grsph.setups import bondi as scene

from grsph.analytic import bondi
from grsph.dump import latest_dump, read_dump, split_dump_name
from grsph.evfile import read_ev
from grsph.run import run
from grsph.scene import setup as scene_setup
from grsph.scene import setup_and_run

# a thick shell (4M-12M) so that particles more than 3h from both surfaces exist at these resolutions
SHELL = ["rin=4", "rout=12"]


def _run(tmp_path, *settings: str):
    return setup_and_run("bondi", [*SHELL, *settings], tmp_path)


def _profile_errors(d) -> tuple[float, float, float]:
    """(max |v_r/v_r,exact - 1| over live particles, mean |rho/rho_exact - 1| of the particles more than
    3h inside both surfaces of the shell, mean h)."""
    p = d.particles
    live = p.alive
    x = p.xyz[live]
    r = np.linalg.norm(x, axis=1)
    vr = np.einsum("ni,ni->n", p.vxyz[live], x) / r
    exact = bondi.geodesic(r, coords=d.header["metric"])
    h = p.h[live]
    inner = (r > r.min() + 3 * h) & (r < r.max() - 3 * h)
    assert inner.sum() > 500
    rho_err = np.abs(p.fluid["dens"][live][inner] / exact.rho[inner] - 1).mean()
    return float(np.abs(vr / exact.drdt - 1).max()), float(rho_err), float(h.mean())


def test_michel_solution_matches_reference_table():
    """The sonic-point solver reproduces the table of docs/theory.md (r_c = 8M, gamma 5/3) to its 7 printed digits."""
    k = bondi.michel_constants(8.0, 5.0 / 3.0)
    assert k.tc == pytest.approx(5.2173913e-2, rel=1e-7)
    assert k.c1 == pytest.approx(1.9067778e-1, rel=1e-7)
    assert k.c2 == pytest.approx(1.038279773, rel=1e-9)
    assert k.mdot == pytest.approx(2.39613, rel=1e-5)
    table = {  # r: (T, rho, -u^r, -dr/dt, rho*)
        3.0: (1.154055e-1, 3.920484e-2, 5.404032e-1, 2.277868e-1, 9.300988e-2),
        6.0: (6.538617e-2, 1.671972e-2, 3.167880e-1, 2.411425e-1, 2.196463e-2),
        10.0: (4.401061e-2, 9.232856e-3, 2.065209e-1, 1.799825e-1, 1.059424e-2),
        50.0: (1.566100e-2, 1.959878e-3, 3.891625e-2, 3.809994e-2, 2.001870e-3),
    }
    f = bondi.michel(np.array(list(table)), k)
    got = np.column_stack([f.u / 1.5, f.rho, -f.ur, -f.drdt, f.rhostar])
    np.testing.assert_allclose(got, np.array(list(table.values())), rtol=2e-6)


@pytest.mark.parametrize(
    ("gamma", "rcs"),
    [(5.0 / 3.0, (2.26, 2.5, 3.0, 4.0, 6.0, 8.0, 30.0)), (4.0 / 3.0, (3.01, 4.0, 8.0))],
)
def test_michel_sonic_point_is_a_critical_point_for_every_rc(gamma, rcs):
    """For every sonic radius above (3 gamma - 2)/(2 (gamma - 1)) M, down to 1 % above it, (r_c, T_c) is a critical
    point of Bernoulli's F(T, r) = (1 + (1+n) T)^2 (1 - 2M/r + C1^2/(r^4 T^2n)) - C2 (F = dF/dT = dF/dr = 0 to 1e-8
    of its terms' size, central differences of step 1e-5), and the accretion branch is continuous through it."""
    n = 1 / (gamma - 1)
    for rc in rcs:
        k = bondi.michel_constants(rc, gamma)

        def f(t, r, k=k):
            return (1 + (1 + n) * t) ** 2 * (1 - 2 / r + k.c1**2 / (r**4 * t ** (2 * n))) - k.c2

        dt, dr = 1e-5 * k.tc, 1e-5 * rc
        dfdt = (f(k.tc + dt, rc) - f(k.tc - dt, rc)) / (2 * dt) * k.tc
        dfdr = (f(k.tc, rc + dr) - f(k.tc, rc - dr)) / (2 * dr) * rc
        assert max(abs(f(k.tc, rc)), abs(dfdt), abs(dfdr)) < 1e-8 * k.c2, (rc, dfdt, dfdr)
        t_in, t_out = bondi.michel(np.array([rc * (1 - 1e-4), rc * (1 + 1e-4)]), k).u / n
        assert t_in > k.tc > t_out and (t_in - t_out) / k.tc < 1e-2, (rc, t_in, t_out)


def test_michel_refuses_sonic_radii_at_or_below_the_bound(tmp_path):
    """A sonic radius at or below (3 gamma - 2)/(2 (gamma - 1)) M has no transonic flow: the solver and the scene say so,
    naming the limit (2.25M for gamma = 5/3, 3M for gamma = 4/3)."""
    from grsph.params import ParamError
    from grsph.scene import setup

    assert bondi.min_sonic_radius(5.0 / 3.0) == pytest.approx(2.25)
    assert bondi.min_sonic_radius(4.0 / 3.0) == pytest.approx(3.0)
    with pytest.raises(ValueError, match=r"rc > .* = 2.25M"):
        bondi.michel_constants(2.25, 5.0 / 3.0)
    with pytest.raises(ParamError, match=r"&bondi rc = 2.9: .* gamma = 1.33333 .* = 3M"):
        setup("bondi", ["solution=michel", "rc=2.9", "gamma=1.3333333333333333"], tmp_path)


def test_kerr_schild_time_component_is_regular_at_the_horizon():
    """u^t of the geodesic inflow in Kerr-Schild coordinates is (1 - s^3)/(1 - s^2), s = sqrt(2M/r): finite at r = 2M."""
    r = np.array([2.0 + 1e-9, 3.0, 10.0])
    s = np.sqrt(2 / r)
    ut = bondi.geodesic(r, coords="kerrschild").ut
    np.testing.assert_allclose(ut, (1 + s + s * s) / (1 + s), rtol=1e-7)


def test_geodesic_shell_follows_the_exact_inflow(tmp_path):
    """Boyer-Lindquist, to t = 5 (inner surface 4M -> 2.6M): every particle's dr/dt within 2e-5 of the geodesic
    (metric sub-step error; measured 4e-6), and the SPH density inside the shell within 3 % (5000 particles,
    measured 2.5 %) and 2.2 % (15000, measured 1.9 %) of the exact profile, falling with resolution."""
    errs = []
    for npart in (5000, 15000):
        d, _ = _run(tmp_path / str(npart), f"npart={npart}", "tmax=5", "ndumps=1")
        errs.append(_profile_errors(d))
    (v1, rho1, h1), (v2, rho2, h2) = errs
    assert max(v1, v2) < 2e-5
    assert rho1 < 0.03 and rho2 < 0.022
    assert rho2 < rho1 and h2 < h1


@pytest.mark.parametrize("metric", ["schwarzschild", "kerrschild"])
def test_energy_with_accreted_gas_is_conserved(tmp_path, metric):
    """Accretion removes gas but its energy stays in the total (frozen at accretion): sum m e constant to 2e-5
    to t = 10 while 3 % (BL) or 28 % (KS) of the gas is accreted (measured 4e-6 and 2e-6); mass is accounted."""
    _run(tmp_path, "npart=3000", "tmax=10", "ndumps=5", f"metric={metric}")
    ev = read_ev(tmp_path / "bondi.ev")
    assert ev["macc"][-1] > 0.02 * ev["mass"][0]
    assert ev["mass"][-1] + ev["macc"][-1] == pytest.approx(ev["mass"][0], rel=1e-12)
    assert np.abs(ev["etot"] / ev["etot"][0] - 1).max() < 2e-5


def test_gas_crosses_the_kerr_schild_horizon(tmp_path):
    """In Kerr-Schild coordinates the gas falls through r = 2M on the exact inflow (dr/dt within 2e-5 inside the
    horizon too) with no cons2prim failure, until accreted at r = M."""
    d, _ = _run(tmp_path, "npart=3000", "metric=kerrschild", "tmax=4", "ndumps=1")
    p = d.particles
    r = np.linalg.norm(p.xyz[p.alive], axis=1)
    inside = r < 2.0
    assert inside.sum() > 10 and r.min() > 1.0
    vr = np.einsum("ni,ni->n", p.vxyz[p.alive], p.xyz[p.alive]) / r
    exact = bondi.geodesic(r, coords="kerrschild").drdt
    assert np.abs(vr / exact - 1).max() < 2e-5
    assert np.all(np.isfinite(p.fluid["u"])) and np.all(p.fluid["pr"] >= 0)


def test_geodesic_sphere_points():
    """The injection spheres: 10 n^2 + 2 distinct unit vectors, nearest-neighbour distances within 25 % of their mean."""
    from scipy.spatial import cKDTree

    from grsph.spheres import geodesic_sphere

    for nfreq in (1, 7, 14):
        pts = geodesic_sphere(nfreq)
        assert len(pts) == 10 * nfreq**2 + 2
        np.testing.assert_allclose(np.linalg.norm(pts, axis=1), 1.0, rtol=1e-14)
        d, _ = cKDTree(pts).query(pts, k=2)
        assert d[:, 1].max() < 1.25 * d[:, 1].mean() and d[:, 1].min() > 0.75 * d[:, 1].mean()


def test_michel_inflow_mass_and_injection():
    """The pre-filled Michel flow holds the exact rest mass between the accretion and injection radii (to one
    shell's mass), and a step across an injection time turns one boundary shell into gas and adds a new one
    outside, the boundary shells back on the exact solution."""
    from grsph import core
    from grsph.inject import MichelInflow
    from grsph.particles import ITYPE_BOUNDARY, ITYPE_GAS

    core.set_metric("schwarzschild")
    core.set_eos(2, 5.0 / 3.0)
    inflow = MichelInflow(nfreq=7, rmin=2.1)
    p = inflow.initial()
    nshell = len(inflow.directions)
    gas = p.itype == ITYPE_GAS
    r = np.linspace(2.1, inflow.rinj, 20001)
    exact_mass = np.trapezoid(4 * np.pi * r**2 * inflow.flow(r).rhostar, r)
    assert abs(gas.sum() * inflow.mass - exact_mass) < nshell * inflow.mass
    assert (p.itype == ITYPE_BOUNDARY).sum() == inflow.nboundary * nshell
    t = 1.01 * inflow.dt_inj
    added = inflow.update(p, 0.0, t)
    assert added == nshell and (p.itype == ITYPE_GAS).sum() == gas.sum() + nshell
    bnd = p.itype == ITYPE_BOUNDARY
    rb = np.linalg.norm(p.xyz[bnd], axis=1)
    assert bnd.sum() == inflow.nboundary * nshell and rb.min() > inflow.rinj
    vr = np.einsum("ni,ni->n", p.vxyz[bnd], p.xyz[bnd]) / rb
    np.testing.assert_allclose(vr, inflow.flow(rb).drdt, rtol=1e-12)
    k = inflow.shell_index(rb, t)
    np.testing.assert_allclose(rb, inflow.shell_radius(k, t), rtol=1e-12)


def test_michel_run_with_injection_restarts_bitwise(tmp_path):
    """A Michel run with injection (nfreq = 5, to t = 40, across the injection time 36M) restarted from its middle dump
    ends bit for bit where the uninterrupted run does: the inflow's state is all in the dump."""
    from grsph.dump import read_dump
    from grsph.run import run

    d, _ = setup_and_run("bondi", ["solution=michel", "nfreq=5", "tmax=40", "ndumps=2"], tmp_path)
    assert (
        d.particles.n > read_dump(tmp_path / "bondi_00000.h5").particles.n
    )  # shells were injected
    run(
        tmp_path / "bondi.in",
        restart_from=tmp_path / "bondi_00001.h5",
        progress=False,
        overwrite=True,
    )
    again = read_dump(tmp_path / "bondi_00002.h5").particles
    for name in ("xyz", "pxyz", "h", "itype"):
        np.testing.assert_array_equal(
            getattr(again, name), getattr(d.particles, name), err_msg=name
        )


@pytest.fixture(scope="module")
def michel_bl(tmp_path_factory):
    """The Michel flow (r_c = 8M, gamma 5/3) in Boyer-Lindquist coordinates, injected at 18.1M, to t = 20M at
    nfreq 7 and 10 (3.6e3 and 9.8e3 particles): {nfreq: (last dump, .ev)}, shared by the tests below."""
    runs = {}
    for nfreq in (7, 10):
        directory = tmp_path_factory.mktemp(f"michel{nfreq}")
        d, _ = setup_and_run(
            "bondi", ["solution=michel", f"nfreq={nfreq}", "tmax=20", "ndumps=2"], directory
        )
        runs[nfreq] = (d, read_ev(directory / "bondi.ev"))
    return runs


def _median_density_ratio(d, rmin: float, rmax: float) -> float:
    """Median rho/rho_exact of the live gas with rmin < r < rmax."""
    p = d.particles
    gas = p.alive & (p.itype == 1)
    r = np.linalg.norm(p.xyz[gas], axis=1)
    inside = (r > rmin) & (r < rmax)
    exact = scene.exact_solution(d.header, r[inside], d.time)
    return float(np.median(p.fluid["dens"][gas][inside] / exact.rho))


def test_michel_flow_with_injection_stays_on_the_exact_solution(michel_bl):
    """Michel flow in Boyer-Lindquist coordinates to t = 20M: L1 relative errors of rho, v_r and u over 3M-15M below
    the bounds at nfreq 7 and 10 (measured 3.0/7.4/2.0 % and 3.1/5.6/2.1 %, +20 %), that of v_r falling with
    resolution, and the accretion rate over 10M-20M within 10 % of the exact Mdot = 2.396. The rho and u errors
    sit at a floor that does not fall with resolution (and grows with time: 1.3 % at t = 5M, 1.6 % at 10M): the
    gas over 6M-15M drifts 1-2 % dense and slow in Kerr-Schild coordinates too. The flow starts on the exact
    solution: this measures how well SPH keeps it, not how it settles."""
    bounds = {7: {"rho": 0.036, "v": 0.089, "u": 0.024}, 10: {"rho": 0.037, "v": 0.067, "u": 0.025}}
    errs = {}
    for nfreq, bound in bounds.items():
        d, ev = michel_bl[nfreq]
        errs[nfreq] = scene.l1_errors(d)
        for key in bound:
            assert errs[nfreq][key] < bound[key], (nfreq, key, errs[nfreq][key])
        mdot = (ev["macc"][2] - ev["macc"][1]) / (ev["time"][2] - ev["time"][1])
        assert abs(mdot / bondi.michel_constants(8.0).mdot - 1) < 0.1
    assert errs[10]["v"] < errs[7]["v"]


def test_boyer_lindquist_michel_density_converges_all_the_way_in(michel_bl):
    """The lapse-weighted density sum (the default in Boyer-Lindquist coordinates) lets the Michel flow's density
    converge down to the accretion radius (2.1M): the median error of rho over 2.5M-3M falls from 22 % (nfreq 7)
    to 8 % (nfreq 10) and 5 % (nfreq 14, not run here), and over 3M-3.5M from 14 % to 0.6 % (0.7 %), the
    remainder the missing neighbours inside the accretion radius, within 3h of it. With the plain sum the
    same bins were 6 % low / 18 % high (nfreq 7), 12 % / 26 % high (10), 19 % / 14 % high (14): the
    bias of smoothing rho* = sqrt(-g) rho u^t, which diverges at the horizon."""
    err = {
        n: [abs(_median_density_ratio(michel_bl[n][0], *b) - 1) for b in ((2.5, 3.0), (3.0, 3.5))]
        for n in (7, 10)
    }
    assert err[7][0] < 0.3 and err[10][0] < 0.13 and err[10][0] < 0.6 * err[7][0], err
    assert err[7][1] < 0.18 and err[10][1] < 0.03 and err[10][1] < 0.3 * err[7][1], err


@pytest.mark.parametrize(("weight", "lo", "hi"), [("lapse", 0.97, 1.03), ("none", 1.15, 1.25)])
def test_lapse_weighted_density_sum_has_no_bias_near_the_horizon(tmp_path, weight, lo, hi):
    """The density sum of the exact Michel flow (nfreq 7, Boyer-Lindquist, h = 1.1M at 3.5M) after one step, before
    the flow can move: over 3.5M-4.5M the lapse-weighted sum is within 3 % of the exact rho (measured 0.975),
    the plain sum 15-25 % high (measured 1.186), the smoothing bias h^2 rho*''/rho* of the steep BL rho*."""
    files = scene_setup("bondi", ["solution=michel", "nfreq=7", "tmax=0.01", "ndumps=1"], tmp_path)
    nml = f90nml.read(files.infile)
    nml["density"]["weight"] = weight
    nml.write(files.infile, force=True)
    run(files.infile, progress=False)
    d = read_dump(latest_dump(tmp_path / "bondi"))
    assert lo < _median_density_ratio(d, 3.5, 4.5) < hi


def test_michel_flow_with_a_sonic_point_inside_6m(tmp_path):
    """A Michel flow with r_c = 4M (below the 6M the scene once refused; gamma 5/3 allows 2.25M), Kerr-Schild, nfreq = 7,
    to t = 20M: L1 relative errors over 3M-15M of rho and u below 0.055 and 0.036 (measured 0.0445, 0.0293, as at
    r_c = 8M) and of v_r below 0.2 (measured 0.16, twice the 8M flow's: the flow is subsonic out from 4M, where |v_r|
    is a small fraction of the sound speed and a percent of pressure noise is a large part of it), and the
    accretion rate over 10M-20M within 10 % of the exact one (measured +4 %)."""
    d, _ = setup_and_run(
        "bondi",
        ["solution=michel", "nfreq=7", "tmax=20", "ndumps=2", "rc=4", "metric=kerrschild"],
        tmp_path,
    )
    errs = scene.l1_errors(d)
    assert errs["rho"] < 0.055 and errs["u"] < 0.036 and errs["v"] < 0.2, errs
    ev = read_ev(tmp_path / "bondi.ev")
    mdot = (ev["macc"][2] - ev["macc"][1]) / (ev["time"][2] - ev["time"][1])
    assert abs(mdot / bondi.michel_constants(4.0).mdot - 1) < 0.1, mdot


def test_energy_form_keeps_the_entropy_of_the_boyer_lindquist_michel_flow(tmp_path):
    """The Michel flow is adiabatic: evolved in the energy form (nfreq 7, Boyer-Lindquist, to t = 20M) with the
    lapse-weighted density, whose grad alpha^2 terms enter de/dt, the entropy P/rho^gamma at 3M-3.5M stays within
    5 % of that at 12M-15M (measured 2.3 %; 0.5 % at 3.5M-4.5M; with the plain sum 12 % and 2.3 %)."""
    d, _ = setup_and_run(
        "bondi",
        ["solution=michel", "nfreq=7", "tmax=20", "ndumps=1", "ien_type=energy"],
        tmp_path,
    )
    p = d.particles
    gas = p.alive & (p.itype == 1)
    r = np.linalg.norm(p.xyz[gas], axis=1)
    entropy = p.fluid["pr"][gas] / p.fluid["dens"][gas] ** d.header["gamma"]
    outer = np.median(entropy[(r > 12) & (r < 15)])
    assert abs(np.median(entropy[(r > 3) & (r < 3.5)]) / outer - 1) < 0.05
    assert abs(np.median(entropy[(r > 3.5) & (r < 4.5)]) / outer - 1) < 0.015


def test_michel_flow_agrees_in_schwarzschild_and_kerr_schild(tmp_path, michel_bl):
    """The same Michel flow (nfreq = 7, t = 20M) in Boyer-Lindquist and Kerr-Schild coordinates: each within its bounds
    of the exact solution over 3M-15M, and the mean density in three radial bins over 5M-15M the same to 5 %
    (measured 2 %). In Kerr-Schild the gas crosses r = 2M without a cons2prim failure and is accreted at r = M."""
    runs = {"schwarzschild": michel_bl[7][0]}
    settings = ["solution=michel", "nfreq=7", "tmax=20", "ndumps=1", "metric=kerrschild"]
    runs["kerrschild"], _ = setup_and_run("bondi", settings, tmp_path)
    for metric, d in runs.items():
        errs = scene.l1_errors(d)
        assert errs["rho"] < 0.036 and errs["v"] < 0.094 and errs["u"] < 0.024, (metric, errs)
    edges = np.array([5.0, 7.0, 10.0, 15.0])
    means = []
    for d in runs.values():
        p = d.particles
        gas = p.alive & (p.itype == 1)
        r = np.linalg.norm(p.xyz[gas], axis=1)
        ibin = np.digitize(r, edges) - 1
        rho = p.fluid["dens"][gas]
        means.append(np.array([rho[ibin == b].mean() for b in range(len(edges) - 1)]))
    np.testing.assert_allclose(means[1], means[0], rtol=0.05)
    ks = runs["kerrschild"].particles
    r = np.linalg.norm(ks.xyz[ks.alive], axis=1)
    assert (r < 2.0).sum() > 10 and r.min() > 1.0


@pytest.mark.parametrize(
    "settings", [["solution=michel", "nfreq=5", "tmax=2"], ["npart=2000", "tmax=2"]]
)
def test_plot_draws_radial_profiles_with_the_exact_solution(tmp_path, monkeypatch, settings):
    """grsph-plot DUMP --exact on a bondi dump, Michel flow or the pressureless geodesic shell (u = 0), draws
    rho, dr/dt, u and rho* against r with the exact flow (PNG)."""
    from grsph.apps import cli

    setup_and_run("bondi", [*settings, "ndumps=1"], tmp_path)
    monkeypatch.chdir(tmp_path)
    assert cli.plot_main(["bondi_00001.h5", "--exact", "-o", "b.png"]) == 0
    assert (tmp_path / "b.png").stat().st_size > 20000


def test_plot_draws_the_accretion_rate(tmp_path, monkeypatch):
    """grsph-plot NAME --accretion draws the accreted mass, the accretion rate with the exact Michel Mdot and the
    energy drift from the .ev file (PNG)."""
    from grsph.apps import cli

    setup_and_run("bondi", ["solution=michel", "nfreq=5", "tmax=4", "ndumps=2"], tmp_path)
    monkeypatch.chdir(tmp_path)
    assert cli.plot_main(["bondi", "--accretion", "-o", "acc.png"]) == 0
    assert (tmp_path / "acc.png").stat().st_size > 20000


def test_shell_run_ends_when_all_is_accreted_and_plots_the_last_gas(tmp_path, monkeypatch, capsys):
    """The default shell (tmax = 2 free-fall times) is all accreted before tmax: the run ends there;
    grsph-plot of the run draws the last dump with gas (with a note), of the empty dump says so."""
    from grsph.apps import cli

    monkeypatch.chdir(tmp_path)
    assert cli.setup_main(["bondi", "--set", "npart=500", "--set", "ndumps=8"]) == 0
    assert cli.run_main(["bondi.in", "--quiet"]) == 0
    assert "no particle left at t = " in capsys.readouterr().err
    last = latest_dump(tmp_path / "bondi")
    d = read_dump(last)
    assert not d.particles.alive.any() and d.time < d.params["run"]["tmax"]
    assert cli.plot_main(["bondi", "--exact", "-o", "b.png"]) == 0
    assert (
        f"drawing the last dump with gas, bondi_{split_dump_name(last)[1] - 1:05d}.h5"
        in capsys.readouterr().err
    )
    assert cli.plot_main([str(last), "--exact"]) == 1
    assert "no gas particle left" in capsys.readouterr().err
