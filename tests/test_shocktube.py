"""1D special-relativistic shock tubes against the exact Riemann solution.

Errors are L1 norms over -0.4 < x < 0.4 (away from the walls), weighted by particle volume
m/rho*. SPH with artificial viscosity smears each discontinuity over a few h, so L1 errors
fall as the first power of the particle spacing (observed 0.93-0.98 for MM1); the bounds are
the measured errors (docs/benchmarks.md) plus 20 %.
"""

from __future__ import annotations

import numpy as np
import pytest
from grsph.setups import shocktube

from grsph.scene import setup_and_run


def _l1(tmp_path, *settings) -> dict[str, float]:
    return shocktube.l1_errors(setup_and_run("shocktube", ["ndumps=1", *settings], tmp_path)[0])


MM1_BOUNDS = {
    200: {"rho": 0.184, "v": 0.028, "p": 0.100},
    400: {"rho": 0.095, "v": 0.0145, "p": 0.052},
}


def test_mm1_entropy_errors_and_convergence(tmp_path):
    """Marti & Mueller problem 1 (entropy form): L1 errors of rho, v, P below the bounds at nx = 200, 400, order > 0.85."""
    errs = {nx: _l1(tmp_path / str(nx), "preset=mm1", f"nx={nx}") for nx in (200, 400)}
    for nx, bounds in MM1_BOUNDS.items():
        for key, bound in bounds.items():
            assert errs[nx][key] < bound, (nx, key, errs[nx][key])
    for key in ("rho", "v", "p"):
        assert np.log2(errs[200][key] / errs[400][key]) > 0.85  # measured 0.96, 0.94, 0.96


def test_mm1_energy_form(tmp_path):
    """The energy form solves MM1 as well (measured L1(rho) = 0.158 at nx = 200, 3 % above the entropy form)."""
    errs = _l1(tmp_path, "preset=mm1", "nx=200", "ien_type=energy")
    assert errs["rho"] < 0.19 and errs["v"] < 0.029 and errs["p"] < 0.106


def test_mm2_blast_wave(tmp_path):
    """Marti & Mueller problem 2 (P ratio 1e5, shell Lorentz factor 3.59), entropy form, nx = 200: bounded L1 errors."""
    errs = _l1(tmp_path, "preset=mm2", "nx=200")
    # the shell (width 0.0106 at t = 0.4) spans only ~2 particles here; measured 0.144, 0.0120, 6.08
    assert errs["rho"] < 0.173 and errs["v"] < 0.0144 and errs["p"] < 7.3


def _energy_drift(tmp_path, *settings) -> tuple[dict[str, float], float]:
    """(L1 errors, relative change of the total energy) of a 1D tube run to its end."""
    from grsph.evfile import read_ev

    errs = _l1(tmp_path, *settings)
    etot = read_ev(tmp_path / "shocktube.ev")["etot"]
    return errs, float(etot[-1] / etot[0] - 1)


def test_mm2_energy_form(tmp_path):
    """MM2 (P ratio 1e5) in the energy form, nx = 200: L1 errors as the entropy form's (measured 0.1354, 0.0180, 5.70
    against 0.1355, 0.0180, 5.67; bounds +20 %) and the total energy conserved to 1e-5 (measured 4.8e-6; entropy form
    2.2e-5). The first half kick gives the cold gas beside the jump a momentum whose work its energy has not yet
    received (e^2 < 1 + p^2, no solution): there, and only there, the primitives come from the entropy and e is
    reset (cons2prim:dual_energy_primitive); those resets are the energy error left."""
    errs, drift = _energy_drift(tmp_path, "preset=mm2", "nx=200", "ien_type=energy")
    assert errs["rho"] < 0.163 and errs["v"] < 0.0216 and errs["p"] < 6.84, errs
    assert abs(drift) < 1e-5, drift


# to t = 0.2: the streams leave the fixed walls at the ends behind, and by then their tails are at
# |x| = 0.3, still outside the shocked region the errors are measured over
WALL_SHOCK = ["preset=custom", "rhol=1", "rhor=1", "tmax=0.2"]


def test_ultrarelativistic_wall_shock_converges_in_the_energy_form(tmp_path):
    """Cold streams colliding at v = +-0.99 (Gamma = 7.09; the planar shock reflection of Marti & Mueller 2003, Sec.
    6.2.3) to t = 0.2, energy form: L1(rho) falls at order > 0.85 from nx = 200 to 400 (measured 0.277 -> 0.131, order 1.08), is
    below the entropy form's (0.347 -> 0.201) and the total energy is conserved to 2e-6 (measured 7.3e-7, 3.7e-7; the
    entropy form gains 0.4 %): the post-shock density is (gamma Gamma + 1)/(gamma - 1) = 19.2."""
    streams = [*WALL_SHOCK, "pl=0.01", "pr=0.01", "vxl=0.99", "vxr=-0.99", "ien_type=energy"]
    runs = {nx: _energy_drift(tmp_path / str(nx), *streams, f"nx={nx}") for nx in (200, 400)}
    assert runs[400][0]["rho"] < 0.157, runs[400]
    assert np.log2(runs[200][0]["rho"] / runs[400][0]["rho"]) > 0.85
    assert all(abs(drift) < 2e-6 for _, drift in runs.values()), runs


def test_wall_shock_at_lorentz_224_needs_the_energy_form(tmp_path):
    """Streams at v = +-0.99999 (Gamma = 224, P/rho = 1e-4): in the energy form the shocked density 560.6 is reached
    with L1(rho) below 3.5 % of it at nx = 200 and 2 % at 400 (measured 2.8 %, 1.5 %) and the energy is conserved
    to 1e-10 (measured 7e-12); the entropy form, which conserves energy only to its truncation error, gains 94 % of
    it at nx = 200 and its L1(rho) is 67 % of the shocked density (asserted: more than 30 %)."""
    streams = [*WALL_SHOCK, "pl=1e-4", "pr=1e-4", "vxl=0.99999", "vxr=-0.99999"]
    rho2 = (5.0 / 3.0 / np.sqrt(1 - 0.99999**2) + 1) / (2.0 / 3.0)
    for nx, bound in ((200, 0.035), (400, 0.02)):
        errs, drift = _energy_drift(tmp_path / str(nx), *streams, f"nx={nx}", "ien_type=energy")
        assert errs["rho"] < bound * rho2 and abs(drift) < 1e-10, (nx, errs, drift)
    errs, drift = _energy_drift(tmp_path / "entropy", *streams, "nx=200")
    assert drift > 0.2 and errs["rho"] > 0.3 * rho2, (errs, drift)


@pytest.mark.slow(reason="MM2 at nx = 400 and 800 to t = 0.4: about a minute on 2 cores")
def test_mm2_converges(tmp_path):
    """MM2 at nx = 400 and 800 (about a minute): errors fall at first order once the shell is resolved."""
    errs = {nx: _l1(tmp_path / str(nx), "preset=mm2", f"nx={nx}") for nx in (400, 800)}
    for key in ("rho", "v", "p"):
        assert np.log2(errs[400][key] / errs[800][key]) > 0.85


def test_newtonian_limit_is_classical_sod(tmp_path):
    """With c_s ~ 1e-2 the SR code reproduces the classical Sod solution (gamma = 1.4), nx = 200."""
    d, _ = setup_and_run("shocktube", ["preset=sod_nr", "nx=200", "ndumps=1"], tmp_path)
    x = d.xyz[:, 0]
    m = (x > -0.4) & (x < 0.4) & (d.itype == 1)
    newton = shocktube.newtonian_solution(d.header, x[m], d.time)
    sr = shocktube.exact_solution(d.header, x[m], d.time)
    # the SR and Newtonian solutions differ by O(c_s^2) ~ 1e-4 relative: the comparison is meaningful
    assert np.abs(sr["rho"] - newton["rho"]).mean() < 1e-3
    f = d.particles.fluid
    vol = d.mass[m] / f["rhostar"][m]
    l1 = np.sum(np.abs(f["dens"][m] - newton["rho"]) * vol) / np.sum(vol)
    assert l1 < 0.0097  # measured 0.0081 (the jumps smeared over ~3 h)


def _profiles(tmp_path, *settings):
    d, _ = setup_and_run("shocktube", ["ndumps=1", *settings], tmp_path)
    x = d.xyz[:, 0]
    m = (x > -0.4) & (x < 0.4) & (d.itype == 1)
    f = d.particles.fluid
    return (
        d,
        x[m],
        {"rho": f["dens"][m], "v": d.vxyz[m, 0], "p": f["pr"][m]},
        d.mass[m] / f["rhostar"][m],
    )


def test_3d_slab_agrees_with_1d(tmp_path):
    """MM1 as a 3D slab periodic in y and z (5700 particles, nx = 25): its profiles differ from the 1D run's by
    less than the 1D run's own L1 error (measured ratios 0.71, 0.55, 0.91 for rho, v, P): at this coarse
    resolution the two discretisations agree better with each other than with the exact solution."""
    d1, x1, one, vol1 = _profiles(tmp_path / "1d", "preset=mm1", "nx=25")
    _d3, x3, three, vol3 = _profiles(tmp_path / "3d", "preset=mm1", "nx=25", "ndim=3")
    order = np.argsort(x1)
    exact1 = shocktube.exact_solution(d1.header, x1, d1.time)
    for key in ("rho", "v", "p"):
        err_1d = np.sum(np.abs(one[key] - exact1[key]) * vol1) / np.sum(vol1)
        diff = np.sum(
            np.abs(three[key] - np.interp(x3, x1[order], one[key][order])) * vol3
        ) / np.sum(vol3)
        assert diff < err_1d, (key, diff, err_1d)


def _plateau_and_transverse(
    tmp_path, lattice: str, hfact: float = 0.0
) -> tuple[float, float, float]:
    """Median rest-mass density on MM1's post-rarefaction plateau (0.04 < x < 0.13 at t = 0.2,
    exact 2.639), and the rms and largest transverse speed over |x| < 0.4, of a 3D slab (nx = 50,
    13k particles; hfact 0: the scene's)."""
    d, _ = setup_and_run(
        "shocktube",
        [
            "preset=mm1",
            "nx=50",
            "ndim=3",
            "tmax=0.2",
            "ndumps=1",
            f"lattice={lattice}",
            f"hfact={hfact}",
        ],
        tmp_path,
    )
    x, live = d.xyz[:, 0], d.itype == 1
    plateau = live & (x > 0.04) & (x < 0.13)
    inside = live & (np.abs(x) < 0.4)
    vperp2 = d.vxyz[inside, 1] ** 2 + d.vxyz[inside, 2] ** 2
    rho = float(np.median(d.particles.fluid["dens"][plateau]))
    return rho, float(np.sqrt(vperp2.mean())), float(np.sqrt(vperp2.max()))


@pytest.mark.release_only(
    reason="four 3D slabs (35 s in the debug build); the debug tier runs the same slab code in test_3d_slab_agrees_with_1d"
)
def test_3d_slab_plateau_needs_close_packed_layers_and_transverse_speeds_a_larger_h(tmp_path):
    """MM1 as a 3D slab with the quintic kernel. At its usual hfact = 1.0 the plateau behind the rarefaction
    holds its exact density on the close-packed lattice (median within 2 % of 2.639, measured +1.1 %) but not
    on a cubic one (measured +38 %): each lattice plane is a sheet whose in-plane neighbours fall inside the
    kernel's inflection point (q < 0.76) once the rarefaction has stretched it 3.8-fold along x, and the sheets
    buckle into clumps. Even close-packed, the lattice compressed behind the shock goes unstable at 1.0 and
    throws particles sideways (rms transverse speed above 0.004, measured 0.0068, largest 0.11); at the slab's
    hfact (1.2, the scene's default) rms below 0.003 and largest below 0.04 (measured 0.0013 and 0.017), the
    plateau within 2 % (measured -0.4 %)."""
    exact = 2.6393
    rho, vperp, _ = _plateau_and_transverse(tmp_path / "fcc", "closepacked", 1.0)
    assert abs(rho / exact - 1) < 0.02 and vperp > 0.004, (rho, vperp)
    rho_cubic, _, _ = _plateau_and_transverse(tmp_path / "cubic", "cubic", 1.0)
    assert rho_cubic / exact - 1 > 0.2, rho_cubic
    rho, vperp, vmax = _plateau_and_transverse(tmp_path / "slab", "closepacked")
    assert abs(rho / exact - 1) < 0.02 and vperp < 0.003 and vmax < 0.04, (rho, vperp, vmax)
