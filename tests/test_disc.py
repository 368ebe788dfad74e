"""The tilted thin disc around a Kerr hole (setups/disc.py, PHANTOM's grdisc): its set-up, and
Lense-Thirring precession of its rings against the exact nodal rate of test particles."""

from __future__ import annotations

import numpy as np
import pytest
from grsph.setups.disc import exact_nodal_rate, ring_axes

from grsph.analytic import kerr
from grsph.dump import read_dump
from grsph.scene import setup, setup_and_run

SMALL = ["npart=10000", "rout=40", "tilt=10", "tmax=100", "ndumps=1"]
EDGES = np.geomspace(4, 40, 11)


def test_disc_setup_has_its_mass_tilt_and_profile(tmp_path):
    """The set-up holds M_disc, every ring is tilted by the chosen angle to 0.2 deg with the twist of a turn about
    x (-90 deg), the surface density follows R^-p (1 - sqrt(rin/R)) within 5 % in the rings of 1000+ particles, and
    the untilted disc's gas turns about z at the Kerr circular-orbit rate to 1.5 % away from the inner edge (the
    pressure correction, of order (H/R)^2)."""
    files = setup("disc", ["npart=20000", "rout=40", "tilt=10"], tmp_path)
    d = read_dump(files.dumpfile)
    p = d.particles
    assert p.massoftype[0] * p.n == pytest.approx(10 / 1e6, rel=1e-12)
    rings = ring_axes(d, EDGES)
    assert np.abs(np.degrees(rings["tilt"]) - 10).max() < 0.2
    assert np.abs(np.degrees(rings["twist"]) + 90).max() < 0.5
    big = rings["count"] >= 1000
    shell_mass = rings["count"] * p.massoftype[0]
    from grsph.setups.disc import surface_density

    disc = {"rin": 4.0, "rout": 40.0, "rref": 4.0, "p_index": 1.5, "smooth": True}
    fine = np.geomspace(4, 40, 20001)
    cum = np.concatenate(
        [[0], np.cumsum(np.diff(fine) * 2 * np.pi * fine[1:] * surface_density(fine[1:], disc))]
    )
    expect = np.diff(np.interp(EDGES, fine, cum)) * (10 / 1e6) / cum[-1]
    assert np.abs(shell_mass[big] / expect[big] - 1).max() < 0.05
    flat = read_dump(setup("disc", ["npart=5000", "rout=40", "tilt=0"], tmp_path / "flat").dumpfile)
    from grsph import core

    core.set_metric("kerr", 1.0, 0.9)
    r, _ = core.metric_radius(flat.xyz)
    axis_distance = np.hypot(flat.xyz[:, 0], flat.xyz[:, 1])
    ratio = np.linalg.norm(flat.vxyz, axis=1) / (kerr.omega_phi(r, 0.9) * axis_distance)
    away = r > 8  # the inner edge, where Sigma falls to zero, is held up by its pressure
    assert np.abs(ratio[away] - 1).max() < 0.015 and np.all(np.abs(flat.vxyz[:, 2]) < 1e-12)


def test_rings_precess_at_the_test_particle_nodal_rate(tmp_path):
    """10^4 particles, a = 0.9, 10 deg tilt, to t = 100 M: each ring between 6 and 40 M has turned its twist by the
    exact nodal rate Omega_phi - Omega_theta of its particles times t to 15 % (measured 0.9-6.3 %: the rings are
    still nearly independent; the two innermost, at the disc's inner edge, lag (0.77, 0.93) and are left out), while
    the tilt stays within 0.5 deg."""
    d, _ = setup_and_run("disc", SMALL, tmp_path)
    start = ring_axes(read_dump(tmp_path / "disc_00000.h5"), EDGES)
    now = ring_axes(d, EDGES)
    turned = np.unwrap(now["twist"] - start["twist"])
    ratio = turned / (start["nodal"] * d.time)
    print("twist / exact:", np.round(ratio, 3))
    outer = start["r"] > 6
    assert np.abs(ratio[outer] - 1).max() < 0.15
    assert np.abs(np.degrees(now["tilt"] - start["tilt"]))[outer].max() < 0.5
    assert exact_nodal_rate(10.0, 0.9) == pytest.approx(
        2 * 0.9 / 10**3, rel=0.3
    )  # Lense-Thirring far out


def test_no_precession_around_a_hole_without_spin(tmp_path):
    """The same disc around a = 0 (spherically symmetric: no Lense-Thirring torque): by t = 100 M the tilt of every
    ring beyond 6 M is unchanged to 0.1 deg (measured 0.05) and its twist to 0.5 deg (measured 0.19, the noise of a
    ring's axis; around a = 0.9 the same rings turn by 0.2-30 deg, the outermost by about that noise)."""
    settings = [*SMALL, "spin=0.0"]
    d, _ = setup_and_run("disc", settings, tmp_path)
    start = ring_axes(read_dump(tmp_path / "disc_00000.h5"), EDGES)
    now = ring_axes(d, EDGES)
    outer = start["r"] > 6
    dtilt = np.abs(np.degrees(now["tilt"] - start["tilt"]))[outer]
    dtwist = np.abs(np.degrees(np.unwrap(now["twist"] - start["twist"])))[outer]
    print(f"largest change of tilt {dtilt.max():.3f} deg, of twist {dtwist.max():.3f} deg")
    assert dtilt.max() < 0.1 and dtwist.max() < 0.5
