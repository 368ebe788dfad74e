"""PHANTOM's native dump format both ways (grsph.phantom, grsph-convert) and the sarracen adapter
(grsph.to_sarracen): round trips to the last bit, a dump written by PHANTOM itself, and sarracen's
column density against ours."""

from __future__ import annotations

import gzip
import shutil
from pathlib import Path

import numpy as np
import pytest

import grsph
from grsph.apps.cli import convert_main
from grsph.dump import C_CGS, GG_CGS, DumpError, read_dump
from grsph.phantom import from_phantom, read_phantom, to_phantom, write_phantom
from grsph.render import render
from grsph.scene import setup, setup_and_run

sarracen = pytest.importorskip("sarracen")

DATA = Path(__file__).parent / "data"


def blast(tmp_path, npartx: int = 10):
    """The blast-wave scene evolved a little (nonzero forces, velocities, entropy jumps)."""
    d, _ = setup_and_run("blastwave", [f"npartx={npartx}", "ndumps=2", "tmax=0.04"], tmp_path)
    return d, tmp_path / "blastwave_00002.h5"


def test_grsph_dump_through_sarracen_read_phantom_is_bit_exact(tmp_path):
    """grsph-convert --to phantom, read by sarracen.read_phantom: x, y, z, h, u, v and the masses equal to the last
    bit, and the header's time, hfact, gamma, massoftype, particle counts and units as in the dump (PHANTOM's GR
    build wants G = c = 1: a Minkowski scene's code units become its 1 g mass unit)."""
    d, path = blast(tmp_path)
    assert convert_main([str(path), "--to", "phantom"]) == 0
    sdf = sarracen.read_phantom(str(tmp_path / "blastwave_00002"), separate_types=None)
    for col, ours in (("x", d.xyz[:, 0]), ("y", d.xyz[:, 1]), ("z", d.xyz[:, 2]), ("h", d.h),
                      ("u", d.particles.fluid["u"]), ("vx", d.vxyz[:, 0]), ("pz", d.pxyz[:, 2]),
                      ("dens prim", d.particles.fluid["dens"])):  # fmt: skip
        assert np.array_equal(sdf[col].to_numpy(), ours), col
    prm = sdf.params
    assert (
        prm["time"] == d.time
        and prm["hfact"] == d.header["hfact"]
        and prm["gamma"] == d.header["gamma"]
    )
    assert prm["massoftype"] == d.particles.massoftype[0] and prm["nparttot"] == d.particles.n
    assert prm["npartoftype"] == d.particles.n and prm["imetric"] == 1
    assert prm["umass"] == 1.0 and abs(prm["udist"] / (GG_CGS / C_CGS**2) - 1) < 1e-15


def test_round_trip_restores_the_dump_and_the_run_continues_bit_for_bit(tmp_path):
    """grsph -> PHANTOM -> grsph gives every particle array and header value back to the last bit, and a run
    continued from the converted dump writes the same next dump as the run from the original."""
    _, path = blast(tmp_path)
    first = tmp_path / "blastwave_00001.h5"
    pfile = tmp_path / "copy_00001"
    write_phantom(pfile, to_phantom(read_dump(first)))
    assert convert_main([str(pfile), "--to", "grsph"]) == 0
    back = read_dump(tmp_path / "copy_00001.h5")
    orig = read_dump(first)
    for name in ("xyz", "vxyz", "pxyz", "h", "itype"):
        assert np.array_equal(getattr(back, name), getattr(orig, name)), name
    for name, arr in orig.particles.fluid.items():
        assert np.array_equal(back.particles.fluid[name], arr), name
    for key, value in orig.header.items():
        if key != "scene":  # a string: PHANTOM's header holds numbers only
            assert np.array_equal(np.asarray(back.header[key]), np.asarray(value)), key
    infile = tmp_path / "copy.in"
    text = infile.read_text().replace("tmax = ", "tmax = 0.04 !")
    infile.write_text(text)
    from grsph.run import run

    run(infile, progress=False)
    a, b = read_dump(path), read_dump(tmp_path / "copy_00002.h5")
    assert a.time == b.time
    for name in ("xyz", "pxyz", "h"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(a.particles.fluid["en"], b.particles.fluid["en"])


def test_a_dump_written_by_phantom_converts_and_runs(tmp_path):
    """PHANTOM's own GR dump (tests/data: srblast, 720 particles, t = 0.02): read, its p_i and entropy rebuilt
    from v, rho and u agree with the ones PHANTOM wrote to 1e-14 (the same conserved variables: LP19 eq. 16-18),
    and grsph-run continues it; without --metric the conversion is refused, naming the file."""
    src = tmp_path / "srblast_00001"
    with gzip.open(DATA / "phantom_srblast_00001.gz") as fin, open(src, "wb") as fout:
        shutil.copyfileobj(fin, fout)
    pf = read_phantom(src)
    assert pf.fileident.startswith("FT:Phantom") and len(pf.arrays["x"][1]) == 720
    assert pf.arrays["h"][1].dtype == np.float32  # PHANTOM writes h in single precision
    header, p, _ = from_phantom(pf, src, metric="minkowski", kernel="quintic")
    a = pf.arrays
    pxyz = np.column_stack([a[t][1] for t in ("px", "py", "pz")])
    assert np.abs(p.pxyz - pxyz).max() < 1e-14 * max(1.0, np.abs(pxyz).max())
    assert np.abs(p.fluid["en"] / a["entropy"][1] - 1).max() < 1e-14
    assert header["time"] == pytest.approx(0.02, abs=1e-15)
    assert list(header["periodic"]) == [1, 1, 1]
    assert convert_main([str(src), "--to", "grsph"]) == 1  # no metric recorded
    assert (
        convert_main([str(src), "--to", "grsph", "--metric", "minkowski", "--kernel", "quintic"])
        == 0
    )
    infile = tmp_path / "srblast.in"
    infile.write_text(infile.read_text().replace("tmax = ", "tmax = 0.03 !"))
    from grsph.run import run

    result = run(infile, progress=False)
    d = read_dump(result.last_dump)
    assert d.time == pytest.approx(0.03) and np.all(np.isfinite(d.particles.fluid["dens"]))


def test_test_particles_and_a_kerr_torus_round_trip(tmp_path):
    """Test particles (no fluid: u = 0, ieos 11) and a Kerr torus with individual timesteps (its bins, the
    metric, spin and accretion radius) come back from PHANTOM's format unchanged."""
    for scene, settings in (("orbit", []), ("torus", ["npart=400"])):
        files = setup(scene, settings, tmp_path / scene)
        d = read_dump(files.dumpfile)
        pfile = files.dumpfile.with_suffix("")
        write_phantom(pfile, to_phantom(d))
        header, p, settings_back = from_phantom(read_phantom(pfile), pfile)
        assert header["metric"] == d.header["metric"] and header["spin"] == d.header["spin"]
        assert header["accradius1"] == d.header["accradius1"]
        assert np.array_equal(p.xyz, d.xyz) and np.array_equal(p.pxyz, d.pxyz)
        assert (p.fluid is None) == (d.particles.fluid is None)
        if p.fluid is not None:
            assert all(np.array_equal(p.fluid[k], v) for k, v in d.particles.fluid.items())
            assert settings_back["kernel"]["kernel"] == d.params["kernel"]["kernel"]


def test_damaged_and_foreign_files_are_refused_by_name(tmp_path):
    """A truncated PHANTOM file, an HDF5 file and a small (single-precision) dump are refused with a DumpError
    naming the file and the fault; an atomically written file leaves no .tmp behind."""
    d, path = blast(tmp_path, 8)
    good = tmp_path / "good_00002"
    write_phantom(good, to_phantom(d))
    assert not list(tmp_path.glob("*.tmp"))
    raw = good.read_bytes()
    cut = tmp_path / "cut_00002"
    cut.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(DumpError, match=r"cut_00002.*(truncated|damaged)"):
        read_phantom(cut)
    with pytest.raises(DumpError, match=r"blastwave_00002\.h5: not a PHANTOM dump"):
        read_phantom(path)
    small = tmp_path / "small_00002"
    small.write_bytes(raw.replace(b"FT:Phantom", b"ST:Phantom", 1))
    with pytest.raises(DumpError, match="small dump"):
        read_phantom(small)


def test_sarracen_adapter_renders_what_we_render(tmp_path):
    """grsph.to_sarracen(dump) carries mass, hfact and the kernel; sarracen's column density of dens (rho along
    the line of sight) and of rho (= rho*) agree with grsph's rho and rhostar renderings to 1e-4 inside the box
    (measured 2e-6: both integrate the same kernel along z; sarracen does not wrap the periodic box, so its edge
    pixels are left out), and its Wendland C4 kernel is normalised."""
    d, path = blast(tmp_path, 12)
    sdf = grsph.to_sarracen(path)
    assert (
        sdf.params["mass"] == d.particles.massoftype[0] and sdf.params["hfact"] == d.header["hfact"]
    )
    assert type(sdf.kernel).__name__ == "QuinticSplineKernel"
    box = (-0.5, 0.5, -0.5, 0.5)
    inner = slice(12, 52)
    for target, ours in (("dens", "rho"), ("rho", "rhostar")):
        theirs = sarracen.interpolate_3d_proj(
            sdf, target, x_pixels=64, y_pixels=64, xlim=box[:2], ylim=box[2:], dens_weight=False,
            normalize=False,
        )  # fmt: skip
        mine = render(d, ours, npix=64, extent=box).image
        assert np.abs(theirs[inner, inner] / mine[inner, inner] - 1).max() < 1e-4, target
    from grsph.interop import sarracen_kernel

    w = sarracen_kernel("wendlandc4")
    q = np.linspace(0, 2, 20001)
    assert abs(np.trapezoid([w.w(x, 3) * 4 * np.pi * x * x for x in q], q) - 1) < 1e-6
