"""The benchmark's building blocks run (make bench would otherwise fail after minutes); a smoke
test of each kind of row, no speed asserted."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from grsph import params
from grsph.apps import bench, cli
from grsph.dump import read_dump


def test_benchmark_rows_run(tmp_path, monkeypatch):
    """An SPH throughput row, a step-cost split and a timed run in a new process each run on tiny
    problems and give finite numbers (the split's timings are differences of wall times, which
    noise can make negative on a problem this small; only the sub-step count must be positive)."""
    n, rate = bench.hydro_throughput(6, 1, nsteps=1)
    assert n == 216 and rate > 0
    monkeypatch.chdir(tmp_path)
    assert cli.setup_main(["bondi", "--set", "solution=michel", "--set", "nfreq=3"]) == 0
    values = params.read("bondi.in", params.RUN_SCHEMA)
    split = bench.step_split(read_dump("bondi_00000.h5"), values)
    assert np.all(np.isfinite(split)) and split[0] > 0
    assert cli.setup_main(["sinewave", "--set", "nx=16", "--set", "ndumps=1", "--dir", "w"]) == 0
    assert bench._run_walltime(tmp_path / "w", "sinewave", {}) > 0


def test_gravity_and_star_rows_run():
    """The gravity cost and error rows and the star rows run on tiny problems and give finite numbers."""
    args = bench.gravity_set(500, "polytrope")
    _, reference = bench.core.gravity(*args, direct=True)
    assert np.all(np.isfinite(bench.force_errors(args, reference)))
    assert np.all(np.isfinite(bench.gravity_cost(args, repeats=1)))
    rows, p = bench.star_relaxation(300, 5)
    assert len(rows) == 2 and rows[-1][1].startswith("5")
    assert np.isfinite(bench.star_step_cost(p, nsteps=1))
    assert np.isfinite(bench.star_step_cost(p, nsteps=1, skip=1))


def test_timestep_rows_run():
    """Section 13's error measures run on a tiny blast with individual steps and give finite numbers."""
    label = next(k for k in bench.timestep_problems() if k.startswith("3D blast"))
    _, _, errors = bench.timestep_problems()[label]
    first, last, result, ev = bench.scene_run(
        "blastwave", ["npartx=8", "tmax=0.02", "ndumps=1"], ind_timesteps=True
    )
    assert result.steps_this_run > 0 and "shock radius" in errors(first, last, ev)


@pytest.mark.release_only(
    reason="sarracen's numba compilation (25 s whatever the build); the debug tier runs grsph's renderer in test_render.py"
)
def test_render_rows_run():
    """Section 14's timing runs on a tiny set, and grsph's and sarracen's column densities agree (1e-4)."""
    pytest.importorskip("sarracen")
    ours, theirs, diff = bench.render_times(
        12, "quintic", 32, repeats=1
    )  # quintic: numba compiled once (test_phantom)
    assert ours > 0 and theirs > 0 and diff < 1e-4


def test_lp19_section_runs(monkeypatch):
    """Section 15's table code runs (on tiny stand-ins for its blast and disc runs)."""
    real = bench.scene_run

    def tiny(name, settings, **timestep):
        extra = ["npart=2000", "rout=20"] if name == "disc" else []
        settings = [s for s in settings if not s.startswith("npartx=")] + (
            ["npartx=8", "tmax=0.01"] if name == "blastwave" else ["tmax=2"]
        )
        return real(name, settings + extra, **timestep)

    monkeypatch.setattr(bench, "scene_run", tiny)
    text = bench.lp19_section()
    assert text.count("\n|") >= 6 and "nan" not in text.lower().replace("nanmax", "")


def test_tde_row_runs(tmp_path):
    """Section 16's row runs on a tiny star and gives finite numbers."""
    row = bench.tde_row(300, 0.9, 60.0, tmp_path)
    assert len(row) == 8 and np.isfinite(float(row[6]))


def test_only_some_sections_are_measured_again(tmp_path, monkeypatch):
    """grsph-bench --only replaces just the sections holding the named tables, marked as re-measured alone, and
    keeps every other section of the existing report as it was."""
    from grsph.apps import bench

    out = tmp_path / "benchmarks.md"
    monkeypatch.setattr(bench, "SECTIONS", {k: (lambda k=k: f"OLD-{k}") for k in bench.SECTIONS})
    bench.main(out)
    monkeypatch.setattr(bench, "SECTIONS", {k: (lambda k=k: f"NEW-{k}") for k in bench.SECTIONS})
    bench.main(out, only=["slabs", "cons2prim"])
    text = out.read_text()
    assert "NEW-slabs" in text and "NEW-cons2prim" in text and "OLD-slabs" not in text
    assert "OLD-torus" in text and "OLD-machine" in text and "NEW-torus" not in text
    assert text.count("*Re-measured alone (") == 2
    with pytest.raises(SystemExit, match="unknown section"):
        bench.main(out, only=["slab"])


def test_phantom_comparison_needs_a_phantom_checkout(tmp_path, monkeypatch):
    """Without PHANTOM_DIR the side-by-side section says it was not measured; a PHANTOM_DIR that is
    not a PHANTOM checkout is refused naming it."""
    from grsph.apps import phantom_bench

    monkeypatch.delenv("PHANTOM_DIR", raising=False)
    sections = (
        phantom_bench.srshock_section,
        phantom_bench.michel_section,
        phantom_bench.disc_section,
        phantom_bench.tde_side_by_side,
    )
    for section in sections:
        assert section().startswith("Not measured")
    monkeypatch.setenv("PHANTOM_DIR", str(tmp_path))
    for section in sections:
        with pytest.raises(
            SystemExit, match=f"PHANTOM_DIR={tmp_path}: not a PHANTOM source checkout"
        ):
            section()


def test_phantom_tde_log_is_read_for_steps_and_energy(tmp_path, monkeypatch):
    """PHANTOM's grtde log gives its particle-steps (the step lines' 'moved N') and its energy change
    with the accreted energy added (Etot + Eacc at each dump)."""
    from grsph.apps import phantom_bench

    log = (
        " npart =        20000\n Etot=-1.066E-08, Ekin=-1.066E-08\n Eacc= 0.000E+00\n"
        "> step 1 / 32 t = 3.17 dt = 3.2 moved 20000 in 0.64 cpu-s < | np = 20000 |\n"
        "> step 2 / 32 t = 6.35 dt = 3.2 moved 8436 in 0.32 cpu-s <\n"
        " Etot=-1.040E-08, Ekin=-1.040E-08\n Eacc=-2.500E-10\n"
    )
    # the largest change of Etot + Eacc: -1.040e-8 - 2.5e-10 + 1.066e-8 = 1e-11
    assert phantom_bench.phantom_energy_error(log, 1e-11) == pytest.approx(1.0, rel=1e-9)
    with pytest.raises(SystemExit, match="Etot and Eacc"):
        phantom_bench.phantom_energy_error(" Etot=-1.0E-08\n", 1.0)
    setupdir, bindir = tmp_path / "setup", tmp_path / "bin"
    setupdir.mkdir()
    (setupdir / "grtde.in").write_text("")
    (setupdir / "grtde_00000.tmp").write_text("")
    monkeypatch.setattr(phantom_bench, "_timed", lambda cmd, cwd, threads, stdin="": (2.0, log))
    run = phantom_bench.phantom_tde(setupdir, tmp_path / "run", bindir, 1e-11, 2)
    assert (run.particles, run.steps, run.wall) == (20000, 1, 2.0)  # 28436 particle-steps: 1.4 each
    assert (tmp_path / "run" / "grtde_00000.tmp").exists()


def test_phantom_input_keys_are_set_in_place(tmp_path):
    """Keys of a PHANTOM input file are set where they stand, comments kept; a key it lacks is an
    error naming the file and the key."""
    from grsph.apps import phantom_bench

    f = tmp_path / "shock.in"
    f.write_text(
        "                tmax =       0.200    ! end time\n  nfulldump =  10  ! full dump every n\n"
    )
    phantom_bench._set_keys(f, {"tmax": "0.1", "nfulldump": "1"})
    assert (
        f.read_text()
        == "                tmax =       0.1    ! end time\n  nfulldump =  1  ! full dump every n\n"
    )
    with pytest.raises(SystemExit, match=r"shock.in: PHANTOM's input has no single 'dtmax =' line"):
        phantom_bench._set_keys(f, {"dtmax": "0.1"})


def test_phantom_l1_is_measured_as_grsph_measures_its_own(tmp_path):
    """A grsph MM1 slab written as a PHANTOM dump gives PHANTOM's L1(rho) equal to grsph's own (to
    round-off: the dump carries grsph's whole state, and both go through shocktube.l1_errors), and
    the matching cross section of grsph's slab is found again from its own particle number."""
    from grsph.setups.shocktube import l1_errors

    from grsph.apps import phantom_bench
    from grsph.phantom import to_phantom, write_phantom

    d, _ = bench.slab_run("mm1", 12, 4, 0.02, 1, hfact=1.0)
    write_phantom(tmp_path / "mm1_00001", to_phantom(d))
    got = phantom_bench.phantom_l1_rho(tmp_path / "mm1_00001")
    assert got == pytest.approx(l1_errors(d)["rho"], rel=1e-12)
    assert phantom_bench.matching_nyz(12, d.particles.n, tmp_path) == 4


def test_phantom_michel_errors_are_measured_as_grsph_measures_its_own(tmp_path):
    """A grsph Michel run written as a PHANTOM dump gives the same L1 errors of rho, v_r and u by the
    PHANTOM side's measure as grsph's own (to round-off: both go through bondi.l1_errors), and its
    live gas is counted as grsph counts it."""
    from grsph.setups.bondi import l1_errors

    from grsph.apps import phantom_bench
    from grsph.phantom import read_phantom, to_phantom, write_phantom
    from grsph.scene import setup_and_run

    d, _ = setup_and_run("bondi", ["solution=michel", "nfreq=4", "tmax=3", "ndumps=1"], tmp_path)
    assert (~d.particles.alive).any()  # some gas accreted: the dump marks it dead
    write_phantom(tmp_path / "bondi_00001", to_phantom(d))
    got = phantom_bench.phantom_michel_errors(tmp_path / "bondi_00001")
    want = l1_errors(d)
    assert got == pytest.approx(want, rel=1e-12)
    pf = read_phantom(tmp_path / "bondi_00001")
    assert phantom_bench._live(pf) == int(d.particles.alive.sum())


def test_side_by_side_runs_alternate():
    """The two codes' runs are made in turn (A, B, A, B), so that a change of the machine's load
    falls on both, and each code's runs are kept in order."""
    from grsph.apps import phantom_bench

    order = []

    def run(code, wall):
        order.append(code)
        return phantom_bench.Run(code, 10, 1, wall, {"rho": 0.1})

    walls = iter([3.0, 2.0, 1.0, 4.0])
    runs = phantom_bench.alternate(
        2, lambda: run("PHANTOM", next(walls)), lambda: run("grsph", next(walls))
    )
    assert order == ["PHANTOM", "grsph", "PHANTOM", "grsph"]
    assert [r.wall for r in runs["PHANTOM"]] == [3.0, 1.0]
    assert [r.wall for r in runs["grsph"]] == [2.0, 4.0]
    table = phantom_bench.comparison_table("intro", runs)
    assert (
        "| PHANTOM | 10 | 1 | 1.0 (3, 1) |" in table and "| grsph | 10 | 1 | 2.0 (2, 4) |" in table
    )


def test_peak_memory_is_the_process_own(tmp_path):
    """The side-by-side memory is each process's own peak RSS: a child holding 300 MB reports at
    least that, a bare interpreter run after it far less (not the largest child so far, as
    RUSAGE_CHILDREN would); a failing command is an error naming it and showing its output."""
    import sys

    from grsph.apps import phantom_bench

    hold = "b = bytearray(300_000_000); b[::4096] = b'x' * len(b[::4096]); print('held')"
    _, out, big = phantom_bench._measured([sys.executable, "-c", hold], tmp_path, 1)
    _, _, small = phantom_bench._measured([sys.executable, "-c", "pass"], tmp_path, 1)
    assert out.strip() == "held" and big >= 300e6 and small < 100e6
    with pytest.raises(SystemExit, match=r"-c raise SystemExit\('no'\) in .* failed:\nno"):
        phantom_bench._measured([sys.executable, "-c", "raise SystemExit('no')"], tmp_path, 1)


def test_phantom_disc_tilt_is_measured_as_grsph_measures_its_own(tmp_path):
    """grsph's disc dumps written as PHANTOM dumps give the same largest change of tilt by the
    PHANTOM side's measure (read as Boyer-Lindquist Kerr, a = 0.9) as grsph's own dumps (to
    round-off: the PHANTOM dump carries grsph's whole state)."""
    from grsph.setups.disc import largest_tilt_change

    from grsph.apps import phantom_bench
    from grsph.dump import read_dump
    from grsph.phantom import to_phantom, write_phantom
    from grsph.scene import setup_and_run

    last, _ = setup_and_run("disc", ["npart=3000", "tmax=2", "ndumps=1"], tmp_path)
    first = read_dump(tmp_path / "disc_00000.h5")
    for name, d in (("disc_00000", first), ("disc_00001", last)):
        write_phantom(tmp_path / name, to_phantom(d))
    got = largest_tilt_change(
        phantom_bench._phantom_as_grsph(tmp_path / "disc_00000", 0.9),
        phantom_bench._phantom_as_grsph(tmp_path / "disc_00001", 0.9),
    )
    want = largest_tilt_change(first, last)
    assert want > 0 and got == pytest.approx(want, rel=1e-9)


def test_time_sliced_shares_one_core_and_counts_each_childs_cpu(tmp_path):
    """time_sliced runs the second command over and over while the first runs, both pinned to one
    core, and returns each child's own CPU seconds (the first has ten times the work of each
    second: more CPU than any of them); a child that fails is an error naming its command."""
    from grsph.apps import phantom_bench

    def loop(n: int) -> list[str]:
        return [sys.executable, "-c", f"s = 0\nfor i in range({n}): s += i"]

    first, seconds = phantom_bench.time_sliced(
        lambda: phantom_bench.start_pinned(loop(10_000_000), tmp_path, 0, tmp_path / "a.log"),
        lambda: phantom_bench.start_pinned(loop(1_000_000), tmp_path, 0, tmp_path / "b.log"),
    )
    assert len(seconds) >= 2 and all(s > 0 for s in seconds)
    assert first > max(seconds)
    with pytest.raises(SystemExit, match="exit status 3"):
        phantom_bench.time_sliced(
            lambda: phantom_bench.start_pinned(loop(10), tmp_path, 0, tmp_path / "a.log"),
            lambda: phantom_bench.start_pinned(
                [sys.executable, "-c", "raise SystemExit(3)"], tmp_path, 0, tmp_path / "b.log"
            ),
        )
