"""The star scene: a polytrope relaxed into equilibrium under its own gravity, then evolved."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from grsph.setups import star

from grsph import params
from grsph.analytic.polytrope import PolytropicStar
from grsph.dump import latest_dump, read_dump
from grsph.evfile import read_ev
from grsph.params import ParamError
from grsph.run import run
from grsph.scene import setup

#: a small star (2000 particles, 200 relaxation iterations: about 5 s) shared by the tests
SMALL = ["npart=2000", "maxits=200"]


@pytest.fixture(scope="module")
def relaxed(tmp_path_factory):
    """The directory of a relaxed n = 1.5 star of 2000 particles (its .setup, dump and .in)."""
    directory = tmp_path_factory.mktemp("star")
    setup("star", [*SMALL, "ndyn=10", "ndumps=10"], directory)
    return directory


def _energies(d) -> tuple[float, float]:
    """(E_pot, E_th) of a dump: (1/2) sum m phi and sum m u."""
    p = d.particles
    m = p.mass
    return 0.5 * float(np.sum(m * p.fluid["phi"])), float(np.sum(m * p.fluid["u"]))


def test_star_units_and_header(relaxed):
    """1 M_sun, 1 R_sun in the units of a 1e6 M_sun hole: M = 1e-6, R = 0.4711 GM/c^2 (R_sun c^2/(G 1e6 M_sun)),
    t_dyn = sqrt(R^3/M); the header names the units in cgs and how the relaxation ended."""
    h = read_dump(relaxed / "star_00000.h5").header
    assert h["star_mass"] == pytest.approx(1e-6, rel=1e-12)
    assert h["star_radius"] == pytest.approx(0.4711, rel=1e-3)
    assert h["star_tdyn"] == pytest.approx(np.sqrt(h["star_radius"] ** 3 / 1e-6), rel=1e-12)
    assert h["umass"] == pytest.approx(1e6 * 1.9891e33, rel=1e-12)
    assert h["relax_iterations"] <= 200 and h["relax_ekin_epot"] > 0


def test_relaxed_star_matches_lane_emden(relaxed):
    """The relaxed n = 1.5 star of 2000 particles against Lane-Emden: RMS density error < 3 % of rho_c (measured
    2.1 %; PHANTOM's own test allows 4 % at 1000 particles), E_pot within 1 % of -(6/7) G M^2/R (measured 0.53 %
    less bound: SPH smooths the surface), E_th/|E_pot| = 1/2 within 0.3 % (the virial theorem; measured 0.05 %)."""
    d = read_dump(relaxed / "star_00000.h5")
    assert d.header["star_density_error"] < 0.03
    epot, eth = _energies(d)
    m, r = d.header["star_mass"], d.header["star_radius"]
    assert epot == pytest.approx(-6 / 7 * m**2 / r, rel=0.01)
    assert eth / abs(epot) == pytest.approx(0.5, rel=3e-3)


def test_relaxation_improves_a_random_star(tmp_path):
    """Particles placed at random (noisy: 28 % RMS density error of rho_c at 1000 particles) relax: after 100
    iterations the error is below a fifth of that and E_kin/|E_pot| below 1e-5 (measured: 3.2 % and 2.6e-6)."""
    setup("star", ["npart=1000", "lattice=random", "maxits=100"], tmp_path)
    h = read_dump(tmp_path / "star_00000.h5").header
    assert h["star_density_error"] < 0.2 * h["relax_error_before"]
    assert h["relax_ekin_epot"] < 1e-5


def test_relaxed_star_stays_in_equilibrium(relaxed, tmp_path):
    """The relaxed star alone for ten dynamical times: central density within 4 % (measured 2.3 %: the star
    breathes at the level its relaxation left, 2000 particles), the radii holding half and 90 % of the mass within
    1.5 % (0.4 %, 0.8 %), E_pot within 2 % (0.6 %), and the total energy sum m (e - 1) + E_pot within 2e-5 |E_pot|
    (measured 2.4e-6: the entropy, not the energy, is evolved)."""
    for f in relaxed.iterdir():
        shutil.copy(f, tmp_path)
    run(tmp_path / "star.in", progress=False)
    first = star.structure(read_dump(tmp_path / "star_00000.h5"))
    for k in range(1, 11):
        s = star.structure(read_dump(tmp_path / f"star_{k:05d}.h5"))
        assert s["rho_c"] == pytest.approx(first["rho_c"], rel=0.04)
        assert s["r50"] == pytest.approx(first["r50"], rel=0.015)
        assert s["r90"] == pytest.approx(first["r90"], rel=0.015)
    ev = read_ev(tmp_path / "star.ev")
    energy = ev["etot"] - ev["mass"]
    assert np.abs(energy - energy[0]).max() < 2e-5 * abs(ev["epot"][0])
    assert np.abs(ev["epot"] / ev["epot"][0] - 1).max() < 0.02


def _placed_and_run(relaxed, directory, metric: str):
    """The relaxed star (reused from its dump, not relaxed again) placed in ``metric`` (at rest
    at r = 1e4 M in a curved one) and run for two dynamical times: its last dump."""
    directory.mkdir()
    shutil.copy(relaxed / "star.setup", directory)
    again = [f"relaxed_dump={relaxed / 'star_00000.h5'}", f"metric={metric}", "ndyn=2", "ndumps=1"]
    files = setup("star", again, directory)
    run(files.infile, progress=False)
    return read_dump(latest_dump(directory / "star"))


@pytest.fixture(scope="module")
def flat_run(relaxed, tmp_path_factory):
    """The relaxed star run for two dynamical times in Minkowski."""
    return _placed_and_run(relaxed, tmp_path_factory.mktemp("flat") / "run", "minkowski")


@pytest.mark.parametrize("metric", ["kerrschild", "schwarzschild"])
def test_star_far_from_hole_behaves_as_in_flat_space(relaxed, flat_run, tmp_path, metric):
    """The relaxed star (reused from its dump) at rest at r = 1e4 M for two dynamical times: its central density
    and mass radii agree with the same star's in Minkowski to 2e-3 (measured 8e-4, 3.6e-4, 3.0e-4; the metric
    differs from flat by 2M/r = 2e-4, which shifts the phase of the star's breathing, and the tide is 1e-7 of the
    star's gravity), while its centre falls by (1/2)(M/r^2) t^2 to 1 % (measured 3e-4)."""
    d = _placed_and_run(relaxed, tmp_path / metric, metric)
    flat, curved = star.structure(flat_run), star.structure(d)
    for key in ("rho_c", "r50", "r90"):
        assert curved[key] == pytest.approx(flat[key], rel=2e-3), key
    fall = 1e4 - d.xyz[:, 0].mean()
    assert fall == pytest.approx(0.5 / 1e8 * d.time**2, rel=0.01)


def test_self_gravity_conserves_energy_and_momentum(relaxed, tmp_path):
    """Evolving the energy e instead of the entropy, the star's sum m e + E_pot is conserved to 5e-6 |E_pot| over two
    dynamical times (measured 1.4e-6: the tree's force is the gradient of its potential to 3e-4 only, and the step's
    error), its momentum stays below 1e-5 of the momentum scale M v_esc (measured
    2.7e-6: the tree's forces are not pairwise symmetric), and its angular momentum below 1e-6 of M R v_esc (measured
    1.5e-7, for the same reason)."""
    for f in relaxed.iterdir():
        shutil.copy(f, tmp_path)
    infile = tmp_path / "star.in"
    values = params.read(infile, params.RUN_SCHEMA)
    d = read_dump(tmp_path / "star_00000.h5")
    values["run"]["tmax"] = values["run"]["dtmax"] = 2 * d.header["star_tdyn"]
    values["cons2prim"]["ien_type"] = "energy"
    params.write(infile, values, params.RUN_SCHEMA, "energy-conserving star")
    # the dump was set up with the entropy: convert its energy variable the way a set-up would
    _set_energy_variable(tmp_path / "star_00000.h5", d)
    run(tmp_path / "star.in", progress=False)
    ev = read_ev(tmp_path / "star.ev")
    energy = ev["etot"] - ev["mass"]
    epot = abs(ev["epot"][0])
    assert np.abs(energy - energy[0]).max() < 5e-6 * epot
    m, r = d.header["star_mass"], d.header["star_radius"]
    vesc = np.sqrt(2 * m / r)
    assert ev["totmom"].max() < 1e-5 * m * vesc
    assert np.abs(ev["angmomz"]).max() < 1e-6 * m * r * vesc


def _set_energy_variable(path, d) -> None:
    from grsph import core
    from grsph.dump import Dump, write_dump

    p = d.particles
    f = p.fluid
    core.set_metric("minkowski")
    core.set_eos(2, float(d.header["gamma"]))
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], "energy", f["rhostar"], p.pxyz, f["en"])
    header = {**d.header, "ien_type": "energy"}
    header.pop("dtnext", None)
    write_dump(path, Dump(header, p, d.params))


def test_star_refuses_what_it_cannot_model(tmp_path):
    """A star so compact that Newtonian self-gravity fails (2GM/Rc^2 > 1e-2) and a star too close to the hole are
    refused, naming the key."""
    with pytest.raises(ParamError, match="too compact"):
        setup("star", ["npart=200", "munit_msun=1", "rstar=1e-5"], tmp_path)
    with pytest.raises(ParamError, match="r0"):
        setup("star", ["npart=200", "metric=schwarzschild", "r0=20", "rstar=10"], tmp_path)


def test_polytropic_star_structure():
    """PolytropicStar: K_n from rho_c and the structure constants (n = 1.5: K = 0.4242 G M^(1/3) R for M = R = 1,
    Chandrasekhar's table gives 0.42422), the mass coordinate inverts m(r), and for gamma = 1 + 1/n the entropy is K_n."""
    s = PolytropicStar(1.5, 1.0, 1.0, 5.0 / 3.0)
    assert s.polytropic_constant == pytest.approx(0.424217, rel=1e-5)
    assert s.central_density == pytest.approx(
        5.99071 * 3 / (4 * np.pi), rel=2e-6
    )  # rho_c/rho_mean, table 4
    r = np.array([0.1, 0.5, 0.9])
    m = s.mass * s.structure.mass_fraction(r * s.structure.xi1)
    np.testing.assert_allclose(s.radius_of_mass(m), r, rtol=1e-5)
    np.testing.assert_allclose(s.entropy_at_mass(m), s.polytropic_constant, rtol=1e-12)
    s3 = PolytropicStar(3.0, 1.0, 1.0, 5.0 / 3.0)
    k = s3.entropy_at_mass(np.array([0.2, 0.8]))
    assert k[1] > k[0]  # n = 3 structure of 5/3 gas: entropy rises outwards (convectively stable)


def test_relaxed_n3_star(tmp_path):
    """An n = 3 polytrope of gamma = 4/3 gas (2000 particles, 100 iterations; centrally condensed, rho_c = 54
    rho_mean, so its core has few particles): E_pot within 2 % of -(3/2) G M^2/R (measured 1.24 % less bound; 0.8 %
    at 5000 particles), E_th/|E_pot| = 1/(3(gamma - 1)) = 1 within 2 % (measured 1.2 %), RMS density error < 3 %
    of rho_c (measured 2.2 %; 1.25 % at 5000)."""
    setup("star", ["npart=2000", "n=3", "gamma=1.3333333333333333", "maxits=100"], tmp_path)
    d = read_dump(tmp_path / "star_00000.h5")
    epot, eth = _energies(d)
    m, r = d.header["star_mass"], d.header["star_radius"]
    assert epot == pytest.approx(-1.5 * m**2 / r, rel=0.02)
    assert eth / abs(epot) == pytest.approx(1.0, rel=0.02)
    assert d.header["star_density_error"] < 0.03


def test_relaxed_dump_must_be_the_star_described(relaxed, tmp_path):
    """Reusing a relaxed star whose mass differs from &star's, or with another kernel, is refused, naming the key."""
    dump = relaxed / "star_00000.h5"
    with pytest.raises(ParamError, match="star_mass"):
        setup("star", [f"relaxed_dump={dump}", "mstar=2.0"], tmp_path / "a")
    with pytest.raises(ParamError, match="relaxed with kernel = 'cubic'"):
        setup("star", [f"relaxed_dump={dump}", "kernel=quintic"], tmp_path / "b")


def test_self_gravity_needs_a_3d_isolated_fluid(tmp_path):
    """&gravity selfgravity = .true. in the .in of a 1D shock tube is refused before the run, naming the key."""
    files = setup("shocktube", ["nx=50"], tmp_path)
    values = params.read(files.infile, params.RUN_SCHEMA)
    values["gravity"]["selfgravity"] = True
    params.write(files.infile, values, params.RUN_SCHEMA, "shock tube with self-gravity")
    with pytest.raises(ParamError, match=r"selfgravity = \.true\. needs a 3D fluid"):
        run(files.infile, progress=False)


def test_star_from_the_command_line(tmp_path, monkeypatch, capsys):
    """grsph-setup star warns when the relaxation ends at maxits (naming E_kin/|E_pot| and the key to raise),
    and grsph-plot draws the star with the polytrope's density (--exact draws it: no note)."""
    from grsph.apps import cli, plot

    monkeypatch.chdir(tmp_path)
    assert cli.setup_main(["star", "--set", "npart=300", "--set", "maxits=5"]) == 0
    assert "stopped at maxits = 5" in capsys.readouterr().err
    assert plot.exact_note("star_00000.h5") is None
    assert cli.plot_main(["star_00000.h5", "--exact", "-o", "s.png"]) == 0
    assert (tmp_path / "s.png").stat().st_size > 10_000


def test_unrelaxed_star_has_its_state(tmp_path):
    """relax = .false.: the stretched star as placed, with its SPH density, the profile's entropy and its potential
    (E_pot within 3 % of -(6/7) G M^2/R at 300 particles, measured 1.9 %), and no relaxation entries in the header."""
    setup("star", ["npart=300", "relax=.false."], tmp_path)
    d = read_dump(tmp_path / "star_00000.h5")
    assert "relax_iterations" not in d.header
    epot, _ = _energies(d)
    m, r = d.header["star_mass"], d.header["star_radius"]
    assert epot == pytest.approx(-6 / 7 * m**2 / r, rel=0.03)
    np.testing.assert_allclose(d.particles.fluid["en"], d.particles.fluid["en"][0], rtol=1e-12)


def test_star_with_individual_timesteps_stays_in_equilibrium(relaxed, tmp_path):
    """The relaxed star with individual timesteps (self-gravity for the active particles from the whole tree) for
    ten dynamical times: the bounds of the global-step test above (measured: central density 2.3 %, r50 0.4 %, r90
    0.8 %, E_pot 0.6 %, energy 3.0e-6 |E_pot| against 2.4e-6 with global steps), in 77 % of the particle-updates."""
    for f in relaxed.iterdir():
        shutil.copy(f, tmp_path)
    infile = tmp_path / "star.in"
    values = params.read(infile, params.RUN_SCHEMA)
    values["timestep"]["ind_timesteps"] = True
    params.write(infile, values, params.RUN_SCHEMA, "star, individual timesteps")
    result = run(infile, progress=False)
    first = star.structure(read_dump(tmp_path / "star_00000.h5"))
    worst = {"rho_c": 0.0, "r50": 0.0, "r90": 0.0}
    for k in range(1, 11):
        s = star.structure(read_dump(tmp_path / f"star_{k:05d}.h5"))
        for key in worst:
            worst[key] = max(worst[key], abs(s[key] / first[key] - 1))
    ev = read_ev(tmp_path / "star.ev")
    energy = ev["etot"] - ev["mass"]
    de = np.abs(energy - energy[0]).max() / abs(ev["epot"][0])
    assert ev["ibinmax"][-1] > ev["ibinmin"][-1] and result.steps_this_run > 0
    assert worst["rho_c"] < 0.04 and worst["r50"] < 0.015 and worst["r90"] < 0.015
    assert de < 2e-5
    assert np.abs(ev["epot"] / ev["epot"][0] - 1).max() < 0.02
