"""The 3D relativistic blast wave (P = 100 in r < 0.125, P = 0 outside): a hard case that must stay physical."""

from __future__ import annotations

import numpy as np
import pytest

from grsph.evfile import read_ev
from grsph.scene import setup_and_run

NPX = 16


def test_blast_wave_stays_physical_and_symmetric(tmp_path):
    """16^3 particles to t = 0.1: no NaN, P >= 0, the cubic symmetry of the lattice kept to round-off (measured
    9e-15; bound 1e-10 allows growth), the shell at the same radius along the axes and the diagonals to within one
    particle spacing (measured 0.017 against 0.0625), and the Lorentz factor recorded in the .ev file."""
    d, _ = setup_and_run("blastwave", [f"npartx={NPX}", "ndumps=1", "tmax=0.1"], tmp_path)
    f = d.particles.fluid
    for name in ("dens", "pr", "u", "en"):
        assert np.all(np.isfinite(f[name])), name
    assert np.all(np.isfinite(d.xyz)) and np.all(np.isfinite(d.pxyz))
    assert f["pr"].min() >= 0
    rho = f["dens"]
    i, j, k = np.unravel_index(np.arange(NPX**3), (NPX, NPX, NPX))
    for partner in (
        (NPX - 1 - i, j, k),
        (j, i, k),
        (k, j, i),
        (NPX - 1 - i, NPX - 1 - j, NPX - 1 - k),
    ):
        mirror = np.ravel_multi_index(partner, (NPX, NPX, NPX))
        assert np.abs(rho[mirror] / rho - 1).max() < 1e-10
    r = np.linalg.norm(d.xyz, axis=1)
    unit = d.xyz / r[:, None]
    on_axis = np.abs(unit).max(axis=1) > 0.95
    on_diagonal = np.abs(np.abs(unit) - 1 / np.sqrt(3)).max(axis=1) < 0.08
    shell = [r[m][np.argmax(rho[m])] for m in (on_axis, on_diagonal)]
    assert abs(shell[0] - shell[1]) < 1.0 / NPX
    ev = read_ev(tmp_path / "blastwave.ev")
    assert (
        ev["lorentzmax"][0] == 1.0 and 1.2 < ev["lorentzmax"][-1] < 10
    )  # measured 1.40 at this resolution


def test_blast_near_a_spinning_hole_stays_physical(tmp_path):
    """A hard case: the blast at 10M from an a = 0.9 hole (Kerr-Schild, 12^3 particles, box of side 1 with free
    surfaces, to t = 10 while the box falls and the hot gas expands into vacuum at Lorentz factors ~36): no NaN, no
    negative pressure, no cons2prim failure; L_z conserved to 1e-10 (pairwise forces in an axisymmetric metric,
    measured 1e-12) and the worst drift of sum m e recorded (entropy form with shocks, not exact: measured 0.5 %)."""
    d, _ = setup_and_run(
        "blastwave",
        [
            "npartx=12",
            "metric=kerrschild",
            "spin=0.9",
            "centre=10.0,0.0,0.0",
            "tmax=10",
            "ndumps=4",
        ],
        tmp_path,
    )
    p = d.particles
    for name in ("dens", "pr", "u", "en"):
        assert np.all(np.isfinite(p.fluid[name])), name
    assert np.all(np.isfinite(p.xyz)) and p.fluid["pr"][p.alive].min() >= 0
    ev = read_ev(tmp_path / "blastwave.ev")
    assert np.abs(ev["angmomz"] - ev["angmomz"][0]).max() < 1e-10 * np.abs(ev["etot"][0])
    drift = np.abs(ev["etot"] / ev["etot"][0] - 1).max()
    print(f"worst |d(sum m e)|/E = {drift:.2e}, max Lorentz factor {ev['lorentzmax'].max():.1f}")
    assert drift < 0.02
    assert ev["lorentzmax"].max() > 5


def test_close_packed_lattice_is_periodic_fcc():
    """The close-packed lattice puts as many particles in the box as PHANTOM's set_unifdis (720, 1440 and 88320 for
    8, 10 and 40 along x: PHANTOM's srblast), and across the periodic box every particle has 12 nearest neighbours
    within 4 % of the spacing (face-centred cubic, the rows and layers stretched to fit; the 13th lies 40 % further)."""
    from scipy.spatial import cKDTree

    from grsph.lattice import close_packed_box, close_packed_counts

    assert [int(np.prod(close_packed_counts(n))) for n in (8, 10, 40)] == [720, 1440, 88320]
    x = close_packed_box(10, 1.0)
    assert np.all(np.abs(x) < 0.5)
    dist, _ = cKDTree(x + 0.5, boxsize=1.0).query(x + 0.5, k=14)
    assert np.abs(dist[:, 1:13] / 0.1 - 1).max() < 0.04
    assert dist[:, 13].min() > 1.3 * 0.1


def test_close_packed_blast_keeps_a_spherical_shell(tmp_path):
    """LP19's set-up at low resolution (close-packed lattice, 16 across, the edge smoothed over 0.1 spacings as
    PHANTOM's srblast) to t = 0.1: no NaN, P >= 0, and the shell's radius the same in 48 directions to 2 % (std over
    the cones; measured 1.1 %; at 40 across and t = 0.2, 0.14 %)."""
    from grsph.setups.blastwave import shell_radii

    d, _ = setup_and_run(
        "blastwave",
        ["npartx=16", "lattice=closepacked", "smoothfac=0.1", "ndumps=1", "tmax=0.1"],
        tmp_path,
    )
    f = d.particles.fluid
    assert np.all(np.isfinite(f["dens"])) and f["pr"].min() >= 0
    r = shell_radii(d.xyz, f["dens"], np.zeros(3))
    print(f"shell radius {r.mean():.4f}, spread {r.std() / r.mean():.2e}")
    assert r.std() / r.mean() < 0.02


@pytest.mark.slow(reason="88320 particles to t = 0.2: about 2.5 min on 2 cores")
def test_lp19_blast_wave_against_phantom(tmp_path):
    """LP19's blast at its size as PHANTOM's srblast sets it up (close-packed lattice 40 across, alphau = 0.1): at
    t = 0.2 the largest Lorentz factor is PHANTOM's 10.23 (run on this machine from the same set-up) to 5 % (measured
    10.25), and the shell lies at r = 0.356 +- 0.01 in all 48 directions to 0.5 % (measured 0.350 and 0.13 % with this
    run's single output interval, 0.356 and 0.14 % with ten; PHANTOM's 0.352, 0.14 %)."""
    from grsph.setups.blastwave import shell_radii

    d, _ = setup_and_run(
        "blastwave", ["lattice=closepacked", "smoothfac=0.1", "alphau=0.1", "ndumps=1"], tmp_path
    )
    v = np.linalg.norm(d.vxyz, axis=1)
    lorentz = 1 / np.sqrt(1 - v**2)
    assert d.particles.n == 88320 and abs(lorentz.max() / 10.23 - 1) < 0.05
    r = shell_radii(d.xyz, d.particles.fluid["dens"], np.zeros(3))
    assert abs(r.mean() - 0.356) < 0.01 and r.std() / r.mean() < 0.005
