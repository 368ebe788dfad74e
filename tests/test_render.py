"""Rendered pictures (src/fortran/render/render.f90, grsph.render): the line-of-sight kernel, column
densities and cross sections against exact values, conservation of the rendered mass, the Lorentz
factor, rotated views, and grsph-plot --render / --movie."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.integrate import quad

from grsph import core
from grsph.apps.cli import plot_main
from grsph.dump import Dump, read_dump, write_dump
from grsph.particles import Particles
from grsph.render import field_values, render, view_basis
from grsph.scene import setup


@pytest.mark.parametrize("kernel", ["cubic", "quintic", "wendlandc4"])
def test_column_kernel_is_the_exact_line_of_sight_integral(kernel):
    """F(q) = int f(sqrt(q^2 + s^2)) ds against adaptive quadrature to 1e-11 relative (Simpson with 600 intervals per
    piece between the kernel's break points), and C_3 int F 2 pi q dq = 1 to 1e-7 (the 3D normalisation carried into 2D)."""
    core.set_kernel(kernel, 3)
    _, _, radkern, cnorm, _ = core.kernel_values(np.zeros(1))
    q = np.array([0.0, 0.3, 0.99, 1.0, 1.5, 1.97, radkern - 1e-3])
    fcol = core.api.api_column_kernel(q**2)

    def f(r: float) -> float:
        return float(core.kernel_values(np.array([r]))[0][0])

    for qq, got in zip(q, fcol, strict=True):
        # the pieces between the kernel's break points r = 1, 2, 3, each integrated adaptively
        ends = [0.0] + [np.sqrt(min(b, radkern) ** 2 - qq**2) for b in (1, 2, 3) if b > qq]
        exact = sum(
            2 * quad(lambda s, qq=qq: f(np.hypot(qq, s)), a, b, epsabs=0, epsrel=1e-13)[0]
            for a, b in itertools.pairwise(ends)
        )
        assert abs(got - exact) < 1e-11 * max(1.0, exact), (qq, got, exact)
    qs = np.linspace(0, radkern, 4001)
    norm = cnorm * np.trapezoid(core.api.api_column_kernel(qs**2) * 2 * np.pi * qs, qs)
    assert abs(norm - 1) < 1e-7


def lattice_dump(tmp_path, npartx: int = 16, rblast: float = 0.125):
    """The blast-wave scene's initial dump (a periodic unit box of rho = 1, P = 100 inside r = rblast)."""
    files = setup("blastwave", [f"npartx={npartx}", f"rblast={rblast}"], tmp_path)
    return read_dump(files.dumpfile), files.dumpfile


def test_column_and_section_of_a_uniform_periodic_box(tmp_path):
    """A periodic lattice of rho = 1 in a unit box: the column density is 1 and the cross-section density 1 at
    every pixel to 1e-4 (periodic images included; measured 2e-5: the lattice's own SPH noise), the section of P
    is 100 at the centre and 0 outside the blast (r < 0.4) to round-off, and the column through the rotated cube is 1/cos of the tilt
    at the centre."""
    d, _ = lattice_dump(tmp_path, rblast=0.4)
    box = (-0.5, 0.5, -0.5, 0.5)
    col = render(d, "rho", npix=128, extent=box).image
    assert np.abs(col - 1).max() < 1e-4
    for depth in (0.0, 0.49, -0.5):
        sec = render(d, "rho", section=True, npix=64, extent=box, depth=depth).image
        assert np.abs(sec - 1).max() < 1e-4, depth
    pr = render(d, "pr", section=True, npix=64, extent=box).image
    assert abs(pr[32, 32] - 100) < 1e-6 and abs(pr[2, 2]) < 1e-6
    tilted = render(d, "rho", npix=64, extent=(-0.1, 0.1, -0.1, 0.1), inclination=30.0).image
    assert abs(tilted[32, 32] * np.cos(np.radians(30)) - 1) < 1e-3


def test_rendered_mass_is_conserved_for_particles_of_any_size(tmp_path):
    """Isolated particles from a tenth of a pixel to 20 pixels across, all inside the picture: the column of
    rho* integrated over the picture equals the total mass to 1e-12 (their weights are normalised over the pixel
    centres they cover); particles wider than 64 pixels keep C/h^2 and conserve it to 1e-6."""
    rng = np.random.default_rng(3)
    n = 400
    p = Particles.zeros(n, mass=1.0 / n)
    p.add_fluid()
    p.xyz[:, :2] = rng.uniform(-0.3, 0.3, (n, 2))
    p.xyz[:, 2] = rng.uniform(-1, 1, n)
    dpix = 1.0 / 256
    p.h[:] = dpix * 10 ** rng.uniform(-1.3, 1.0, n) / 3  # support 3h of 0.05 to 10 pixels (quintic)
    f = p.fluid
    f["rhostar"][:] = f["dens"][:] = 1.0
    d = _dump(p, "quintic")
    pic = render(d, "rhostar", npix=256, extent=(-0.5, 0.5, -0.5, 0.5))
    assert abs(pic.image.sum() * dpix**2 - 1) < 1e-12
    p.h[:] = 12 * dpix  # support 72 pixels across, all of it in the picture
    pic = render(_dump(p, "quintic"), "rhostar", npix=256, extent=(-0.5, 0.5, -0.5, 0.5))
    assert abs(pic.image.sum() * dpix**2 - 1) < 1e-6


def _dump(p: Particles, kernel: str, metric: str = "minkowski") -> Dump:
    header = {"time": 0.0, "metric": metric, "mass1": 1.0, "spin": 0.0, "gamma": 5 / 3, "ndim": 3,
              "udist": 1.0, "umass": 1.0, "utime": 1.0}  # fmt: skip
    return Dump(header, p, {"kernel": {"kernel": kernel}})


def test_lorentz_factor_of_a_moving_box_and_of_gas_at_rest_near_a_hole():
    """Gas moving at v = 0.9 in Minkowski renders Gamma = 1/sqrt(1 - 0.81) at every pixel of a section (to
    round-off: the normalised interpolation of a constant), and gas at rest in Schwarzschild has Gamma = alpha
    U^0 = 1 for the static observer (U^0 = 1/alpha from rho* = sqrt(-g) rho U^0)."""
    n = 10
    g = (np.arange(n) + 0.5) / n - 0.5
    x = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T
    p = Particles.zeros(len(x), mass=1.0 / len(x), h=1.0 / n)
    p.add_fluid()
    p.xyz[:] = x
    p.vxyz[:, 0] = 0.9
    f = p.fluid
    f["dens"][:] = 1.0
    f["u"][:] = 0.1
    core.set_eos(2, 5 / 3)
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], "entropy", f["rhostar"], p.pxyz, f["en"])
    pic = render(_dump(p, "cubic"), "lorentz", section=True, npix=16, extent=(-0.2, 0.2, -0.2, 0.2))
    assert np.abs(pic.image - 1 / np.sqrt(1 - 0.81)).max() < 1e-12
    p.xyz[:] = x + np.array([8.0, 0.0, 0.0])
    p.vxyz[:] = 0.0
    core.set_metric("schwarzschild", 1.0, 0.0)
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], "entropy", f["rhostar"], p.pxyz, f["en"])
    assert np.abs(field_values(_dump(p, "cubic", "schwarzschild"), "lorentz") - 1).max() < 1e-13


def test_view_basis_is_a_rotation_and_the_axes_are_right_handed():
    """Each view is a proper rotation (orthonormal, determinant 1) whose third row is the line of sight; axis z
    shows (x, y), x shows (y, z), y shows (z, x)."""
    for axis, first in (("z", 0), ("x", 1), ("y", 2)):
        b = view_basis(axis, 33.0, -71.0)
        assert np.allclose(b @ b.T, np.eye(3), atol=1e-14) and abs(np.linalg.det(b) - 1) < 1e-14
        assert np.argmax(np.abs(view_basis(axis)[0])) == first


def test_column_equals_the_kernel_sum_and_turns_with_the_view():
    """A Gaussian cloud of particles (supports of 6 to 24 pixels): at sampled pixels the column is sum m_j C F(q_j)/h_j^2
    with F by adaptive quadrature, to 1e-5 relative (the table's interpolation and the exact-mass normalisation of
    each particle over its pixels; measured 1.6e-6); turning the view by 90 degrees about z turns the picture by
    90 degrees (to 1e-12)."""
    rng = np.random.default_rng(7)
    n = 300
    p = Particles.zeros(n, mass=1.0 / n)
    p.add_fluid()
    p.xyz[:] = rng.normal(0, 0.1, (n, 3))
    npix, width = 128, 1.2
    dpix = width / npix
    p.h[:] = dpix * rng.uniform(3, 12, n)  # cubic: support radius 2h of 6 to 24 pixels
    f = p.fluid
    f["rhostar"][:] = f["dens"][:] = rng.uniform(0.5, 2, n)
    d = _dump(p, "cubic")
    box = (-0.6, 0.6, -0.6, 0.6)
    pic = render(d, "rho", npix=npix, extent=box)
    core.set_kernel("cubic", 3)
    _, _, _, cnorm, _ = core.kernel_values(np.zeros(1))

    def fcol(q: float) -> float:
        if q >= 2:
            return 0.0
        g = lambda s: float(core.kernel_values(np.array([np.hypot(q, s)]))[0][0])  # noqa: E731
        ends = [0.0] + [np.sqrt(b * b - q * q) for b in (1, 2) if b > q]
        return sum(2 * quad(g, a, b, epsrel=1e-12)[0] for a, b in itertools.pairwise(ends))

    for ip, jp in rng.integers(40, 88, (12, 2)):
        x, y = box[0] + (ip + 0.5) * dpix, box[2] + (jp + 0.5) * dpix
        q = np.hypot(p.xyz[:, 0] - x, p.xyz[:, 1] - y) / p.h
        near = q < 2
        weight = p.massoftype[0] * f["dens"] / f["rhostar"]
        exact = sum(weight[k] * cnorm * fcol(q[k]) / p.h[k] ** 2 for k in np.flatnonzero(near))
        assert abs(pic.image[jp, ip] / exact - 1) < 1e-5, (ip, jp)
    turned = render(d, "rho", npix=npix, extent=box, azimuth=90.0)
    assert np.abs(turned.image - np.rot90(pic.image, 1)).max() < 1e-12 * pic.image.max()


def test_grsph_plot_render_and_movie(tmp_path, capsys):
    """grsph-plot DUMP --render writes the PNG (column, --slice, rotated); PREFIX --movie writes a movie of the
    dumps (mp4 or GIF); an unknown field, a malformed --extent and --cgs on a code-unit scene are refused."""
    _, dumpfile = lattice_dump(tmp_path, 12)
    d = read_dump(dumpfile)
    d.header["time"] = 0.5
    write_dump(tmp_path / "blastwave_00001.h5", d)
    assert plot_main([str(dumpfile), "--render", "rho"]) == 0
    assert (tmp_path / "blastwave_00000_rho.png").stat().st_size > 1000
    assert (
        plot_main([str(dumpfile), "--render", "pr", "--slice", "--axis", "x", "--npix", "64"]) == 0
    )
    assert (tmp_path / "blastwave_00000_pr_section.png").is_file()
    out = tmp_path / "rot.png"
    assert (
        plot_main([str(dumpfile), "--render", "lorentz", "--rotate", "20,30", "-o", str(out)]) == 0
    )
    assert out.is_file()
    assert plot_main([str(tmp_path / "blastwave"), "--movie", "--npix", "48"]) == 0
    movies = list(tmp_path.glob("blastwave_rho.*"))
    assert (
        len(movies) == 1
        and movies[0].suffix in (".mp4", ".gif")
        and movies[0].stat().st_size > 1000
    )
    capsys.readouterr()
    with pytest.raises(SystemExit):
        plot_main([str(dumpfile), "--render", "temperature"])
    with pytest.raises(SystemExit):
        plot_main([str(dumpfile), "--render", "rho", "--extent", "0,1"])
    assert plot_main([str(dumpfile), "--render", "rho", "--cgs"]) == 1
    err = capsys.readouterr().err
    assert "code units" in err and "blastwave_00000.h5" in err  # names the file
