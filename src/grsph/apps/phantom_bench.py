"""Side by side with PHANTOM on this machine: builds PHANTOM's GR code from a source checkout
(PHANTOM_DIR), runs its srshock set-up (Marti & Mueller's problem 1 as a 3D close-packed slab,
quintic kernel) and grsph's matching slab alternately, each with the same threads, and reports
particle-steps per second, time to solution and L1(rho) at the same time for both.

PHANTOM is run, never copied: its set-up is driven through its own prompts and input file.
Absolute rates do not carry from one machine to another; the ratios measured here do."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from grsph.phantom import read_phantom

#: PHANTOM's answers for its shock set-up: case 10 (relativistic Sod), 1 (mildly relativistic:
#: rho 10, P 40/3 | rho 1, P 1e-6, Marti & Mueller's problem 1), then the resolution nx
SRSHOCK_ANSWERS = "10\n1\n{nx}\n"


@dataclass
class Run:
    """One timed run: particles, steps, wall seconds, L1(rho) over |x| < 0.4 at the end time."""

    code: str
    particles: int
    steps: int
    wall: float
    l1_rho: float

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


def build_phantom(src: Path, setup: str, dest: Path) -> Path:
    """Build PHANTOM's phantom and phantomsetup for SETUP=setup (gfortran, OpenMP) and copy the
    two binaries to dest (each set-up needs its own build: they overwrite each other in bin/)."""
    dest.mkdir(parents=True, exist_ok=True)
    (src / "bin").mkdir(exist_ok=True)
    args = [f"SETUP={setup}", "SYSTEM=gfortran", "OPENMP=yes"]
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
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=cwd, env=env, input=stdin, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(
            f"{' '.join(cmd)} in {cwd} failed:\n{done.stdout[-2000:]}{done.stderr[-2000:]}"
        )
    return wall, done.stdout


def phantom_setup(bindir: Path, rundir: Path, nx: int, tmax: float) -> Path:
    """PHANTOM's srshock set up at resolution nx in a fresh rundir, its input file set to run to
    tmax with one full dump at the end; the initial dump's path."""
    if rundir.exists():
        shutil.rmtree(rundir)
    rundir.mkdir(parents=True)
    setup = [str(bindir / "phantomsetup"), "shock"]
    _timed(setup, rundir, 1, SRSHOCK_ANSWERS.format(nx=nx))  # the prompts: writes shock.setup
    _timed(setup, rundir, 1)  # reads it: writes shock.in and the initial dump
    _set_keys(rundir / "shock.in", {"tmax": f"{tmax}", "dtmax": f"{tmax}", "nfulldump": "1"})
    initial = [p for p in rundir.glob("shock_00000*")]
    if not initial:
        raise SystemExit(f"PHANTOM's set-up wrote no initial dump in {rundir}")
    return initial[0]


def phantom_srshock(bindir: Path, rundir: Path, nx: int, tmax: float, threads: int) -> Run:
    """PHANTOM's srshock at resolution nx run to tmax: L1(rho) over |x| < 0.4 against the exact
    solution (phantom_l1_rho)."""
    phantom_setup(bindir, rundir, nx, tmax)
    wall, out = _timed([str(bindir / "phantom"), "shock.in"], rundir, threads)
    steps = [int(s) for s in re.findall(r"Since code start:\s*(\d+) timesteps", out)]
    if not steps:
        raise SystemExit(f"PHANTOM's output in {rundir} does not give its number of steps")
    final = rundir / "shock_00001"
    return Run(
        "PHANTOM", len(read_phantom(final).arrays["x"][1]), steps[-1], wall, phantom_l1_rho(final)
    )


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
        l1_errors(d)["rho"],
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
    src = phantom_dir()
    if src is None:
        return "Not measured in this run: set PHANTOM_DIR to a PHANTOM source checkout (`make bench-phantom`)."
    with tempfile.TemporaryDirectory(prefix="grsph-phantom-") as tmp:
        work = Path(tmp)
        bindir = build_phantom(src, "srshock", work / "srshock")
        pf = read_phantom(phantom_setup(bindir, work / "run", nx, tmax))
        nyz = matching_nyz(nx, len(pf.arrays["x"][1]), work / "probe")
        runs: dict[str, list[Run]] = {}
        for _ in range(repeats):
            for r in (
                phantom_srshock(bindir, work / "run", nx, tmax, threads),
                grsph_slab(nx, nyz, tmax, threads, 1.0),
            ):
                runs.setdefault(r.code, []).append(r)
        own = grsph_slab(nx, nyz, tmax, threads, 0.0)
        runs.setdefault(own.code, []).append(own)
    best = {code: min(rs, key=lambda r: r.wall) for code, rs in runs.items()}
    ph = best["PHANTOM"]
    lines = [
        f"MM1 as a 3D close-packed slab (quintic kernel) to t = {tmax}, nx = {nx} across the left state: "
        f"PHANTOM's srshock, and grsph's slab with nyz = {nyz} (the same cross section); {threads} threads "
        f"each, the two alternated {repeats} times (best wall time, every run's in brackets), then grsph at its "
        "own slab hfact once.",
        "",
        "| code | particles | steps | wall [s] | particle-steps/s | rate / PHANTOM's | time to solution / PHANTOM's | L1(rho) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for code, r in best.items():
        walls = ", ".join(f"{x.wall:.0f}" for x in runs[code])
        lines.append(
            f"| {code} | {r.particles} | {r.steps} | {r.wall:.1f} ({walls}) | {r.rate:.3e} | "
            f"{r.rate / ph.rate:.2f} | {r.wall / ph.wall:.2f} | {r.l1_rho:.3e} |"
        )
    return "\n".join(lines)
