"""Side by side with PHANTOM on this machine: builds PHANTOM's GR code from a source checkout
(PHANTOM_DIR), runs its srshock set-up (Marti & Mueller's problem 1 as a 3D close-packed slab,
quintic kernel) and its Bondi injection set-up (Michel's flow, LP19's test) alternately with
grsph's matching runs, each with the same threads, and reports particle-steps per second, time to
solution and the L1 errors at the same time for both, the peak memory of both on the slab, and the
rates of PHANTOM's tilted Kerr disc (grdisc) and grsph's disc scene.

PHANTOM is run, never copied: its set-up is driven through its own prompts and input file.
Absolute rates do not carry from one machine to another; the ratios measured here do."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from grsph.phantom import read_phantom

#: PHANTOM's answers for its shock set-up: case 10 (relativistic Sod), 1 (mildly relativistic:
#: rho 10, P 40/3 | rho 1, P 1e-6, Marti & Mueller's problem 1), then the resolution nx
SRSHOCK_ANSWERS = "10\n1\n{nx}\n"


def michel_constants() -> dict[str, float]:
    """LP19's Michel test as grsph's michel scene sets it up by default (Boyer-Lindquist): sonic
    radius, gamma, injection radius, boundary shells and accretion radius; PHANTOM is given the
    same (K = 1 and one shell spacing per particle spacing in both)."""
    from grsph import params
    from grsph.setups import bondi

    b = params.defaults(bondi.SCHEMA)["bondi"]
    accradius = b["accradius"] or bondi.ACCRADIUS["schwarzschild"]
    return {"rc": b["rc"], "gamma": b["gamma"], "rinject": b["rinject"], "nboundary": b["nboundary"],
            "accradius": accradius}  # fmt: skip


@dataclass
class Run:
    """One timed run: particles (the mean of first and last dump for an injected flow), steps,
    wall seconds and its L1 errors at the end time (name -> value)."""

    code: str
    particles: int
    steps: int
    wall: float
    errors: dict[str, float]

    @property
    def rate(self) -> float:
        """Particle-steps per second."""
        return self.particles * self.steps / self.wall


def phantom_dir() -> Path | None:
    """The PHANTOM source checkout named by PHANTOM_DIR (None if unset)."""
    d = os.environ.get("PHANTOM_DIR", "")
    if not d:
        return None
    path = Path(d).expanduser()
    if not (path / "build" / "Makefile").exists():
        raise SystemExit(f"PHANTOM_DIR={d}: not a PHANTOM source checkout (no build/Makefile)")
    return path


def build_phantom(src: Path, setup: str, dest: Path, extra: list[str] | None = None) -> Path:
    """Build PHANTOM's phantom and phantomsetup for SETUP=setup (gfortran, OpenMP, extra make
    variables) and copy the two binaries to dest (each set-up needs its own build: they overwrite
    each other in bin/)."""
    dest.mkdir(parents=True, exist_ok=True)
    (src / "bin").mkdir(exist_ok=True)
    args = [f"SETUP={setup}", "SYSTEM=gfortran", "OPENMP=yes", *(extra or [])]
    log = dest / "build.log"
    with log.open("w") as f:
        for target in ([], ["setup"]):
            done = subprocess.run(
                ["make", "-C", str(src), *target, *args], stdout=f, stderr=subprocess.STDOUT
            )
            if done.returncode != 0:
                raise SystemExit(f"building PHANTOM ({setup}) failed: see {log}")
    for exe in ("phantom", "phantomsetup"):
        shutil.copy2(src / "bin" / exe, dest / exe)
    return dest


#: what a side-by-side section says without PHANTOM_DIR
NOT_MEASURED = (
    "Not measured in this run: set PHANTOM_DIR to a PHANTOM source checkout (`make bench-phantom`)."
)


@contextlib.contextmanager
def phantom_workspace(setup: str, extra: list[str] | None = None) -> Iterator[tuple[Path, Path]]:
    """A temporary working directory with PHANTOM (from PHANTOM_DIR) built in it for SETUP=setup:
    (work, bindir). The caller has checked that PHANTOM_DIR is set."""
    src = phantom_dir()
    if src is None:
        raise SystemExit("PHANTOM_DIR is not set")
    with tempfile.TemporaryDirectory(prefix="grsph-phantom-") as tmp:
        work = Path(tmp)
        yield work, build_phantom(src, setup, work / setup, extra)


def _set_keys(path: Path, values: dict[str, str]) -> None:
    """Set keys of a PHANTOM input file ('key = value ! comment' lines) in place."""
    text = path.read_text()
    for key, value in values.items():
        text, n = re.subn(rf"(?m)^(\s*{key}\s*=\s*)\S+", rf"\g<1>{value}", text)
        if n != 1:
            raise SystemExit(f"{path}: PHANTOM's input has no single '{key} =' line")
    path.write_text(text)


def _timed(cmd: list[str], cwd: Path, threads: int, stdin: str = "") -> tuple[float, str]:
    """(wall seconds, output) of a command run with threads OpenMP threads."""
    wall, out, _ = _measured(cmd, cwd, threads, stdin)
    return wall, out


#: runs argv[1:] and writes its peak RSS (kB) as the last line of stderr: a child's ru_maxrss starts
#: at its parent's resident size when it forks (Linux records the copied address space's peak at
#: exec), so the measured process is started from this small interpreter, not from the bench's own
_PEAK_RSS = (
    "import resource, subprocess, sys; done = subprocess.run(sys.argv[1:]); "
    "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr); "
    "sys.exit(done.returncode)"
)


def _measured(cmd: list[str], cwd: Path, threads: int, stdin: str = "") -> tuple[float, str, int]:
    """(wall seconds, output, peak resident memory in bytes) of a command run with threads OpenMP
    threads (the peak is the process's own: _PEAK_RSS)."""
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", _PEAK_RSS, *cmd],
        cwd=cwd,
        env=env,
        input=stdin,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    wall = time.perf_counter() - t0
    out, _, peak = done.stdout.rstrip("\n").rpartition("\n")
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} in {cwd} failed:\n{out[-4000:]}")
    return wall, out, int(peak) * 1024  # Linux reports kilobytes


def phantom_setup(bindir: Path, rundir: Path, nx: int, tmax: float) -> Path:
    """PHANTOM's srshock set up at resolution nx in a fresh rundir, its input file set to run to
    tmax with one full dump at the end; the initial dump's path."""
    _fresh(rundir)
    setup = [str(bindir / "phantomsetup"), "shock"]
    _timed(setup, rundir, 1, SRSHOCK_ANSWERS.format(nx=nx))  # the prompts: writes shock.setup
    _timed(setup, rundir, 1)  # reads it: writes shock.in and the initial dump
    _set_keys(rundir / "shock.in", {"tmax": f"{tmax}", "dtmax": f"{tmax}", "nfulldump": "1"})
    return _initial_dump(rundir, "shock")


def _fresh(rundir: Path) -> None:
    """An empty run directory at rundir (PHANTOM's set-up prompts only where it finds no files)."""
    if rundir.exists():
        shutil.rmtree(rundir)
    rundir.mkdir(parents=True)


def _initial_dump(rundir: Path, prefix: str) -> Path:
    """The initial dump PHANTOM's set-up wrote in rundir for run prefix."""
    initial = sorted(rundir.glob(f"{prefix}_00000*"))
    if not initial:
        raise SystemExit(f"PHANTOM's set-up wrote no initial dump in {rundir}")
    return initial[0]


def phantom_srshock(bindir: Path, rundir: Path, nx: int, tmax: float, threads: int) -> Run:
    """PHANTOM's srshock at resolution nx run to tmax: L1(rho) over |x| < 0.4 against the exact
    solution (phantom_l1_rho)."""
    phantom_setup(bindir, rundir, nx, tmax)
    wall, out = _timed([str(bindir / "phantom"), "shock.in"], rundir, threads)
    final = rundir / "shock_00001"
    n = len(read_phantom(final).arrays["x"][1])
    return Run("PHANTOM", n, _phantom_steps(out, rundir), wall, {"rho": phantom_l1_rho(final)})


def _phantom_steps(out: str, rundir: Path) -> int:
    """The number of steps PHANTOM reports in its output of a whole run."""
    steps = [int(s) for s in re.findall(r"Since code start:\s*(\d+) timesteps", out)]
    if not steps:
        raise SystemExit(f"PHANTOM's output in {rundir} does not give its number of steps")
    return steps[-1]


def phantom_l1_rho(path: Path) -> float:
    """L1(rho) of PHANTOM's MM1 dump at path, by grsph's own measure (shocktube.l1_errors) of
    the dump read as grsph's (grsph.phantom.from_phantom), against the mm1 preset's exact solution
    (PHANTOM's srshock case 10.1 has the same states: rho 10, P 40/3 | rho 1, P 1e-6, gamma 5/3,
    discontinuity at x = 0)."""
    from grsph.dump import Dump
    from grsph.phantom import from_phantom
    from grsph.setups.shocktube import l1_errors, riemann_header, states

    header, p, _ = from_phantom(read_phantom(path), path, metric="minkowski", kernel="quintic")
    left, right, _ = states({"shocktube": {"preset": "mm1"}})
    return l1_errors(Dump({**header, **riemann_header(left, right, 0.0)}, p))["rho"]


def grsph_slab(nx: int, nyz: int, tmax: float, threads: int, hfact: float) -> Run:
    """The matching grsph MM1 slab (close-packed, quintic) run to tmax (hfact 0: the scene's)."""
    from grsph.apps.bench import slab_run
    from grsph.setups.shocktube import l1_errors

    d, result = slab_run("mm1", nx, nyz, tmax, threads, hfact=hfact)
    n = d.particles.n
    return Run(
        f"grsph, hfact {d.header['hfact']:g}",
        n,
        round(result.nsteps / n),
        result.walltime,
        {"rho": l1_errors(d)["rho"]},
    )


def matching_nyz(nx: int, npart: int, directory: Path) -> int:
    """The cross section (nyz) of grsph's MM1 slab at resolution nx whose particle number, walls
    included, is closest to npart (PHANTOM's, boundary particles included)."""
    from grsph import params
    from grsph.setups import shocktube

    def count(nyz: int) -> int:
        values = params.defaults(shocktube.SCHEMA)
        values = params.parse_settings(
            ["preset=mm1", "ndim=3", f"nx={nx}", f"nyz={nyz}", "hfact=1.0"],
            shocktube.SCHEMA,
            values,
        )
        return shocktube.make(values, directory).particles.n

    return min(range(2, 25), key=lambda nyz: abs(count(nyz) - npart))


def srshock_section(nx: int = 128, tmax: float = 0.2, repeats: int = 2, threads: int = 2) -> str:
    """Section 18: PHANTOM's srshock and grsph's MM1 slab alternately, repeats times each, then
    grsph at its own slab hfact once."""
    if phantom_dir() is None:
        return NOT_MEASURED
    with phantom_workspace("srshock") as (work, bindir):
        pf = read_phantom(phantom_setup(bindir, work / "run", nx, tmax))
        nyz = matching_nyz(nx, len(pf.arrays["x"][1]), work / "probe")
        runs = alternate(
            repeats,
            lambda: phantom_srshock(bindir, work / "run", nx, tmax, threads),
            lambda: grsph_slab(nx, nyz, tmax, threads, 1.0),
        )
        own = grsph_slab(nx, nyz, tmax, threads, 0.0)
        runs.setdefault(own.code, []).append(own)
        memory = memory_table(bindir, work, (nx, 2 * nx), threads)
    intro = (
        f"MM1 as a 3D close-packed slab (quintic kernel) to t = {tmax}, nx = {nx} across the left state: "
        f"PHANTOM's srshock, and grsph's slab with nyz = {nyz} (the same cross section); {threads} threads "
        f"each, the two alternated {repeats} times (best wall time, every run's in brackets), then grsph at its "
        "own slab hfact once."
    )
    return comparison_table(intro, runs) + "\n\n" + memory


def memory_table(bindir: Path, work: Path, nxs: tuple[int, int], threads: int) -> str:
    """Peak resident memory of PHANTOM's srshock and of grsph's matching MM1 slab at two
    resolutions, each code set up first and then run for a few steps (t = 0.002) in a process of
    its own (phantom NAME.in, grsph-run NAME.in), measured the same way (the process's peak RSS:
    the executable, the interpreter and its libraries, and every array): the total per particle
    at each size and the growth per added particle between the two."""
    rows: dict[str, list[tuple[int, int]]] = {"PHANTOM": [], "grsph": []}
    tmax = 0.002
    for nx in nxs:
        rundir = work / f"mem{nx}"
        first = phantom_setup(bindir, rundir, nx, tmax)
        n = len(read_phantom(first).arrays["x"][1])
        _, _, rss = _measured([str(bindir / "phantom"), "shock.in"], rundir, threads)
        rows["PHANTOM"].append((n, rss))
        nyz = matching_nyz(nx, n, work / "probe")
        rows["grsph"].append(_grsph_slab_memory(work / f"mem{nx}-grsph", nx, nyz, tmax, threads))
    head = ["code", *(f"nx = {nx}: particles, peak MB, bytes/particle" for nx in nxs)]
    head.append("bytes per added particle")
    lines = [
        f"Peak resident memory of a run of the same slab at nx = {nxs[0]} and {nxs[1]} for a few steps "
        f"(t = {tmax}), {threads} threads, each code set up first and then run in a process of its own "
        "(phantom shock.in, grsph-run shocktube.in) and measured the same way (the process's peak resident "
        "memory: executable, interpreter and libraries, and every array), per particle, and its growth "
        "per added particle between the two sizes.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for code, sizes in rows.items():
        cells = [f"{n}, {rss / 1e6:.0f}, {rss / n:.0f}" for n, rss in sizes]
        (n0, m0), (n1, m1) = sizes
        lines.append(f"| {code} | {' | '.join(cells)} | {(m1 - m0) / (n1 - n0):.0f} |")
    return "\n".join(lines)


def alternate(repeats: int, *runs: Callable[[], Run]) -> dict[str, list[Run]]:
    """Each run in turn, repeats times over: code -> its runs in order."""
    done: dict[str, list[Run]] = {}
    for _ in range(repeats):
        for run in runs:
            r = run()
            done.setdefault(r.code, []).append(r)
    return done


def comparison_table(intro: str, runs: dict[str, list[Run]]) -> str:
    """The intro, then a row per code: its best run (every run's wall time in brackets), rate and
    time to solution against PHANTOM's best, and the L1 errors."""
    best = {code: min(rs, key=lambda r: r.wall) for code, rs in runs.items()}
    ph = best["PHANTOM"]
    names = list(ph.errors)
    label = {"rho": "L1(rho)", "v": "L1(v_r)", "u": "L1(u)", "tilt": "largest tilt change [deg]"}
    label["dE"] = "max dE/(M Delta-eps)"
    head = ["code", "particles", "steps", "wall [s]", "particle-steps/s", "rate / PHANTOM's"]
    head += ["time to solution / PHANTOM's", *(label.get(n, n) for n in names)]
    lines = [intro, "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for code, r in best.items():
        walls = ", ".join(f"{x.wall:.0f}" for x in runs[code])
        errors = " | ".join(f"{r.errors[n]:.3e}" for n in names)
        lines.append(
            f"| {code} | {r.particles} | {r.steps} | {r.wall:.1f} ({walls}) | {r.rate:.3e} | "
            f"{r.rate / ph.rate:.2f} | {r.wall / ph.wall:.2f} | {errors} |"
        )
    return "\n".join(lines)


def michel_particle_mass(npsphere: int, drdp: float = 1.0) -> float:
    """The particle mass for which PHANTOM's Bondi injection puts npsphere particles on a shell:
    it takes npsphere = (sqrt(4 pi) Mdot r_inj / (drdp m |v|))^(2/3) with Mdot = 4 pi r_inj^2 rho* |v|,
    so m = sqrt(4 pi) 4 pi r_inj^3 rho* / (drdp npsphere^(3/2)), rho* = rho U^0 the exact flow's
    conserved density at r_inj (what PHANTOM's exact solution returns as its density)."""
    import numpy as np

    from grsph.analytic import bondi

    c = michel_constants()
    k = bondi.michel_constants(c["rc"], c["gamma"])
    r = c["rinject"]
    rhostar = float(bondi.michel(np.array([r]), k, "schwarzschild").rhostar[0])
    return float(np.sqrt(4 * np.pi) * 4 * np.pi * r**3 * rhostar / (drdp * npsphere**1.5))


def michel_answers(npsphere: int, tmax: float) -> str:
    """PHANTOM's Bondi-injection prompts, in order: particle mass, prefill the domain (yes); then,
    with no input file yet, the solution (2: sonic point), injection radius, shell to particle
    spacing, boundary shells, tmax and the accretion radius."""
    m, c = michel_particle_mass(npsphere), michel_constants()
    answers = [f"{m:.10e}", "yes", "2", f"{c['rinject']}", "1.0", f"{c['nboundary']}"]
    return "\n".join([*answers, f"{tmax}", f"{c['accradius']}"]) + "\n"


def phantom_michel_setup(bindir: Path, rundir: Path, npsphere: int, tmax: float) -> Path:
    """PHANTOM's grbondi-inject set up with npsphere particles a shell in a fresh rundir, run to tmax
    with one full dump at the end; the initial dump's path."""
    _fresh(rundir)
    setup = [str(bindir / "phantomsetup"), "bondi"]
    answers = michel_answers(npsphere, tmax)
    _, out = _timed(setup, rundir, 1, answers)  # the prompts: writes bondi.setup (perhaps bondi.in)
    if not (rundir / "bondi.in").exists():
        _, out = _timed(setup, rundir, 1, answers.split("\n", 2)[2])  # the input file's prompts
    got = re.findall(r"Particles per sphere\s*:\s*(\d+)", out)
    if not got or int(got[-1]) != npsphere:
        raise SystemExit(
            f"PHANTOM's Bondi set-up in {rundir} put {got[-1] if got else '?'} particles on a shell, "
            f"not {npsphere}: its particle mass formula is not the one michel_particle_mass inverts"
        )
    # grsph's michel scene has no artificial viscosity or conductivity (the flow is smooth)
    keys = {
        "tmax": f"{tmax}",
        "dtmax": f"{tmax}",
        "nfulldump": "1",
        "alpha": "0.0",
        "alphau": "0.0",
    }
    _set_keys(rundir / "bondi.in", keys)
    return _initial_dump(rundir, "bondi")


def phantom_michel(bindir: Path, rundir: Path, npsphere: int, tmax: float, threads: int) -> Run:
    """PHANTOM's Michel flow with injection run to tmax: L1 errors of rho, v_r and u between 3M and
    15M (phantom_michel_errors)."""
    first = read_phantom(phantom_michel_setup(bindir, rundir, npsphere, tmax))
    wall, out = _timed([str(bindir / "phantom"), "bondi.in"], rundir, threads)
    final = rundir / "bondi_00001"
    n = (_live(first) + _live(read_phantom(final))) // 2
    return Run("PHANTOM", n, _phantom_steps(out, rundir), wall, phantom_michel_errors(final))


def _live(pf) -> int:
    """The number of particles of a PHANTOM dump not accreted (PHANTOM marks those by h < 0)."""
    return int((pf.arrays["h"][1] > 0).sum())


def phantom_michel_errors(path: Path) -> dict[str, float]:
    """L1 errors of rho, v_r and u of PHANTOM's Michel dump at path between 3M and 15M, by grsph's
    own measure (setups.bondi.l1_errors) of the dump read as grsph's, against the exact flow of
    grsph's michel scene with the constants both codes were given (michel_constants)."""
    from grsph.dump import Dump
    from grsph.phantom import from_phantom
    from grsph.setups.bondi import l1_errors

    header, p, _ = from_phantom(read_phantom(path), path, metric="schwarzschild", kernel="quintic")
    c = michel_constants()
    exact = {"bondi_solution": "michel", "bondi_rc": c["rc"], "gamma": c["gamma"]}
    return l1_errors(Dump({**header, **exact}, p))


def grsph_michel(nfreq: int, tmax: float, threads: int) -> Run:
    """grsph's michel scene (injected at 18.1M, quintic) with 10 nfreq^2 + 2 particles a shell."""
    from grsph.apps.bench import bondi_row

    n, wall, rate, errors, _ = bondi_row(nfreq, tmax=tmax, threads=threads)
    return Run("grsph", n, round(rate * wall / n), wall, errors)


def michel_section(nfreq: int = 25, tmax: float = 20.0, repeats: int = 2, threads: int = 2) -> str:
    """Section 19: PHANTOM's Bondi injection and grsph's michel scene at the same shell resolution,
    alternately, repeats times each."""
    if phantom_dir() is None:
        return NOT_MEASURED
    npsphere = 10 * nfreq**2 + 2
    # PHANTOM's set-up table names setup_bondiinject.F90; its source is .f90
    with phantom_workspace("grbondi-inject", ["SETUPFILE=setup_bondiinject.f90"]) as (work, bindir):
        runs = alternate(
            repeats,
            lambda: phantom_michel(bindir, work / "run", npsphere, tmax, threads),
            lambda: grsph_michel(nfreq, tmax, threads),
        )
    intro = (
        f"Michel's flow (sonic point 8M, K = 1, gamma 5/3, quintic kernel) injected at 18.1M in shells of "
        f"{npsphere} particles (grsph's nfreq = {nfreq}), to t = {tmax:g}M: PHANTOM's grbondi-inject and grsph's "
        f"michel scene, {threads} threads each, the two alternated {repeats} times (best wall time, every run's in "
        "brackets). Particles: the mean of the first and last dumps' live gas; L1 over the gas between 3M and 15M, "
        "the mean relative error per particle, for both codes by grsph's measure."
    )
    return comparison_table(intro, runs)


def _grsph_slab_memory(
    rundir: Path, nx: int, nyz: int, tmax: float, threads: int
) -> tuple[int, int]:
    """(particles, peak resident bytes) of grsph-run on the MM1 slab (hfact 1.0) set up in rundir."""
    from grsph.dump import read_dump
    from grsph.scene import setup

    _fresh(rundir)
    settings = [
        "preset=mm1",
        f"nx={nx}",
        f"nyz={nyz}",
        "ndim=3",
        f"tmax={tmax}",
        "ndumps=1",
        "hfact=1.0",
    ]
    files = setup("shocktube", settings, rundir)
    n = read_dump(files.dumpfile).particles.n
    run = "import sys; from grsph.apps.cli import run_main; sys.exit(run_main())"
    _, _, rss = _measured(
        [sys.executable, "-c", run, "--quiet", files.infile.name], rundir, threads
    )
    return n, rss


def phantom_disc_setup(bindir: Path, rundir: Path, npart: int, tmax: float) -> Path:
    """PHANTOM's grdisc set up with its defaults (1e6 M_sun hole of spin 0.9, 10 M_sun disc from 4M
    to 160M, H/R 0.05, 3 degrees of tilt, accretion radius 4M) and npart particles in a fresh
    rundir, its input file set to run to tmax with one full dump at the end; the initial dump's path."""
    _fresh(rundir)
    setup = [str(bindir / "phantomsetup"), "disc", f"--np={npart}"]
    _timed(setup, rundir, 1)  # writes disc.setup with the defaults and stops
    _timed(setup, rundir, 1)  # reads it: writes disc.in and the initial dump
    _set_keys(rundir / "disc.in", {"tmax": f"{tmax}", "dtmax": f"{tmax}", "nfulldump": "1"})
    return _initial_dump(rundir, "disc")


def _mean_live(first, last) -> int:
    """The mean number of live (not accreted) particles of two grsph dumps."""
    return (int(first.particles.alive.sum()) + int(last.particles.alive.sum())) // 2


def _phantom_as_grsph(path: Path, spin: float):
    """A PHANTOM disc dump read as a grsph dump (Boyer-Lindquist Kerr, cubic kernel)."""
    from grsph.dump import Dump
    from grsph.phantom import from_phantom

    header, p, _ = from_phantom(read_phantom(path), path, metric="kerr", spin=spin, kernel="cubic")
    return Dump(header, p)


def phantom_disc(bindir: Path, rundir: Path, npart: int, tmax: float, threads: int) -> Run:
    """PHANTOM's tilted Kerr disc run to tmax with global steps: the largest change of tilt."""
    first_path = phantom_disc_setup(bindir, rundir, npart, tmax)
    from grsph import params
    from grsph.setups import disc

    spin = params.defaults(disc.SCHEMA)["disc"]["spin"]  # grdisc's default too
    first = _phantom_as_grsph(first_path, spin)
    wall, out = _timed([str(bindir / "phantom"), "disc.in"], rundir, threads)
    last = _phantom_as_grsph(rundir / "disc_00001", spin)
    tilt = disc.largest_tilt_change(first, last)
    return Run(
        "PHANTOM", _mean_live(first, last), _phantom_steps(out, rundir), wall, {"tilt": tilt}
    )


def grsph_disc(npart: int, tmax: float) -> Run:
    """grsph's disc scene (the same set-up as grdisc's defaults) with global steps to tmax."""
    from grsph.apps.bench import scene_run
    from grsph.setups.disc import largest_tilt_change

    settings = [f"npart={npart}", f"tmax={tmax}", "ndumps=1", "ind_timesteps=false"]
    first, last, result, _ = scene_run("disc", settings)
    n = _mean_live(first, last)
    tilt = largest_tilt_change(first, last)
    return Run("grsph", n, round(result.steps_this_run / n), result.walltime, {"tilt": tilt})


def disc_section(
    npart: int = 100_000, tmax: float = 20.0, repeats: int = 2, threads: int = 2
) -> str:
    """Section 20: PHANTOM's grdisc (GR build, Kerr metric, global steps) and grsph's disc scene,
    alternately, repeats times each."""
    if phantom_dir() is None:
        return NOT_MEASURED
    # grdisc's default build is Newtonian with a precession term and individual steps
    with phantom_workspace("grdisc", ["GR=yes", "METRIC=kerr", "IND_TIMESTEPS=no"]) as (
        work,
        bindir,
    ):
        runs = alternate(
            repeats,
            lambda: phantom_disc(bindir, work / "run", npart, tmax, threads),
            lambda: grsph_disc(npart, tmax),
        )
    intro = (
        f"The tilted disc around an a = 0.9 hole (grdisc's defaults: {npart} particles from 4M to 160M, H/R "
        f"0.05, 3 degrees of tilt, cubic kernel, accretion radius 4M, Boyer-Lindquist), to t = {tmax:g}M with "
        f"global steps: PHANTOM's GR build of grdisc and grsph's disc scene, {threads} threads each, the two "
        f"alternated {repeats} times (best wall time, every run's in brackets). Particles: the mean of the first "
        "and last dumps' live gas; the last column is the largest change of the rings' tilt in degrees "
        "(20 shells, setups/disc.py: ring_axes), by grsph's measure for both."
    )
    return comparison_table(intro, runs)


def phantom_tde_setup(bindir: Path, rundir: Path, npart: int, spin: float) -> Path:
    """PHANTOM's grtde set up in a fresh rundir: its defaults (an n = 1.5 polytrope of 1 M_sun and
    1 R_sun, relaxed, on its beta = 5, e = 0.8 orbit from apocentre, a 1e6 M_sun hole) with npart
    particles, to 0.6 of its Newtonian orbital period (1.2 times its time to pericentre) in 12
    dumps, for spin a, each step's line in the log (iverbose = 1: its particle count); the initial
    dump's path."""
    _fresh(rundir)
    setup = [str(bindir / "phantomsetup"), "grtde"]
    _timed(setup, rundir, 1)  # writes grtde.setup with the defaults and stops
    _set_keys(rundir / "grtde.setup", {"np1": str(npart), "norbits": "0.6", "dumpsperorbit": "20"})
    _timed(setup, rundir, 2)  # relaxes the star, writes grtde.in and the initial dump
    _set_keys(rundir / "grtde.in", {"a": f"{spin}", "iverbose": "1"})
    return _initial_dump(rundir, "grtde")


def phantom_energy_error(out: str, scale: float) -> float:
    """The largest change of PHANTOM's total energy over a run, the energy it reports accreted
    added (its log's Etot and Eacc at each dump, four digits), in units of scale."""
    etot = [float(x) for x in re.findall(r"Etot=\s*([-+0-9.Ee]+)", out)]
    eacc = [float(x) for x in re.findall(r"Eacc=\s*([-+0-9.Ee]+)", out)]
    if not etot or len(etot) != len(eacc):
        raise SystemExit("PHANTOM's log does not give Etot and Eacc at every dump")
    total = [e + a for e, a in zip(etot, eacc, strict=True)]
    return max(abs(t - total[0]) for t in total) / scale


def _phantom_tde_rundir(setupdir: Path, rundir: Path) -> None:
    """A fresh rundir holding the grtde set-up of setupdir: its input file and initial dump."""
    _fresh(rundir)
    for f in [setupdir / "grtde.in", *setupdir.glob("grtde_00000*")]:
        shutil.copy2(f, rundir / f.name)


def _phantom_moved(out: str) -> int:
    """PHANTOM's particle-steps: the sum of its log's step lines' 'moved N'."""
    return sum(int(n) for n in re.findall(r"moved\s+(\d+)\s+in", out))


def phantom_tde(setupdir: Path, rundir: Path, bindir: Path, scale: float, threads: int) -> Run:
    """PHANTOM's grtde run from the set-up in setupdir (copied to a fresh rundir): its particle-
    steps summed from the log's step lines ('moved N'), its energy error in units of scale."""
    _phantom_tde_rundir(setupdir, rundir)
    wall, out = _timed([str(bindir / "phantom"), "grtde.in"], rundir, threads)
    moved = _phantom_moved(out)
    npart = int(re.search(r"npart\s*=\s*(\d+)", out).group(1))
    return Run(
        "PHANTOM", npart, round(moved / npart), wall, {"dE": phantom_energy_error(out, scale)}
    )


def grsph_tde(npart: int, spin: float, star_dir: Path, threads: int) -> Run:
    """grsph's tde scene, the same set-up (bench.tde_run): the whole run's wall time and
    particle-steps, its energy error in M_* Delta-epsilon."""
    from grsph.apps.bench import tde_run

    done = tde_run(npart, spin, 0.0, star_dir, threads)
    result = done["result"]
    n = done["particles"]
    return Run("grsph", n, round(result.steps_this_run / n), result.walltime, {"dE": done["de"]})


def start_pinned(cmd: list[str], cwd: Path, cpu: int, log: Path) -> subprocess.Popen:
    """cmd started on one OpenMP thread, pinned to core cpu (Linux), its output into log."""
    if not hasattr(os, "sched_setaffinity"):
        raise SystemExit("the time-sliced comparison pins processes to a core: Linux only")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    with log.open("w") as out:
        return subprocess.Popen(
            cmd,
            cwd=cwd,
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
            preexec_fn=lambda: os.sched_setaffinity(0, {cpu}),
        )


def _reaped(pid: int, status: int, usage, args: list[str]) -> float:
    """The CPU seconds (user + system) of a finished child, which must have succeeded."""
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise SystemExit(f"{' '.join(args)} failed (exit status {code})")
    return usage.ru_utime + usage.ru_stime


def time_sliced(
    first: Callable[[], subprocess.Popen], second: Callable[[], subprocess.Popen]
) -> tuple[float, list[float]]:
    """first once and second over and over while it runs, both pinned to one core, so that the
    kernel shares the core between them and each sees the same machine: on this shared host the
    speed drifts by up to 2x within an hour, and the same run started on the two cores at once
    differed by up to 8 %, while two copies of one run sharing a core agree to 0.5 %. Returns
    first's CPU seconds and those of each of second's runs (os.wait4: each child's own; the last
    run may outlast first, and then runs alone for a while)."""
    a = first()
    seconds: list[float] = []
    while True:
        b = second()
        seconds.append(_reaped(*os.wait4(b.pid, 0), b.args))
        pid, status, usage = os.wait4(a.pid, os.WNOHANG)
        if pid != 0:
            return _reaped(pid, status, usage, a.args), seconds


def tde_time_sliced(
    bindir: Path, setupdir: Path, rundir: Path, stars: Path, npart: int, spin: float, cpu: int = 0
) -> str:
    """Section 21 on one core: PHANTOM's grtde (its set-up in setupdir, run in rundir) and
    grsph's tde scene (its star in stars) sharing core cpu (time_sliced), grsph run as often as
    PHANTOM's one run lasts: each code's CPU time per particle-step, and their ratio."""
    from grsph.apps.bench import tde_energy_error, tde_energy_scale, tde_infile
    from grsph.evfile import read_ev

    _phantom_tde_rundir(setupdir, rundir)
    infile, first = tde_infile(npart, spin, 0.0, stars)
    grsph_run = Path(sys.executable).with_name("grsph-run")
    phantom_cpu, grsph_cpu = time_sliced(
        lambda: start_pinned([str(bindir / "phantom"), "grtde.in"], rundir, cpu, rundir / "log"),
        lambda: start_pinned(
            [str(grsph_run), infile.name, "--overwrite"], infile.parent, cpu, stars / "log"
        ),
    )
    out = (rundir / "log").read_text()
    phantom_steps = _phantom_moved(out)
    nsteps = read_ev(infile.with_suffix(".ev"))["nsteps"]
    rows = [
        (
            "PHANTOM",
            phantom_steps,
            [phantom_cpu],
            phantom_energy_error(out, tde_energy_scale(first)),
        ),
        (
            "grsph",
            int(nsteps[-1] - nsteps[0]),
            grsph_cpu,
            tde_energy_error(infile.with_suffix(".ev"), first),
        ),
    ]
    # grsph's last run outlasts PHANTOM's, alone on the core for a while: the others are compared
    shared = {code: cpus[:-1] if len(cpus) > 1 else cpus for code, _, cpus, _ in rows}
    cpu_of = {code: sum(c) / len(c) for code, c in shared.items()}
    per_step = {code: 1e6 * cpu_of[code] / steps for code, steps, _, _ in rows}
    lines = [
        f"The same two runs ({npart} particles, a = {spin:g}) sharing one core (both pinned to it, one "
        "thread each, so that both see the same machine): PHANTOM's once, grsph's over and over while "
        "PHANTOM's lasts. CPU seconds are each process's own (user + system, start-up and dumps "
        "included): grsph's the mean of its runs that shared the core throughout (every run's in "
        "brackets; the last one ran on after PHANTOM's had ended).",
        "",
        "| code | particle-steps | CPU [s] | CPU per particle-step [us] | rate / PHANTOM's | "
        "max dE/(M Delta-eps) |",
        "|---|---|---|---|---|---|",
    ]
    for code, steps, cpus, de in rows:
        each = ", ".join(f"{c:.1f}" for c in cpus)
        lines.append(
            f"| {code} | {steps} | {cpu_of[code]:.1f} ({each}) | {per_step[code]:.2f} | "
            f"{per_step['PHANTOM'] / per_step[code]:.2f} | {de:.3e} |"
        )
    return "\n".join(lines)


def tde_side_by_side(
    npart: int = 20_000, spin: float = 0.0, repeats: int = 2, threads: int = 2
) -> str:
    """Section 21: PHANTOM's grtde (GR, self-gravity, individual steps) and grsph's tde scene,
    alternately, repeats times each, then both sharing one core (tde_time_sliced); each code's
    star relaxed once, by its own set-up."""
    if phantom_dir() is None:
        return NOT_MEASURED
    from grsph.apps.bench import tde_energy_scale, tde_infile

    with phantom_workspace("grtde") as (work, bindir):
        phantom_tde_setup(bindir, work / "setup", npart, spin)
        stars = work / "grsph"
        stars.mkdir()
        scale = tde_energy_scale(tde_infile(npart, spin, 0.0, stars)[1])  # relaxes the star
        runs = alternate(
            repeats,
            lambda: phantom_tde(work / "setup", work / "run", bindir, scale, threads),
            lambda: grsph_tde(npart, spin, stars, threads),
        )
        one_core = tde_time_sliced(bindir, work / "setup", work / "sliced", stars, npart, spin)
    intro = (
        f"A tidal disruption with self-gravity and individual steps, {npart} particles, a = {spin:g}: PHANTOM's "
        "grtde with its defaults (beta = 5, e = 0.8 from apocentre, its relaxed n = 1.5 star) to 0.6 of its "
        "orbital period, and grsph's tde scene with the same star and elements to 1.2 times its time to "
        f"pericentre, {threads} threads each, the two alternated {repeats} times (best wall time, every run's "
        "in brackets). Steps are particle-steps per particle (PHANTOM's summed from its log's step lines). "
        "The last column is the largest change of the total energy over the run, the accreted energy "
        "included, in M_* Delta-epsilon (PHANTOM's from its log's Etot + Eacc at the dumps, to four digits)."
    )
    return comparison_table(intro, runs) + "\n\n" + one_core
