"""The user's workflow end to end: grsph-setup -> grsph-run -> dumps, .ev, restart, signals, plot."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from grsph import params, read_dump
from grsph.apps import cli
from grsph.evfile import read_ev, read_trajectory


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _setup(*settings):
    args = ["orbit"] + [a for s in settings for a in ("--set", s)]
    assert cli.setup_main(args) == 0


def test_setup_writes_three_files_and_list(in_tmp, capsys):
    """grsph-setup orbit writes orbit.setup, orbit_00000.h5 and orbit.in; --list names the scenes."""
    _setup()
    for name in ("orbit.setup", "orbit_00000.h5", "orbit.in"):
        assert (in_tmp / name).is_file()
    assert "! kind of orbit" in (in_tmp / "orbit.setup").read_text()
    assert cli.setup_main(["--list"]) == 0
    assert "orbit" in capsys.readouterr().out


def test_setup_file_edits_and_settings_take_effect(in_tmp):
    """Editing orbit.setup and re-running setup rebuilds from it; --set overrides and is written back."""
    _setup("spin=0.5", "orbit=circular", "r0=8.0,12.0")
    d = read_dump("orbit_00000.h5")
    assert d.header["spin"] == 0.5 and d.particles.n == 2
    text = (in_tmp / "orbit.setup").read_text().replace("spin = 0.5", "spin = -0.3")
    (in_tmp / "orbit.setup").write_text(text)
    _setup()
    d = read_dump("orbit_00000.h5")
    assert d.header["spin"] == -0.3 and d.particles.n == 2
    assert params.read("orbit.in", params.RUN_SCHEMA)["metric"]["spin"] == -0.3


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ("spn=0.5", "did you mean 'spin'"),
        ("orbit=elliptic", "expected one of"),
        ("r0=1.3", "photon orbit"),
        ("metric=schwarzschild", "has no spin"),
    ],
)
def test_setup_errors_are_clear_and_keep_files(in_tmp, capsys, setting, message):
    """A bad setting fails with a message naming the key, and leaves an existing .setup untouched."""
    _setup("spin=0.9")
    before = (in_tmp / "orbit.setup").read_text()
    assert (
        cli.setup_main(
            ["orbit", "--set", setting, "--set", "orbit=circular"]
            if "r0" in setting
            else ["orbit", "--set", setting]
        )
        == 1
    )
    assert message in capsys.readouterr().err
    assert (in_tmp / "orbit.setup").read_text() == before


def test_run_writes_dumps_and_ev(in_tmp):
    """grsph-run evolves to tmax: a .ev and a .traj row per output (dtmax), with E and L_z
    conserved, a full dump every nfulldump outputs, and the .traj rows equal to the dumps' state."""
    _setup("orbit=circular", "r0=10.0", "norbits=1.0", "ndumps=20", "nfulldump=10")
    assert cli.run_main(["orbit.in", "--quiet"]) == 0
    dumps = sorted(in_tmp.glob("orbit_*.h5"))
    assert [d.name for d in dumps] == ["orbit_00000.h5", "orbit_00010.h5", "orbit_00020.h5"]
    t, xyz, pxyz, h = read_trajectory("orbit.traj")
    assert len(t) == 21
    for k in (10, 20):
        d = read_dump(f"orbit_{k:05d}.h5")
        assert t[k] == d.time and np.array_equal(xyz[k], d.xyz) and np.array_equal(pxyz[k], d.pxyz)
        assert np.array_equal(h[k], d.h)
    last = read_dump(dumps[-1])
    assert last.time == pytest.approx(
        params.read("orbit.in", params.RUN_SCHEMA)["run"]["tmax"], rel=1e-14
    )
    ev = read_ev("orbit.ev")
    assert len(ev["time"]) == 21
    assert (
        np.abs(ev["etot"] / ev["etot"][0] - 1).max() < 1e-9
    )  # circular orbit, bounded leapfrog error
    assert np.abs(ev["angmomz"] / ev["angmomz"][0] - 1).max() < 1e-13


def test_restart_from_any_dump_is_bitwise(in_tmp):
    """A run continued from dump 7 ends in exactly the state of the uninterrupted run."""
    _setup("orbit=eccentric", "rperi=8.0", "rapo=20.0", "norbits=1.0", "ndumps=15", "nfulldump=1")
    assert cli.run_main(["orbit.in", "--quiet"]) == 0
    straight = read_dump("orbit_00015.h5")
    ev_straight = (in_tmp / "orbit.ev").read_text()
    os.remove("orbit_00015.h5")
    assert cli.run_main(["orbit.in", "--quiet", "--from", "orbit_00007.h5"]) == 0
    again = read_dump("orbit_00015.h5")
    for name in ("xyz", "vxyz", "pxyz", "h"):
        np.testing.assert_array_equal(getattr(again, name), getattr(straight, name))
    assert again.time == straight.time and again.header["nstep"] == straight.header["nstep"]
    assert (in_tmp / "orbit.ev").read_text() == ev_straight


def test_accretion_is_counted(in_tmp, capsys):
    """Radial infall: the particle is accreted, and .ev counts its mass and keeps the energy it
    carried; the run ends, with a message, at the first dump with nothing left, before tmax."""
    _setup("orbit=infall", "r0=6.0,8.0", "norbits=1.0")
    capsys.readouterr()
    assert cli.run_main(["orbit.in", "--quiet"]) == 0
    assert "no particle left at t = " in capsys.readouterr().err
    ev = read_ev("orbit.ev")
    assert ev["nalive"][0] == 2 and ev["nalive"][-1] == 0 and ev["nalive"][-2] > 0
    tmax = params.read("orbit.in", params.RUN_SCHEMA)["run"]["tmax"]
    assert ev["time"][-1] < tmax
    assert ev["macc"][-1] == pytest.approx(1.0)
    # frozen at accretion, so the total still holds all the energy; it changes only by the leapfrog's
    # O(dt^2) error, largest near the BL horizon (measured 4.5e-4 at 1.05 r_+ for a = 0.9, C_force = 0.25)
    assert ev["eacc"][-1] == ev["etot"][-1]
    assert ev["etot"][-1] == pytest.approx(ev["etot"][0], rel=1e-3)


def test_bad_run_file_is_reported(in_tmp, capsys):
    """An accretion radius inside the BL horizon is refused before the run starts, naming the key."""
    _setup("metric=kerr")
    text = (in_tmp / "orbit.in").read_text()
    start = text.index("accradius1 = ")
    end = text.index(" ", start + len("accradius1 = "))
    (in_tmp / "orbit.in").write_text(text[:start] + "accradius1 = 0.5" + text[end:])
    assert cli.run_main(["orbit.in", "--quiet"]) == 1
    assert "accradius1 = 0.5: must exceed the horizon" in capsys.readouterr().err


def test_sigterm_stops_with_a_final_dump(in_tmp):
    """SIGTERM ends a run cleanly: a message, a complete final dump, and a restart command."""
    _setup("orbit=circular", "r0=10.0", "norbits=20000.0", "ndumps=2", "nfulldump=1")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys; from grsph.apps.cli import run_main; "
            "sys.exit(run_main(['orbit.in', '--quiet']))",
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    while not list(in_tmp.glob("orbit_00002.h5")) and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert "stopped by SIGTERM" in err and "--from" in err
    last = sorted(in_tmp.glob("orbit_*.h5"))[-1]
    assert read_dump(last).time > 0
    assert not list(in_tmp.glob("*.tmp"))


def test_plot_writes_png(in_tmp):
    """grsph-plot draws the paths up to a dump into a PNG."""
    _setup("orbit=inclined", "r0=10.0", "norbits=1.0", "ndumps=20")
    assert cli.run_main(["orbit.in", "--quiet"]) == 0
    assert cli.plot_main(["orbit_00020.h5", "-o", "o.png"]) == 0
    assert (in_tmp / "o.png").stat().st_size > 10000


@pytest.mark.parametrize(
    ("direction", "lz_sign", "warned"), [("prograde", -1, []), ("retrograde", 1, [6.0, 8.0])]
)
def test_orbit_sense_follows_the_spin_and_isco_is_warned(
    in_tmp, capsys, direction, lz_sign, warned
):
    """spin = -0.9: prograde orbits have L_z < 0 (with the hole), retrograde L_z > 0; circular
    orbits inside the ISCO (8.717 retrograde) are set up with a warning naming it."""
    _setup("spin=-0.9", "orbit=circular", "r0=6.0,8.0,10.0", f"direction={direction}")
    err = capsys.readouterr().err
    d = read_dump("orbit_00000.h5")
    lz = d.xyz[:, 0] * d.pxyz[:, 1] - d.xyz[:, 1] * d.pxyz[:, 0]
    assert np.all(np.sign(lz) == lz_sign)
    warnings = [line for line in err.splitlines() if "warning:" in line]
    assert len(warnings) == len(warned)
    for r0, line in zip(warned, warnings, strict=True):
        assert f"r0 = {r0}: inside the ISCO r_isco = 8.71735" in line


def test_dump_header_follows_the_run_and_params_are_attributes(in_tmp):
    """A test-particle dump's header carries the run's gamma, ieos and hfact (the .in values, not
    placeholders), and the run parameters are attributes: a dump is 30 datasets, not 55."""
    import h5py

    _setup("orbit=circular", "r0=10.0", "norbits=0.1", "ndumps=10", "nfulldump=1")
    assert cli.run_main(["orbit.in", "--quiet"]) == 0
    values = params.read("orbit.in", params.RUN_SCHEMA)
    d = read_dump("orbit_00001.h5")
    assert d.header["gamma"] == values["eos"]["gamma"] and d.header["ieos"] == 11
    assert d.header["hfact"] == values["density"]["hfact"]
    assert d.params["timestep"]["C_force"] == values["timestep"]["C_force"]
    with h5py.File("orbit_00001.h5") as f:
        datasets = []
        f.visititems(
            lambda name, obj: datasets.append(name) if isinstance(obj, h5py.Dataset) else None
        )
    assert not [name for name in datasets if name.startswith("params/")]
    assert len(datasets) <= 30, datasets


def test_minkowski_scenes_are_in_code_units(in_tmp):
    """A flat-space scene's dump header has unit udist, umass, utime (code units, c = 1), a
    black-hole scene's the cgs units of GM/c^2 for its mass."""
    assert cli.setup_main(["sinewave", "--set", "nx=16"]) == 0
    hdr = read_dump("sinewave_00000.h5").header
    assert (hdr["udist"], hdr["umass"], hdr["utime"]) == (1.0, 1.0, 1.0)
    _setup("mbh=1.0")
    assert read_dump("orbit_00000.h5").header["udist"] == pytest.approx(1.477e5, rel=1e-3)


def test_blast_wave_is_drawn_against_radius(in_tmp, capsys):
    """grsph-plot of the 3D blast wave draws its profiles against r (the blast figure), and --exact
    says there is no exact solution rather than ignoring it."""
    from grsph.apps import plot

    assert (
        cli.setup_main(
            ["blastwave", "--set", "npartx=12", "--set", "tmax=0.01", "--set", "ndumps=1"]
        )
        == 0
    )
    assert cli.run_main(["blastwave.in", "--quiet"]) == 0
    calls = []
    drawn = plot.FIGURES["blast"]
    plot.FIGURES["blast"] = lambda *a: calls.append(a) or drawn(*a)
    try:
        assert cli.plot_main(["blastwave", "--exact", "-o", "b.png"]) == 0
    finally:
        plot.FIGURES["blast"] = drawn
    assert len(calls) == 1 and (in_tmp / "b.png").stat().st_size > 10000
    assert "no exact solution" in capsys.readouterr().err


def test_exact_note_names_scenes_without_an_exact_solution(in_tmp):
    """--exact draws the sound wave's exact solution (no note) and says so for the blast wave."""
    from grsph.apps.plot import exact_note

    assert cli.setup_main(["sinewave", "--set", "nx=16"]) == 0
    assert exact_note("sinewave_00000.h5") is None
    assert cli.setup_main(["blastwave", "--set", "npartx=8"]) == 0
    assert "blastwave scene has no exact solution" in exact_note("blastwave_00000.h5")
