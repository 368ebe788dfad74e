"""Individual (block) timesteps (integrate/block_steps.f90): the bin rules, the global step as the
one-bin case, shock tubes and a blast into cold gas against global steps, the limiter, and
restarts from a dump or a synchronisation point bitwise.

Margins: individual steps change the dissipation of a shock only through the step each particle
takes (each within a factor 2 below its own Courant step, where the global run takes the
smallest of all), so L1 errors move by a few per cent at most (measured 0.2-1.5 %, bound 3 %).
"""

from __future__ import annotations

import numpy as np
import pytest
from grsph.setups import shocktube

from grsph import core, params, scene
from grsph.dump import Dump, latest_dump, read_dump
from grsph.evfile import read_ev
from grsph.run import HydroStepper, configure_core, run

BLAST = ["npartx=16", "tmax=0.15", "ndumps=1"]


def _run(tmp_path, name, settings, **timestep):
    """Set up scene ``name`` in tmp_path, set &timestep keys, run it; (last dump, RunResult, .ev)."""
    files = scene.setup(name, settings, tmp_path)
    values = params.read(files.infile, params.RUN_SCHEMA)
    values["timestep"].update(timestep)
    params.write(files.infile, values, params.RUN_SCHEMA, "test")
    result = run(files.infile, progress=False)
    return read_dump(latest_dump(tmp_path / name)), result, read_ev(tmp_path / f"{name}.ev")


def test_bins_follow_the_grid_rules():
    """A step's bin is the smallest b with dtmax/2^b <= dt; a shorter step is taken at once, a longer
    one only where the tick is a grid point of its bin, so every step begins on its own grid."""
    dtmax = 1.0
    dt = np.array([2.0, 1.0, 0.99, 0.5, 0.26, 0.25, 1e-12])
    bins, _ = core.timestep_bins(dt, dtmax, np.zeros(7), np.zeros(7), np.zeros(7))
    assert bins.tolist() == [0, 0, 1, 1, 2, 2, core.BIN_MAX + 1]
    rng = np.random.default_rng(3)
    bold = rng.integers(0, 12, 4000)
    tick = rng.integers(1, 2**12, 4000) * 2 ** (core.BIN_MAX - bold)  # where a bin-bold step ends
    bwant = rng.integers(0, 12, 4000)
    _, bnext = core.timestep_bins(np.ones(4000), dtmax, bold, bwant, tick)
    shorter = bwant >= bold
    assert (bnext[shorter] == bwant[shorter]).all()
    assert (bnext >= bwant).all() and (bnext <= np.maximum(bold, bwant)).all()
    assert (tick % 2 ** (core.BIN_MAX - bnext) == 0).all()  # on the grid of its new bin
    longest = bnext[~shorter] - 1  # one bin longer would leave the grid (or is not asked for)
    off_grid = tick[~shorter] % 2 ** (core.BIN_MAX - np.maximum(longest, 0)) != 0
    assert (off_grid | (bnext[~shorter] == bwant[~shorter])).all()


def test_one_bin_is_the_global_step(tmp_path):
    """With every particle in one bin (dtfixed = tmax/1024) individual steps are the global step:
    MM1 (nx = 100) agrees to round-off (measured 3e-14 relative; bound 1e-12)."""
    dtfixed = 0.4 / 1024
    settings = ["preset=mm1", "nx=100", "ndumps=1"]
    glob, rg, _ = _run(tmp_path / "g", "shocktube", settings, dtfixed=dtfixed)
    ind, ri, _ = _run(tmp_path / "i", "shocktube", settings, dtfixed=dtfixed, ind_timesteps=True)
    assert rg.steps_this_run == ri.steps_this_run
    for a, b in ((glob.pxyz, ind.pxyz), (glob.xyz, ind.xyz)):
        assert np.abs(a - b).max() < 1e-12 * np.abs(a).max()
    for key in ("en", "rhostar"):
        a, b = glob.particles.fluid[key], ind.particles.fluid[key]
        assert np.abs(a - b).max() < 1e-12 * np.abs(a).max()


@pytest.mark.parametrize(
    "preset, measured", [("mm1", (0.1529, 0.1533)), ("sod_nr", (0.00807, 0.00804))]
)
def test_shock_tubes_match_global_steps(tmp_path, preset, measured):
    """MM1 and the Newtonian Sod problem at nx = 200 with individual steps (bins spread over 3 or more):
    L1 errors of rho, v, P within 3 % of the global-step run's (measured L1(rho) in the parameter)."""
    settings = [f"preset={preset}", "nx=200", "ndumps=1"]
    errs = {}
    for ind in (False, True):
        d, _, _ = _run(tmp_path / str(ind), "shocktube", settings, ind_timesteps=ind)
        errs[ind] = shocktube.l1_errors(d)
        live = d.particles.alive & (d.itype == 1)
        ibin = d.particles.fluid["ibin"][live]
    assert ibin.max() - ibin.min() >= 2  # the particles did take steps of their own
    for key in ("rho", "v", "p"):
        if errs[False][key] > 1e-6:  # sod_nr: P is ~1e-5 and its L1 error below 1e-6
            assert abs(errs[True][key] / errs[False][key] - 1) < 0.03, (key, errs)
    assert errs[True]["rho"] == pytest.approx(measured[1], rel=0.03)


def test_blast_into_cold_gas_needs_the_limiter(tmp_path):
    """LP19's 3D blast (P = 100 into P = 0 gas, 16^3, one interval of 0.15): with individual steps and the limiter
    the shock radius matches the global run's to 0.2 % and the density to 0.2 % (L1), energy is conserved to 2e-3
    (measured 1.2e-3; global steps 1.1e-4) and it takes under half the particle-updates (measured 40 %; the .ev
    shows the mean number updated per substep); without
    the limiter the cold gas, on the longest step, lets the blast through and the run breaks down (a negative
    entropy at t = 0.145, Saitoh & Makino's failure)."""
    glob, rg, ev_glob = _run(tmp_path / "g", "blastwave", BLAST)
    ind, ri, ev = _run(tmp_path / "i", "blastwave", BLAST, ind_timesteps=True)
    # the .ev's activity: every particle in every global step, fewer per substep with individual ones
    assert (
        ev_glob["nactive"][-1] == ev_glob["nalive"][-1]
        and ev["intsteps"][-1] > ev_glob["intsteps"][-1]
    )
    assert 0 < ev["nactive"][-1] < 0.5 * ev["nalive"][-1]

    def shock_radius(d):
        rho = d.particles.fluid["dens"]
        top = rho > np.quantile(rho, 0.98)
        return np.average(np.linalg.norm(d.xyz[top], axis=1), weights=rho[top])

    assert shock_radius(ind) == pytest.approx(shock_radius(glob), rel=2e-3)
    rho_g, rho_i = glob.particles.fluid["dens"], ind.particles.fluid["dens"]
    assert np.mean(np.abs(rho_i - rho_g)) < 2e-3 * np.mean(rho_g)
    assert abs(ev["etot"][-1] / ev["etot"][0] - 1) < 2e-3
    assert ri.steps_this_run < 0.5 * rg.steps_this_run
    assert ev["ibinmax"][-1] > ev["ibinmin"][-1]
    with pytest.raises(core.GrsphError, match="entropy=-"):
        _run(tmp_path / "n", "blastwave", BLAST, ind_timesteps=True, limiter=False)


def test_restart_from_any_dump_is_bitwise_with_individual_steps(tmp_path):
    """A blast run with individual steps (12^3, four intervals) continued from dump 2 ends in exactly
    the state and .ev of the uninterrupted run: the bins and their grid are in the dumps."""
    settings = ["npartx=12", "tmax=0.1", "ndumps=4"]
    straight, _, _ = _run(tmp_path, "blastwave", settings, ind_timesteps=True)
    ev_straight = (tmp_path / "blastwave.ev").read_text()
    (tmp_path / "blastwave_00004.h5").unlink()
    run(tmp_path / "blastwave.in", restart_from=tmp_path / "blastwave_00002.h5", progress=False)
    again = read_dump(tmp_path / "blastwave_00004.h5")
    for name in ("xyz", "pxyz", "vxyz", "h"):
        np.testing.assert_array_equal(getattr(again, name), getattr(straight, name))
    for name, arr in straight.particles.fluid.items():
        np.testing.assert_array_equal(again.particles.fluid[name], arr, err_msg=name)
    assert (tmp_path / "blastwave.ev").read_text() == ev_straight


def test_stop_at_a_synchronisation_point_resumes_bitwise(tmp_path):
    """An interval stopped by the interrupt flag ends at the first synchronisation point inside it (every
    particle's step over), and a stepper built from the state and header there finishes the interval in exactly
    the state of the uninterrupted one."""
    files = scene.setup("blastwave", ["npartx=12", "tmax=0.1", "ndumps=1"], tmp_path)
    values = params.read(files.infile, params.RUN_SCHEMA)
    values["timestep"]["ind_timesteps"] = True
    start = read_dump(files.dumpfile)
    configure_core(values, start.header)

    def stepper(dump):
        return HydroStepper(dump, values), dump.particles

    whole, p_whole = stepper(read_dump(files.dumpfile))
    whole.advance(0.0, 0.1)
    first, p = stepper(read_dump(files.dumpfile))
    stop = core.no_interrupt()
    stop[0] = 1
    with pytest.raises(core.Interrupted) as info:
        first.advance(0.0, 0.1, stop)
    t_stop = info.value.time
    assert 0 < t_stop < 0.1 and 0 < first.bins_tick < core.TICKS
    header = {**start.header, **first.header(), "time": t_stop}
    rest, p_rest = stepper(Dump(header, p, values))
    rest.advance(t_stop, 0.1)
    np.testing.assert_array_equal(p_rest.xyz, p_whole.xyz)
    np.testing.assert_array_equal(p_rest.pxyz, p_whole.pxyz)
    np.testing.assert_array_equal(p_rest.fluid["en"], p_whole.fluid["en"])


def test_michel_flow_with_injection_matches_global_steps(tmp_path):
    """The Michel flow with injection (nfreq = 7, Boyer-Lindquist, to t = 20M; the inflow updated at quarters of
    the injection interval): L1 errors of rho, v_r, u no more than 3 % above the global run's (measured 2-6 % below)
    and the accretion rate over the second half equal to 1e-3 (measured equal to 5 digits)."""
    from grsph.setups import bondi as bondi_scene

    settings = ["solution=michel", "nfreq=7", "tmax=20", "ndumps=2"]
    errs, mdot = {}, {}
    for ind in (False, True):
        d, _, ev = _run(tmp_path / str(ind), "bondi", settings, ind_timesteps=ind)
        errs[ind] = bondi_scene.l1_errors(d)
        mdot[ind] = (ev["macc"][2] - ev["macc"][1]) / (ev["time"][2] - ev["time"][1])
    assert ev["ibinmax"][-1] > ev["ibinmin"][-1]
    for key in ("rho", "v", "u"):
        assert errs[True][key] < 1.03 * errs[False][key], (key, errs)
    assert mdot[True] == pytest.approx(mdot[False], rel=1e-3)


@pytest.mark.parametrize("metric", ["schwarzschild", "kerrschild"])
def test_bondi_energy_with_accreted_gas_is_conserved(tmp_path, metric):
    """The Bondi shell (4M-12M, 3000 particles, to t = 10) with individual steps: sum m e with the accreted energy
    constant to 2e-5, as with global steps (measured BL 6.1e-6, KS 9.8e-6; the global runs' 4.8e-6, 8.2e-6)."""
    settings = ["rin=4", "rout=12", "npart=3000", "tmax=10", "ndumps=5", f"metric={metric}"]
    _, _, ev = _run(tmp_path, "bondi", settings, ind_timesteps=True)
    assert ev["macc"][-1] > 0.02 * ev["mass"][0]
    assert np.abs(ev["etot"] / ev["etot"][0] - 1).max() < 2e-5


def test_torus_matches_global_steps(tmp_path):
    """The FM torus (5000 particles, reconstructed viscosity, Kerr BL, 0.2 orbit at r_max): with individual steps
    (bins over 3 levels) the density maximum and the profile error from FM within 0.003 of the global run's
    (measured 0.0004, 0.0002), energy and angular momentum conserved to 1e-5 (measured 1.1e-6, 4.4e-6; global
    3e-7, 3e-13, bound 1e-9: pair forces at unequal times are not exactly antisymmetric), in 64 % of the
    particle-updates."""
    from grsph.setups import torus as torus_scene

    settings = ["npart=5000", "norbits=0.2", "ndumps=2", "kernel=cubic", "nrelax=0"]
    runs = {
        ind: _run(tmp_path / str(ind), "torus", settings, ind_timesteps=ind)
        for ind in (False, True)
    }
    (glob, rg, _), (ind, ri, ev) = runs[False], runs[True]
    first = read_dump(tmp_path / "True" / "torus_00000.h5")
    dmax = {
        k: torus_scene.density_maximum(d) / torus_scene.density_maximum(first)
        for k, (d, _, _) in runs.items()
    }
    assert abs(dmax[True] - dmax[False]) < 3e-3
    assert abs(torus_scene.profile_error(ind) - torus_scene.profile_error(glob)) < 3e-3
    for column in ("etot", "angmomz"):
        assert np.abs(ev[column] / ev[column][0] - 1).max() < 1e-5
    ev_glob = runs[False][2]
    assert (
        np.abs(ev_glob["angmomz"] / ev_glob["angmomz"][0] - 1).max() < 1e-9
    )  # pairwise, simultaneous
    assert ri.steps_this_run < 0.7 * rg.steps_this_run
