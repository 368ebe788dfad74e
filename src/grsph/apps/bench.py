"""``make bench``: speed against error, written to docs/benchmarks.md. Never part of the tests.

1. The precession orbit of docs/theory.md (reference values) (Schwarzschild, r_apo = 90, r_peri = 10):
   error in the apsidal advance per radial period against wall time, for the 2nd-order
   leapfrog and the 4th-order (Yoshida) step at four fixed step sizes.
2. Throughput: N test particles on circular orbits in Kerr (a = 0.9), particle-steps per
   second on 1 and 2 OpenMP threads.
3. 1D shock tubes (Marti & Mueller problems 1 and 2): L1 errors against wall time and
   particle-updates per second at several resolutions.
4. Density (tree build + neighbour search + h iteration) per particle, 1e4 to 1e6 particles,
   uniform and clustered, to show the cost stays flat.
5. 3D shock-tube slabs (MM1 at LP19's size, MM2): particle-updates per second on 1 and 2
   threads, and their L1 errors.
6. OpenMP efficiency of the SPH step, 1e4 to 1e6 particles (3D blast wave), 1 and 2 threads.
7. The injected Michel (Bondi) flow: L1 errors against wall time at four resolutions (up to
   1e5 particles), and the cost of the metric sub-steps against the SPH density and force.
8. The Fishbone-Moncrief torus: particle-updates per second at 2e4 and 1e5 particles, what the
   torus kept, and the same cost split.
9. Memory per particle of an SPH run.
10. OpenMP wait policies on an idle and a loaded machine (two other busy processes on the cores):
    small SPH runs with grsph's default (GOMP_SPINCOUNT = 1000), libgomp's (300000), a passive
    wait and one thread, alternated.
11. Self-gravity: tree force errors and cost against direct summation.
12. Stars: relaxation and the self-gravitating step.
13. Individual timesteps against global ones on the torus, the Michel flow and the blast.
14. Rendering: column density of 1e6 particles at 512^2 pixels, grsph's renderer against
    sarracen's.
15. LP19's blast wave (PHANTOM's srblast set-up) at three resolutions; the tilted disc of 1e5
    particles (PHANTOM's grdisc) with global and individual steps.
16. Tidal disruptions of 1e5-particle stars through the first pericentre.
"""

from __future__ import annotations

import contextlib
import os
import platform
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from grsph import core, params
from grsph.analytic import coordinates, kerr
from grsph.analytic import schwarzschild as sw
from grsph.analytic.polytrope import lane_emden
from grsph.apps.phantom_bench import disc_section, michel_section, srshock_section, tde_side_by_side
from grsph.variants import KERNELS

if TYPE_CHECKING:
    from grsph.dump import Dump


def _phantom_orbit():
    core.set_metric("schwarzschild")
    xyz, vxyz = np.array([[90.0, 0, 0]]), np.array([[0, 0.0521157, 0]])
    pxyz, h = np.zeros((1, 3)), np.ones(1)
    core.prim2cons_dust(xyz, vxyz, pxyz)
    energy = (1 - 2 / 90) / np.sqrt(1 - 2 / 90 - 0.0521157**2)
    return xyz, vxyz, pxyz, h, energy, pxyz[0, 1] * 90


def precession_error(n_per_orbit: int, iorder: int) -> tuple[float, float, int]:
    """(|error| in degrees, wall seconds, steps) for the precession orbit at dt = T_r/n."""
    xyz, vxyz, pxyz, h, energy, angmom = _phantom_orbit()
    t_r = sw.radial_period(energy, angmom)
    core.set_integrator(dtfixed=t_r / n_per_orbit, iorder=iorder)
    t_end = 1.25 * t_r
    # speed: one call over the whole interval, best of three
    walls = []
    for _ in range(3):
        x, v, p, hh = xyz.copy(), vxyz.copy(), pxyz.copy(), h.copy()
        t0 = time.perf_counter()
        steps = core.evolve_dust(0.0, t_end, x, p, v, hh)
        walls.append(time.perf_counter() - t0)
    # error: sample every T_r/100 to unwrap the azimuth, then the osculating apocentre
    x, v, p, hh = xyz.copy(), vxyz.copy(), pxyz.copy(), h.copy()
    phi, t = [], 0.0
    for k in range(1, 126):
        core.evolve_dust(t, k * t_r / 100, x, p, v, hh)
        t = k * t_r / 100
        phi.append(np.arctan2(x[0, 1], x[0, 0]))
    e, lor, vv = np.zeros(1), np.zeros(1), np.zeros((1, 3))
    core.cons2prim_dust(x, p, vv, e, lor)
    since = sw.azimuth_since_apocentre(
        np.linalg.norm(x[0]), e[0], x[0, 0] * p[0, 1] - x[0, 1] * p[0, 0], True
    )
    advance = np.unwrap(phi)[-1] - since - 2 * np.pi
    err = abs(np.degrees(advance - sw.precession_per_orbit(energy, angmom)))
    return err, min(walls), steps


def throughput(n: int, threads: int, tend: float = 200.0) -> float:
    """Particle-steps per second for n test particles on circular Kerr (a = 0.9) orbits, r in [6, 30]."""
    core.set_metric("kerr", 1.0, 0.9)
    core.set_integrator(accradius1=1.6)
    rng = np.random.default_rng(1)
    r = rng.uniform(6, 30, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    xyz, vxyz = np.zeros((n, 3)), np.zeros((n, 3))
    for i in range(n):
        xyz[i], vxyz[i] = coordinates.bl_to_cartesian(
            "kerr", 0.9, r[i], np.pi / 2, ph[i], phdot=float(kerr.omega_phi(r[i], 0.9))
        )
    pxyz, h = np.zeros((n, 3)), np.ones(n)
    core.prim2cons_dust(xyz, vxyz, pxyz)
    core.set_num_threads(threads)
    t0 = time.perf_counter()
    steps = core.evolve_dust(0.0, tend, xyz, pxyz, vxyz, h)
    wall = time.perf_counter() - t0
    core.set_num_threads(core.omp_max_threads() if threads else 1)
    return steps / wall


def shocktube_row(preset: str, nx: int, tmax: float = 0.4) -> tuple[dict[str, float], float, int]:
    """(L1 errors, wall seconds, particle-updates) of a 1D shock tube run to tmax."""
    import tempfile

    from grsph.scene import setup_and_run
    from grsph.setups import shocktube

    settings = [f"preset={preset}", f"nx={nx}", "ndumps=1", f"tmax={tmax}"]
    with tempfile.TemporaryDirectory() as tmp:
        d, result = setup_and_run("shocktube", settings, tmp)
    return shocktube.l1_errors(d), result.walltime, result.nsteps


def slab_run(
    preset: str,
    nx: int,
    nyz: int,
    tmax: float,
    threads: int,
    lattice: str = "closepacked",
    hfact: float = 0.0,
) -> tuple[object, object]:
    """(last dump, RunResult) of a 3D shock-tube slab (quintic) run to tmax (hfact 0: the scene's)."""
    import tempfile

    from grsph.scene import setup_and_run

    core.set_num_threads(threads)
    settings = [f"preset={preset}", f"nx={nx}", f"nyz={nyz}", "ndim=3", f"tmax={tmax}", "ndumps=1"]
    with tempfile.TemporaryDirectory() as tmp:
        d, result = setup_and_run(
            "shocktube", [*settings, f"lattice={lattice}", f"hfact={hfact}"], tmp
        )
    core.set_num_threads(os.cpu_count() or 1)
    return d, result


def slab_speed(
    preset: str, nx: int, nyz: int, tmax: float, threads: int
) -> tuple[int, float, float, float]:
    """(particles, wall seconds, particle-updates/s, L1(rho)) of a 3D shock-tube slab (quintic) run to tmax."""
    from grsph.setups import shocktube

    d, result = slab_run(preset, nx, nyz, tmax, threads)
    rate = result.nsteps / result.walltime
    return d.particles.n, result.walltime, rate, shocktube.l1_errors(d)["rho"]


def transverse_speeds(d, window: float = 0.4) -> tuple[float, float]:
    """(rms, max) of sqrt(v_y^2 + v_z^2) over the live gas within ``window`` of the tube's centre."""
    inside = (np.abs(d.xyz[:, 0] - d.header["x0"]) < window) & (d.itype == 1)
    vperp = np.hypot(d.vxyz[inside, 1], d.vxyz[inside, 2])
    return float(np.sqrt(np.mean(vperp**2))), float(vperp.max())


def hydro_throughput(npartx: int, threads: int, nsteps: int = 3) -> tuple[int, float]:
    """(particles, particle-updates/s) of nsteps steps of the 3D blast wave with npartx^3 particles
    (quintic kernel, entropy form), the first density and force call excluded."""
    import tempfile

    from grsph import params, run
    from grsph.dump import read_dump
    from grsph.scene import setup

    with tempfile.TemporaryDirectory() as tmp:
        files = setup("blastwave", [f"npartx={npartx}"], tmp)
        values = params.read(files.infile, params.RUN_SCHEMA)
        d = read_dump(files.dumpfile)
    run.configure_core(values, d.header)
    core.set_num_threads(threads)
    stepper = run.HydroStepper(d, values)
    t, updates = 0.0, 0
    t0 = time.perf_counter()
    for _ in range(nsteps):  # one step per call: tout just short of t + dtnext
        tout = t + 0.999 * stepper.dtnext
        updates += stepper.advance(t, tout)
        t = tout
    wall = time.perf_counter() - t0
    core.set_num_threads(os.cpu_count() or 1)
    return d.particles.n, updates / wall


def step_split(d, values) -> tuple[float, float, float, float]:
    """Cost of one SPH step of dump d: (metric sub-steps per particle-step, microseconds per
    particle-sub-step, microseconds per particle of one density + force evaluation, fraction of the
    step's time outside one density + force). The sub-step cost is the difference between the step
    with C_force/10 (about ten times the sub-steps) and the step with C_force = 10 (one sub-step
    each), per extra sub-step."""
    from grsph import run

    def one_step(c_force: float) -> tuple[float, int, int]:
        vals = {g: dict(k) for g, k in values.items()}
        vals["timestep"]["C_force"] = c_force
        run.configure_core(vals, d.header)
        stepper = run.HydroStepper(copy_dump(d), vals)
        t0 = time.perf_counter()
        nupdates = stepper.advance(d.time, d.time + 0.999 * stepper.dtnext)
        return time.perf_counter() - t0, stepper.nsubsteps, nupdates

    run.configure_core(values, d.header)
    stepper = run.HydroStepper(copy_dump(d), values)
    t0 = time.perf_counter()
    core.derivs_hydro(stepper.p, stepper.pmass, stepper.ien)
    t_derivs = time.perf_counter() - t0
    c_force = values["timestep"]["C_force"]
    t_step, nsub, nupd = min(one_step(c_force) for _ in range(2))
    t_many, nsub_many, _ = min(one_step(0.1 * c_force) for _ in range(2))
    t_one, nsub1, _ = min(one_step(10.0) for _ in range(2))
    per_sub = (t_many - t_one) / (nsub_many - nsub1)
    n = d.particles.n
    return nsub / nupd, 1e6 * per_sub, 1e6 * t_derivs / n, 1 - t_derivs / t_step


def copy_dump(d):
    """An independent copy of a dump's particles (a stepper changes them in place)."""
    import copy

    return copy.deepcopy(d)


def bondi_row(
    nfreq: int, metric: str = "schwarzschild", tmax: float = 20.0, threads: int = 0
) -> tuple[int, float, float, dict[str, float], tuple]:
    """The injected Michel flow to tmax (20M) on threads OpenMP threads (0: the machine's):
    (particles, wall seconds, particle-updates/s, L1 errors over 3M-15M, step_split of the final
    state)."""
    import tempfile

    from grsph import params, run
    from grsph.dump import read_dump
    from grsph.scene import setup
    from grsph.setups import bondi

    with tempfile.TemporaryDirectory() as tmp:
        files = setup(
            "bondi",
            ["solution=michel", f"nfreq={nfreq}", f"metric={metric}", f"tmax={tmax}", "ndumps=1"],
            tmp,
        )
        values = params.read(files.infile, params.RUN_SCHEMA)
        if threads:
            core.set_num_threads(threads)
        result = run.run(files.infile, progress=False)
        core.set_num_threads(os.cpu_count() or 1)
        d = read_dump(result.dumps[-1])
    rate = result.nsteps / result.walltime
    return d.particles.n, result.walltime, rate, bondi.l1_errors(d), step_split(d, values)


def torus_row(
    npart: int, spin: float, norbits: float, solver: tuple[str, str, float]
) -> tuple[int, float, float, float, float, tuple]:
    """The FM torus (r_in = 6, r_max = 12, Kerr BL) with solver = (kernel, viscosity, alpha) run for
    norbits at r_max: (particles, wall seconds, particle-updates/s, profile error, density-maximum
    change since the first dump, step_split of the final state)."""
    import tempfile

    from grsph import params, run
    from grsph.dump import read_dump
    from grsph.scene import setup
    from grsph.setups import torus

    with tempfile.TemporaryDirectory() as tmp:
        kernel, viscosity, alpha = solver
        settings = [f"npart={npart}", f"spin={spin}", f"norbits={norbits}", "ndumps=10"]
        settings += [f"kernel={kernel}", f"viscosity={viscosity}", f"alpha={alpha}"]
        files = setup("torus", settings, tmp)
        values = params.read(files.infile, params.RUN_SCHEMA)
        values["timestep"]["ind_timesteps"] = False  # this section's rows: global steps
        params.write(files.infile, values, params.RUN_SCHEMA, "bench")
        result = run.run(files.infile, progress=False)
        first, d = read_dump(result.dumps[0]), read_dump(result.dumps[-1])
    rate = result.nsteps / result.walltime
    dmax = torus.density_maximum(d) / torus.density_maximum(first) - 1
    return d.particles.n, result.walltime, rate, torus.profile_error(d), dmax, step_split(d, values)


def scene_run(name: str, settings: list[str], **timestep) -> tuple:
    """Set scene ``name`` up with ``settings`` in a temporary directory, set the &timestep keys
    given and run it: (first dump, last dump, RunResult, .ev columns)."""
    import tempfile

    from grsph import params, run
    from grsph.dump import read_dump
    from grsph.evfile import read_ev
    from grsph.scene import setup

    with tempfile.TemporaryDirectory() as tmp:
        files = setup(name, settings, tmp)
        values = params.read(files.infile, params.RUN_SCHEMA)
        values["timestep"].update(timestep)
        params.write(files.infile, values, params.RUN_SCHEMA, "bench")
        result = run.run(files.infile, progress=False)
        first, last = read_dump(files.dumpfile), read_dump(result.dumps[-1])
        ev = read_ev(Path(tmp) / f"{name}.ev")
    return first, last, result, ev


def timestep_problems() -> dict[str, tuple[str, list[str], Callable]]:
    """Section 13's problems: label -> (scene, settings, errors(first, last, ev) -> text)."""
    from grsph.setups import bondi, torus

    def torus_errors(first, last, ev) -> str:
        dmax = torus.density_maximum(last) / torus.density_maximum(first) - 1
        de = np.abs(ev["etot"] / ev["etot"][0] - 1).max()
        dl = np.abs(ev["angmomz"] / ev["angmomz"][0] - 1).max()
        return (
            f"profile {torus.profile_error(last):.4f}, d(max) {dmax:+.4f}, dE {de:.1e}, dL {dl:.1e}"
        )

    def michel_errors(first, last, ev) -> str:
        e = bondi.l1_errors(last)
        return f"L1 rho {e['rho']:.4f}, v_r {e['v']:.4f}, u {e['u']:.4f}"

    def blast_errors(first, last, ev) -> str:
        rho = last.particles.fluid["dens"]
        top = rho > np.quantile(rho, 0.98)
        rshock = np.average(np.linalg.norm(last.xyz[top], axis=1), weights=rho[top])
        de = np.abs(ev["etot"] / ev["etot"][0] - 1).max()
        return f"shock radius {rshock:.4f}, max Lorentz {ev['lorentzmax'][-1]:.3f}, dE {de:.1e}"

    return {
        "torus 1e5, a = 0.9375, one orbit": (
            "torus",
            ["npart=100000", "norbits=1", "ndumps=4"],
            torus_errors,
        ),
        # dtmax = 0.25M (80 outputs): with longer steps the outer inflow's particles keep their
        # density for up to dtmax while they fall (L1 v_r 16 % above the global run's at dtmax = 10M,
        # 7 % at 1M, equal at 0.25M); the global run is the same at any dtmax
        "Michel flow, nfreq = 25 (1.2e5 particles), to 20M, dtmax = 0.25M": (
            "bondi",
            ["solution=michel", "nfreq=25", "tmax=20", "ndumps=80"],
            michel_errors,
        ),
        "3D blast into cold gas, 40^3, to t = 0.2": (
            "blastwave",
            ["npartx=40", "tmax=0.2", "ndumps=1"],
            blast_errors,
        ),
    }


def timestep_section() -> str:
    """Section 13: global against individual timesteps on the same problems, run alternately:
    wall time, particle-updates and their rate, and each problem's error measures."""
    rows = []
    for label, (name, settings, errors) in timestep_problems().items():
        for ind in (False, True):
            first, last, result, ev = scene_run(name, settings, ind_timesteps=ind)
            rows.append(
                [
                    label,
                    "individual" if ind else "global",
                    str(last.particles.n),
                    f"{result.walltime:.1f}",
                    f"{result.steps_this_run:.3e}",
                    f"{result.steps_this_run / result.walltime:.3e}",
                    f"{int(ev['ibinmin'][-1])}-{int(ev['ibinmax'][-1])}",
                    errors(first, last, ev),
                ]
            )
    return _table(
        [
            "problem",
            "steps",
            "particles",
            "wall [s]",
            "particle-updates",
            "updates/s",
            "bins",
            "errors",
        ],
        rows,
    )


def memory_per_particle(npartx: int = 40) -> float:
    """Peak resident memory per particle [bytes] of an SPH run (3D blast wave, npartx^3 particles, 3 steps),
    measured in a fresh process: everything allocated after the imports, divided by the particle count."""
    import subprocess
    import sys

    code = f"""
import tempfile
import grsph.core, grsph.run, grsph.scene, numpy
def kib(key):
    return int(next(l for l in open("/proc/self/status") if l.startswith(key)).split()[1])
open("/proc/self/clear_refs", "w").write("5")   # reset the peak (VmHWM) to the current size
base = kib("VmRSS")
tmp = tempfile.mkdtemp()
files = grsph.scene.setup("blastwave", ["npartx={npartx}", "ndumps=1", "tmax=0.002"], tmp)
grsph.run.run(files.infile, progress=False)
print((kib("VmHWM") - base) * 1024 / {npartx}**3)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


def density_cost(n: int, kind: str) -> float:
    """Microseconds per particle of one density call (tree, neighbours, h iteration from h = 1.3 h_exact)."""
    rng = np.random.default_rng(2)
    core.set_kernel("cubic", 3)
    core.set_density_params(1.2, 1e-4)
    core.set_boundaries((True, True, True), (0, 0, 0), (1, 1, 1))
    x = rng.random((n, 3))
    if kind == "clustered":  # a thin stream: 1e-2 wide in y and z, 1e4 times denser
        x[:, 1:] = 0.5 + 0.01 * rng.standard_normal((n, 2))
        x %= 1.0
    h = np.full(n, 1.2 * n ** (-1 / 3)) * (0.03 if kind == "clustered" else 1.0)
    rho, omega = np.zeros(n), np.zeros(n)
    core.density(x, 1.0 / n, h, rho, omega)  # converge h once
    h *= 1.3
    t0 = time.perf_counter()
    core.density(x, 1.0 / n, h, rho, omega)
    return (time.perf_counter() - t0) / n * 1e6


def gravity_set(n: int, kind: str) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, np.ndarray]:
    """(x, h, pmass, rho*, Omega) of about n particles of mass 1/n with their density (cubic kernel,
    hfact 1.2): a uniform random sphere of radius 1, or an n = 1.5 polytrope (M = R = 1) stretched
    from a lattice."""
    from grsph.spheres import stretched_shell

    core.set_metric("minkowski")
    core.set_kernel("cubic", 3)
    core.set_density_params(1.2, 1e-4)
    core.set_boundaries((False, False, False), (-1, -1, -1), (1, 1, 1))
    if kind == "uniform":
        rng = np.random.default_rng(5)
        x = rng.uniform(-1.0, 1.0, (2 * n, 3))
        x = np.ascontiguousarray(x[np.linalg.norm(x, axis=1) < 1.0][:n])
    else:
        x = np.ascontiguousarray(stretched_shell(0.0, 1.0, lane_emden(1.5).density, n))
    m = len(x)
    h = np.full(m, 1.2 * (4.0 / 3.0 * np.pi / m) ** (1 / 3))
    rho, omega = np.zeros(m), np.zeros(m)
    core.density(x, 1.0 / m, h, rho, omega)
    return x, h, 1.0 / m, rho, omega


def gravity_cost(args: tuple, repeats: int = 3) -> tuple[float, float]:
    """(wall, core) microseconds per particle of one tree gravity call (tree build included), best
    of ``repeats``; core time is the process's CPU time over all threads."""
    x = args[0]
    best = (np.inf, np.inf)
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        core.gravity(*args)
        best = min(best, (time.perf_counter() - w0, time.process_time() - c0))
    return 1e6 * best[0] / len(x), 1e6 * best[1] / len(x)


def force_errors(args: tuple, reference: np.ndarray) -> tuple[float, float, float]:
    """(median, 99th percentile, RMS) of the tree's relative force error against ``reference``."""
    _, g = core.gravity(*args)
    err = np.linalg.norm(g - reference, axis=1) / np.linalg.norm(reference, axis=1)
    return float(np.median(err)), float(np.percentile(err, 99)), float(np.sqrt(np.mean(err**2)))


def gravity_section() -> str:
    """Section 11: self-gravity cost per particle against N, and force error against cost."""
    rows = []
    for n in (10_000, 100_000, 1_000_000):
        row = [f"{n:.0e}"]
        for kind in ("uniform", "polytrope"):
            core.set_gravity(tree_accuracy=0.5)
            wall, cpu = gravity_cost(gravity_set(n, kind), repeats=3 if n < 1_000_000 else 1)
            row += [f"{wall:.1f}", f"{cpu:.1f}"]
        rows.append(row)
    cost = _table(
        [
            "particles",
            "uniform wall [us]",
            "uniform core [us]",
            "polytrope wall [us]",
            "polytrope core [us]",
        ],
        rows,
    )
    rows = []
    for kind in ("uniform", "polytrope"):
        args = gravity_set(20_000, kind)
        _, reference = core.gravity(*args, direct=True)
        for theta in (0.3, 0.5, 0.7, 0.9):
            core.set_gravity(tree_accuracy=theta)
            med, p99, rms = force_errors(args, reference)
            wall, cpu = gravity_cost(args)
            rows.append(
                [
                    kind,
                    f"{theta:g}",
                    f"{med:.1e}",
                    f"{p99:.1e}",
                    f"{rms:.1e}",
                    f"{wall:.1f}",
                    f"{cpu:.1f}",
                ]
            )
    core.set_gravity(tree_accuracy=0.5)
    errors = _table(
        ["set", "tree_accuracy", "median", "99th pct", "RMS", "wall [us]", "core [us]"], rows
    )
    return cost + "\n\nForce error against direct summation and cost, 2e4 particles:\n\n" + errors


def star_relaxation(npart: int, maxits: int) -> tuple[list[list[str]], object]:
    """Rows (iteration, density error, E_kin/|E_pot|, core-seconds so far) of relaxing an n = 1.5
    star of npart particles (the star scene's solver), and the relaxed star's particles."""
    from grsph.analytic.polytrope import PolytropicStar
    from grsph.relax import relax_star
    from grsph.setups import star as scene

    star = PolytropicStar(1.5, 1.0, 1.0, 5.0 / 3.0)
    p = scene._particles(star, npart, "cubic", 1, 1.2)
    c0, w0 = time.process_time(), time.perf_counter()
    res = relax_star(p, star, "cubic", 1.2, maxits=maxits)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    hist = res.history
    epot = 0.5 * float(p.massoftype[0] * p.fluid["phi"].sum())
    eth = float(p.massoftype[0] * p.fluid["u"].sum())
    marks = [k for k in (0, 50, 100, 200, 400) if k < res.iterations] + [res.iterations]
    rows = [
        [
            str(p.n),
            str(int(hist[k, 0])),
            f"{100 * hist[k, 1]:.2f}",
            "-" if k == 0 else f"{hist[k, 2]:.1e}",
            f"{cpu * k / max(res.iterations, 1):.0f}",
        ]
        for k in marks
    ]
    last = rows[-1]
    last[1] += " (converged)" if res.converged else " (maxits)"
    last.append(
        f"E_pot {epot / (-6 / 7):.4f} of -(6/7)GM^2/R, E_th/E_pot {eth / abs(epot):.4f}, wall {wall:.0f} s"
    )
    return rows, p


def star_step_cost(p, nsteps: int = 3, skip: int = 0) -> float:
    """Core microseconds per particle-step of the self-gravitating SPH step (Minkowski, cubic
    kernel, entropy form) of the star p, over nsteps steps after the first force evaluation and
    ``skip`` untimed steps; p is advanced in place (a second call goes on from there)."""
    from grsph import run
    from grsph.dump import Dump

    values = params.defaults(params.RUN_SCHEMA)
    values["metric"]["metric"] = "minkowski"
    values["eos"]["ieos"] = 2
    values["kernel"]["kernel"] = "cubic"
    values["density"]["hfact"] = 1.2
    values["gravity"]["selfgravity"] = True
    header = {"ndim": 3, "periodic": np.zeros(3), "xmin": -np.ones(3), "xmax": np.ones(3)}
    header["time"] = 0.0
    run.configure_core(values, header)
    stepper = run.HydroStepper(Dump(header, p, {}), values)
    t = 0.0
    for k in range(skip + nsteps):
        if k == skip:
            c0, updates = time.process_time(), 0
        tout = t + 0.999 * stepper.dtnext
        n = stepper.advance(t, tout)
        if k >= skip:
            updates += n
        t = tout
    return 1e6 * (time.process_time() - c0) / updates


def star_section() -> str:
    """Section 12: relaxing n = 1.5 stars (2e4 particles to the stopping rule, 1e5 for 200
    iterations) and the self-gravitating step at 1e5 particles."""
    rows, _ = star_relaxation(20_000, 1000)
    big, p = star_relaxation(100_000, 200)
    table = _table(
        ["particles", "iteration", "density error [%]", "E_kin/|E_pot|", "core-s", "end state"],
        [r + [""] * (6 - len(r)) for r in rows + big],
    )
    return (
        table
        + "\n\nSelf-gravitating SPH step of the relaxed 1e5-particle star left alone, core time per"
        + f" particle-step: {star_step_cost(p):.1f} us over its first three steps, {star_step_cost(p, skip=10):.1f} us"
        + " over steps 14-16 (the first four steps from rest take two force evaluations each, as the"
        + " corrector's test is relative to the rms momentum, still tiny; from the fifth on, one)."
    )


def render_set(npartx: int, kernel: str) -> tuple[np.ndarray, ...]:
    """A jittered cubic lattice of npartx^3 particles in the unit box (x, y, z, h, m), total mass 1."""
    g = (np.arange(npartx) + 0.5) / npartx - 0.5
    xyz = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1)
    xyz += np.random.default_rng(1).normal(0, 0.1 / npartx, xyz.shape)
    n = xyz.shape[1]
    h = np.full(n, KERNELS[kernel].hfact / npartx)
    return (*(np.ascontiguousarray(c) for c in xyz), h, np.full(n, 1.0 / n))


def render_times(
    npartx: int, kernel: str, npix: int, repeats: int = 3
) -> tuple[float, float, float]:
    """Best wall times of grsph's column density (render.f90) and sarracen's interpolate_3d_proj
    of the same particles at npix^2 pixels, timed alternately after one warm-up each (numba
    compiles on its first call), and their largest relative difference inside the box."""
    import pandas as pd
    import sarracen

    from grsph.interop import sarracen_kernel

    x, y, z, h, m = render_set(npartx, kernel)
    sdf = sarracen.SarracenDataFrame(
        pd.DataFrame({"x": x, "y": y, "z": z, "h": h, "m": m, "rho": np.ones_like(m)}),
        params={"hfact": KERNELS[kernel].hfact},
    )
    sdf.kernel = sarracen_kernel(kernel)
    core.set_kernel(kernel, 3)

    def ours() -> np.ndarray:
        img, _, ierr = core.api.api_render(
            0, x, y, z, h, m, m, 0.0, -0.5, -0.5, 1.0 / npix, npix, npix
        )
        core.check(ierr, 0, "render")
        return img.T

    def theirs() -> np.ndarray:
        return sarracen.interpolate_3d_proj(
            sdf, "rho", x_pixels=npix, y_pixels=npix, xlim=(-0.5, 0.5), ylim=(-0.5, 0.5),
            dens_weight=False, normalize=False,
        )  # fmt: skip

    a, b = ours(), theirs()
    times: dict[str, list[float]] = {"ours": [], "theirs": []}
    for _ in range(repeats):
        for name, fn in (("ours", ours), ("theirs", theirs)):
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    inner = slice(npix // 8, npix - npix // 8)
    diff = float(np.abs(b[inner, inner] / a[inner, inner] - 1).max())
    return min(times["ours"]), min(times["theirs"]), diff


def render_section() -> str:
    """Section 14: column-density maps of 1e6 particles at 512^2 pixels, ours against sarracen's."""
    rows = []
    for kernel in ("cubic", "quintic"):
        ours, theirs, diff = render_times(100, kernel, 512)
        rows.append(
            [
                kernel,
                "1e6",
                "512^2",
                f"{ours:.2f}",
                f"{theirs:.2f}",
                f"{theirs / ours:.1f}",
                f"{diff:.1e}",
            ]
        )
    return _table(
        [
            "kernel",
            "particles",
            "pixels",
            "grsph [s]",
            "sarracen [s]",
            "ratio",
            "max rel. difference",
        ],
        rows,
    )


def lp19_section() -> str:
    """Section 15: LP19's blast wave as PHANTOM's srblast sets it up, at three resolutions, and the
    tilted disc of 1e5 particles (PHANTOM's grdisc) with global and individual steps."""
    from grsph.setups.blastwave import shell_radii
    from grsph.setups.disc import largest_tilt_change

    rows = []
    for npartx in (20, 30, 40):
        settings = [
            f"npartx={npartx}",
            "lattice=closepacked",
            "smoothfac=0.1",
            "alphau=0.1",
            "ndumps=1",
        ]
        _, last, result, _ = scene_run("blastwave", settings)
        v = np.linalg.norm(last.vxyz, axis=1)
        r = shell_radii(last.xyz, last.particles.fluid["dens"], np.zeros(3))
        steps = result.steps_this_run / last.particles.n
        rows.append([str(npartx), str(last.particles.n), f"{(1 / np.sqrt(1 - v**2)).max():.2f}",
                     f"{r.mean():.4f}", f"{r.std() / r.mean():.1e}", f"{steps:.0f}",
                     f"{result.walltime:.1f}", f"{result.steps_this_run / result.integration_time:.3g}"])  # fmt: skip
    blast = _table(
        [
            "across",
            "particles",
            "max Lorentz",
            "shell r",
            "shell spread",
            "steps",
            "wall [s]",
            "updates/s",
        ],
        rows,
    )
    rows = []
    for ind in (False, True):
        settings = ["tmax=20", "ndumps=1", f"ind_timesteps={'true' if ind else 'false'}"]
        first, last, result, _ = scene_run("disc", settings)
        rows.append(["individual" if ind else "global", str(last.particles.n), f"{result.walltime:.1f}",
                     f"{result.steps_this_run / result.integration_time:.3g}",
                     f"{largest_tilt_change(first, last):.2f}"])  # fmt: skip
    disc = _table(
        ["steps", "particles", "wall [s] to t = 20M", "updates/s", "largest tilt change [deg]"],
        rows,
    )
    return blast + "\n\n" + disc


def tde_infile(npart: int, spin: float, inclination: float, star_dir: Path) -> tuple[Path, Dump]:
    """The tidal disruption of tde_run (beta = 5, e = 0.8, from apocentre, to 1.2 times its time
    to pericentre in 12 dumps) set up in star_dir, where the relaxed star is kept for the next:
    its input file and its initial dump."""
    from grsph.dump import read_dump
    from grsph.scene import setup

    settings = [f"npart={npart}", f"spin={spin}", f"inclination={inclination}"]
    prefix = f"tde_a{spin:g}_i{inclination:g}"
    first = read_dump(setup("tde", settings, star_dir, prefix).dumpfile)  # relaxes the star once
    tmax = 1.2 * float(first.header["tde_tperi"])
    files = setup("tde", [*settings, f"tmax={tmax!r}", "ndumps=12"], star_dir, prefix)
    return files.infile, first


def tde_energy_scale(first: Dump) -> float:
    """M_* Delta-epsilon of a tidal disruption, from its initial dump's header: the unit of its
    energy errors."""
    return float(first.header["star_mass"]) * float(first.header["tde_deps"])


def tde_energy_error(evfile: Path, first: Dump) -> float:
    """The largest change of a tidal disruption's total energy (its .ev's etot, the accreted
    energy included) in units of M_* Delta-epsilon (tde_energy_scale)."""
    from grsph.evfile import read_ev

    etot = read_ev(evfile)["etot"]
    return float(np.abs(etot - etot[0]).max() / tde_energy_scale(first))


def tde_run(npart: int, spin: float, inclination: float, star_dir: Path, threads: int = 0) -> dict:
    """One tidal disruption (tde_infile) run here: the run's result, its particle-steps, the
    largest total-energy error in M_* Delta-epsilon, the step bins and the bound fraction.
    threads > 0 sets the OpenMP threads of the run."""
    from grsph import run as runmod
    from grsph.evfile import read_ev

    infile, first = tde_infile(npart, spin, inclination, star_dir)
    if threads > 0:
        core.set_num_threads(threads)
    result = runmod.run(infile, progress=False, overwrite=True)  # a repeat replaces the last
    evfile = infile.with_suffix(".ev")
    ev = read_ev(evfile)
    return {
        "result": result,
        "particles": first.particles.n,
        "de": tde_energy_error(evfile, first),
        "bins": f"{int(ev['ibinmin'][-1])}-{int(ev['ibinmax'].max())}",
        "bound": float(ev["mbound"][-1] / ev["mass"][-1]),
    }


def tde_row(npart: int, spin: float, inclination: float, star_dir: Path) -> list[str]:
    """A row of section 16: tde_run's wall time, particle-updates per second, step bins, energy
    error in Delta-epsilon and bound fraction."""
    done = tde_run(npart, spin, inclination, star_dir)
    result = done["result"]
    return [f"{npart}", f"{spin:g}", f"{inclination:g}", f"{result.walltime:.0f}",
            f"{result.steps_this_run / result.integration_time:.3g}", done["bins"], f"{done['de']:.2e}",
            f"{done['bound']:.3f}"]  # fmt: skip


def tde_section() -> str:
    """Section 16: tidal disruptions of 1e5-particle stars (beta = 5, e = 0.8, a = 0.9, in the
    equator and inclined 60 deg) through the first pericentre."""
    import tempfile

    with tempfile.TemporaryDirectory() as stars:
        rows = [tde_row(100_000, 0.9, incl, Path(stars)) for incl in (0.0, 60.0)]
    return _table(
        [
            "particles",
            "a",
            "inclination",
            "wall [s]",
            "updates/s",
            "bins",
            "max dE/(M Delta-eps)",
            "bound",
        ],
        rows,
    )


def cons2prim_states(
    metric: str, spin: float, r: float, lorentz: float, u: float, n: int, seed: int = 1
) -> tuple[np.ndarray, ...]:
    """(xyz, v, rho, u) of n gas states at radius r (random directions of position and motion)
    whose normal-frame Lorentz factor is ``lorentz``: V^i of norm sqrt(1 - 1/W^2) in the spatial
    metric, v^i = alpha V^i - beta^i."""
    from grsph.analytic.coordinates import position

    rng = np.random.default_rng(seed)
    th, ph = np.arccos(rng.uniform(-0.95, 0.95, n)), rng.uniform(0, 2 * np.pi, n)
    core.set_metric(metric, 1.0, spin)
    xyz = np.array([position(metric, spin, r, t, p) for t, p in zip(th, ph, strict=True)])
    gcov, gcon, _ = core.metric_at(xyz)
    alpha = 1 / np.sqrt(-gcon[:, 0, 0])
    beta = -gcon[:, 1:, 0] / gcon[:, 0, 0][:, None]
    d = rng.normal(size=(n, 3))
    d /= np.sqrt(np.einsum("ni,nij,nj->n", d, gcov[:, 1:, 1:], d))[:, None]
    v = alpha[:, None] * np.sqrt(1 - 1 / lorentz**2) * d - beta
    return np.ascontiguousarray(xyz), np.ascontiguousarray(v), np.ones(n), np.full(n, u)


def cons2prim_cost(
    states: tuple[np.ndarray, ...], ien: str, gamma: float = 5.0 / 3.0, repeats: int = 3
) -> tuple[float, float]:
    """(us per state on one thread, best of ``repeats``; max |u/u_exact - 1|) of recovering the
    states from their conserved variables, each guess 1 % off (as a previous step leaves it)."""
    xyz, v, rho, u = states
    n = len(rho)
    rs, p, en = np.zeros(n), np.zeros((n, 3)), np.zeros(n)
    core.prim2cons(xyz, v, rho, u, ien, rs, p, en)
    core.set_num_threads(1)
    best = np.inf
    for _ in range(repeats):
        w = (1 + gamma * u) * 1.01
        v2, d2, u2, pr = np.zeros((n, 3)), np.zeros(n), np.zeros(n), np.zeros(n)
        t0 = time.perf_counter()
        core.cons2prim(xyz, rs, p, en, ien, w, v2, d2, u2, pr)
        best = min(best, time.perf_counter() - t0)
    core.set_num_threads(os.cpu_count() or 1)
    return best / n * 1e6, float(np.abs(u2 / u - 1).max())


def cons2prim_section() -> str:
    """Section 17: cons2prim's cost per state against the Lorentz factor, both energy variables."""
    core.set_eos(2, 5.0 / 3.0)
    rows = []
    for metric, spin, r in (("minkowski", 0.0, 5.0), ("kerrschild", 0.9, 1.6), ("kerr", 0.9, 2.5)):
        for lorentz in (1.5, 10.0, 100.0, 1000.0):
            for u in (1.0, 1e-4):
                states = cons2prim_states(metric, spin, r, lorentz, u, 20000)
                cells = []
                for ien in ("entropy", "energy"):
                    cost, err = cons2prim_cost(states, ien)
                    cells += [f"{cost:.3f}", f"{err:.1e}"]
                rows.append([metric, f"{r:g}", f"{lorentz:g}", f"{u:g}", *cells])
    return _table(
        [
            "metric",
            "r [M]",
            "Gamma",
            "u",
            "entropy [us/state]",
            "max du/u",
            "energy [us/state]",
            "max du/u",
        ],
        rows,
    )


def _table(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def precession_section() -> str:
    """Section 1: apsidal-precession error against wall time, both orders."""
    rows = []
    for iorder, ns in ((2, (1000, 2000, 4000, 8000)), (4, (250, 500, 1000, 2000))):
        for n in ns:
            err, wall, steps = precession_error(n, iorder)
            rows.append(
                [
                    str(iorder),
                    str(n),
                    f"{err:.3e}",
                    f"{1e3 * wall:.3f}",
                    f"{steps / wall:.3e}",
                    f"{err * wall:.2e}",
                ]
            )
    return _table(
        ["order", "N steps per T_r", "error [deg]", "wall [ms]", "steps/s", "error x wall"], rows
    )


def throughput_section() -> str:
    """Section 2: test-particle throughput on 1 and all threads."""
    rows, maxthreads = [], core.omp_max_threads()
    for n in (10_000, 100_000):
        one = throughput(n, 1)
        rows.append([str(n), "1", f"{one:.3e}", "1.00"])
        if maxthreads > 1:
            many = throughput(n, maxthreads)
            rows.append([str(n), str(maxthreads), f"{many:.3e}", f"{many / one:.2f}"])
    return _table(["particles", "threads", "particle-steps/s", "speed-up"], rows)


def shocktube_section() -> str:
    """Section 3: 1D MM1 and MM2 errors against wall time; then both energy variables side by side."""
    rows = []
    for preset, nxs in (("mm1", (100, 200, 400, 800)), ("mm2", (100, 200, 400))):
        for nx in nxs:
            err, wall, nup = shocktube_row(preset, nx)
            rows.append(
                [
                    preset,
                    str(nx),
                    f"{err['rho']:.3e}",
                    f"{err['v']:.3e}",
                    f"{err['p']:.3e}",
                    f"{wall:.2f}",
                    f"{nup / wall:.3e}",
                ]
            )
    table = _table(
        ["problem", "nx", "L1(rho)", "L1(v)", "L1(P)", "wall [s]", "particle-updates/s"], rows
    )
    return table + "\n\n" + energy_forms_table()


#: the tubes of the energy-variable comparison: name, settings, end time
ENERGY_FORM_TUBES = (
    ("mm1", ["preset=mm1"], 0.4),
    ("mm2", ["preset=mm2"], 0.4),
    *(
        (f"wall shock, Gamma = {1 / np.sqrt(1 - v * v):.3g}", [
            "preset=custom", "rhol=1", "rhor=1", f"pl={p}", f"pr={p}", f"vxl={v}", f"vxr={-v}",
        ], 0.2)
        for v, p in ((0.99, 0.01), (0.99999, 1e-4))
    ),
)  # fmt: skip


def energy_forms_table(nx: int = 400) -> str:
    """L1 errors, the total energy's relative change and wall time of each tube of
    ENERGY_FORM_TUBES in the entropy and the energy form."""
    import tempfile

    from grsph.evfile import read_ev
    from grsph.scene import setup_and_run
    from grsph.setups import shocktube

    rows = []
    for name, settings, tmax in ENERGY_FORM_TUBES:
        for ien in ("entropy", "energy"):
            with tempfile.TemporaryDirectory() as tmp:
                args = [*settings, f"nx={nx}", f"tmax={tmax}", "ndumps=1", f"ien_type={ien}"]
                d, result = setup_and_run("shocktube", args, tmp)
                etot = read_ev(Path(tmp) / "shocktube.ev")["etot"]
            err = shocktube.l1_errors(d)
            rows.append(
                [
                    name,
                    ien,
                    *(f"{err[k]:.3e}" for k in ("rho", "v", "p")),
                    f"{etot[-1] / etot[0] - 1:.1e}",
                    f"{result.walltime:.2f}",
                ]
            )
    return _table(
        ["problem (nx = 400)", "energy variable", "L1(rho)", "L1(v)", "L1(P)", "dE/E", "wall [s]"],
        rows,
    )


def density_section() -> str:
    """Section 4: density cost per particle, uniform and clustered."""
    rows = [
        [str(n), f"{density_cost(n, 'uniform'):.2f}", f"{density_cost(n, 'clustered'):.2f}"]
        for n in (10_000, 100_000, 1_000_000)
    ]
    return _table(["particles", "uniform [us/particle]", "clustered stream [us/particle]"], rows)


def slab_section() -> str:
    """Section 5: 3D MM1 and MM2 slabs, speed and error; then the lattices' accuracy, 3D against 1D."""
    rows, one, maxthreads = [], None, core.omp_max_threads()
    for preset, nx, nyz, tmax, threads in (
        ("mm1", 256, 8, 0.1, 1),
        ("mm1", 256, 8, 0.1, maxthreads),
        ("mm2", 50, 6, 0.4, maxthreads),
    ):
        npart, wall, rate, l1 = slab_speed(preset, nx, nyz, tmax, threads)
        if preset == "mm1" and threads == 1:
            one = rate
        speedup = f"{rate / one:.2f}" if preset == "mm1" and one else ""
        rows.append(
            [
                preset,
                str(nx),
                str(npart),
                str(tmax),
                str(threads),
                f"{wall:.1f}",
                f"{rate:.3e}",
                speedup,
                f"{l1:.3e}",
            ]
        )
    speed = _table(
        [
            "problem",
            "nx",
            "particles",
            "t",
            "threads",
            "wall [s]",
            "particle-updates/s",
            "speed-up",
            "L1(rho)",
        ],
        rows,
    )
    return speed + "\n\n" + slab_accuracy_table()


def slab_accuracy_table() -> str:
    """The slab on each lattice against the 1D tube at the same nx: L1 errors and transverse speeds."""
    from grsph.setups import shocktube

    rows = []
    for preset, nx, nyz, tmax in (("mm1", 128, 10, 0.2), ("mm2", 100, 6, 0.4)):
        err1, _, _ = shocktube_row(preset, nx, tmax)
        rows.append(
            [
                preset,
                "1D",
                "1",
                str(nx),
                "",
                *(f"{err1[k]:.3e}" for k in ("rho", "v", "p")),
                "",
                "",
                "",
            ]
        )
        # the quintic's own hfact on both lattices, then the slab's (shocktube.SLAB_HFACT)
        for lattice, hfact in (("cubic", 1.0), ("closepacked", 1.0), ("closepacked", 0.0)):
            d, result = slab_run(preset, nx, nyz, tmax, core.omp_max_threads(), lattice, hfact)
            err = shocktube.l1_errors(d)
            rms, vmax = transverse_speeds(d)
            rows.append(
                [
                    preset,
                    lattice,
                    f"{d.header['hfact']:g}",
                    str(nx),
                    str(d.particles.n),
                    *(f"{err[k]:.3e}" for k in ("rho", "v", "p")),
                    f"{rms:.4f}",
                    f"{vmax:.3f}",
                    f"{result.walltime:.0f}",
                ]
            )
    return _table(
        [
            "problem",
            "lattice",
            "hfact",
            "nx",
            "particles",
            "L1(rho)",
            "L1(v)",
            "L1(P)",
            "rms v_perp",
            "max v_perp",
            "wall [s]",
        ],
        rows,
    )


def openmp_section() -> str:
    """Section 6: the SPH step on 1 and all threads, 1e4 to 1e6 particles."""
    rows, maxthreads = [], core.omp_max_threads()
    for npartx in (22, 46, 100):
        n, one = hydro_throughput(npartx, 1)
        rows.append([str(n), "1", f"{one:.3e}", "1.00"])
        if maxthreads > 1:
            _, many = hydro_throughput(npartx, maxthreads)
            rows.append([str(n), str(maxthreads), f"{many:.3e}", f"{many / one:.2f}"])
    return _table(["particles", "threads", "particle-updates/s", "speed-up"], rows)


def bondi_section() -> str:
    """Section 7: the injected Michel flow, errors, speed and the step's cost split."""
    rows = []
    for metric, nfreq in (
        ("schwarzschild", 7),
        ("schwarzschild", 10),
        ("schwarzschild", 14),
        ("schwarzschild", 25),
        ("kerrschild", 10),
    ):
        n, wall, rate, errs, split = bondi_row(nfreq, metric)
        rows.append(
            [
                metric,
                str(nfreq),
                str(n),
                f"{wall:.1f}",
                f"{rate:.3e}",
                f"{errs['rho']:.3e}",
                f"{errs['v']:.3e}",
                f"{errs['u']:.3e}",
                *(f"{s:.2f}" for s in split),
            ]
        )
    return _table(
        [
            "metric",
            "nfreq",
            "particles",
            "wall [s]",
            "particle-updates/s",
            "L1(rho)",
            "L1(v_r)",
            "L1(u)",
            "sub/step",
            "us/sub",
            "us/SPH",
            "rest",
        ],
        rows,
    )


def torus_section() -> str:
    """Section 8: the torus, speed and what it kept, three solvers."""
    standard, reconstructed, default = (
        ("cubic", "standard", 0.1),
        ("cubic", "reconstructed", 6.0),
        ("wendlandc4", "reconstructed", 6.0),
    )
    rows = []
    for npart, spin, norbits, solver in (
        (20000, 0.9375, 1.0, standard),
        (20000, 0.9375, 1.0, default),
        (100000, 0.9, 0.2, standard),
        (100000, 0.9, 0.2, reconstructed),
        (100000, 0.9, 0.2, default),
    ):
        n, wall, rate, perr, dmax, split = torus_row(npart, spin, norbits, solver)
        rows.append(
            [
                solver[0],
                solver[1],
                f"{solver[2]:g}",
                str(spin),
                str(n),
                str(norbits),
                f"{wall:.1f}",
                f"{rate:.3e}",
                f"{perr:.3f}",
                f"{dmax:+.3f}",
                *(f"{s:.2f}" for s in split),
            ]
        )
    return _table(
        [
            "kernel",
            "viscosity",
            "alpha",
            "a",
            "particles",
            "orbits",
            "wall [s]",
            "particle-updates/s",
            "profile",
            "d(max)",
            "sub/step",
            "us/sub",
            "us/SPH",
            "rest",
        ],
        rows,
    )


#: the wait policies section 10 compares: label -> environment
WAIT_POLICIES: dict[str, dict[str, str]] = {
    "grsph default (GOMP_SPINCOUNT=1000)": {},
    "libgomp default (GOMP_SPINCOUNT=300000)": {"GOMP_SPINCOUNT": "300000"},
    "passive": {"OMP_WAIT_POLICY": "passive"},
    "1 thread": {"OMP_NUM_THREADS": "1"},
}

#: the small runs of section 10: label -> grsph-setup arguments
SMALL_RUNS: dict[str, list[str]] = {
    "sound wave, 128 particles, 10 periods": [
        *("sinewave", "--set", "nx=128", "--set", "nperiods=10", "--set", "ndumps=1"),
    ],
    "MM1 tube, 1D, nx = 400": ["shocktube", "--set", "nx=400", "--set", "ndumps=1"],
    "3D blast, 24^3, to t = 0.05": [
        *("blastwave", "--set", "npartx=24", "--set", "tmax=0.05", "--set", "ndumps=1"),
    ],
}


def _run_walltime(directory: Path, name: str, env: dict[str, str]) -> float:
    """The wall time of a fresh run of directory/NAME.in (RunResult.walltime), in a new process
    (the wait policy is read when libgomp loads)."""
    import subprocess
    import sys

    environ = {
        k: v for k, v in os.environ.items() if k not in ("GOMP_SPINCOUNT", "OMP_WAIT_POLICY")
    }
    code = (
        "import sys; from grsph.run import run; "
        "print(run(sys.argv[1], progress=False, overwrite=True).walltime)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, f"{name}.in"],
        cwd=directory,
        env={**environ, **env},
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return float(out)


def loaded_section(repeats: int = 3) -> str:
    """Section 10: each small run under each wait policy, idle and beside two busy processes,
    alternated; the best of ``repeats``, and loaded/idle against the fair share (2)."""
    import subprocess
    import sys
    import tempfile

    from grsph.apps.cli import setup_main

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, args in SMALL_RUNS.items():
            directory = Path(tmp) / args[0]
            with contextlib.redirect_stdout(None):
                setup_main([*args, "--dir", str(directory)])
            times: dict[tuple[str, bool], float] = {}
            for loaded in (False, True):
                hogs = [
                    subprocess.Popen([sys.executable, "-c", "while True: pass"])
                    for _ in range(2 if loaded else 0)
                ]
                try:
                    for _ in range(repeats):
                        for policy, env in WAIT_POLICIES.items():
                            t = _run_walltime(directory, args[0], env)
                            times[policy, loaded] = min(times.get((policy, loaded), t), t)
                finally:
                    for hog in hogs:
                        hog.kill()
                        hog.wait()
            for policy in WAIT_POLICIES:
                idle, busy = times[policy, False], times[policy, True]
                rows.append([label, policy, f"{idle:.3f}", f"{busy:.3f}", f"{busy / idle:.1f}"])
    return _table(["run", "wait policy", "idle [s]", "loaded [s]", "loaded / idle"], rows)


def machine() -> str:
    """Where and when the benchmarks ran: date, commit, CPU, cores, threads, load."""
    import subprocess

    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        names = [
            ln.split(":", 1)[1].strip()
            for ln in Path("/proc/cpuinfo").read_text().splitlines()
            if ln.startswith("model name")
        ]
        cpu = names[0] if names else cpu
    commit = "unknown commit"
    with contextlib.suppress(OSError, subprocess.CalledProcessError):
        commit = (
            "commit "
            + subprocess.run(
                ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
            ).stdout.strip()
        )
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return f"{time.strftime('%Y-%m-%d')}, {commit}, {cpu}, {os.cpu_count()} cores, OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}, load average {load} at the start"


SECTIONS: dict[str, Callable[[], str]] = {
    "machine": machine,
    "precession": precession_section,
    "throughput": throughput_section,
    "shocktubes": shocktube_section,
    "density": density_section,
    "slabs": slab_section,
    "openmp": openmp_section,
    "bondi": bondi_section,
    "torus": torus_section,
    "memory": lambda: f"{memory_per_particle():.0f}",
    "loaded": loaded_section,
    "gravity": gravity_section,
    "stars": star_section,
    "timesteps": timestep_section,
    "render": render_section,
    "lp19": lp19_section,
    "tde": tde_section,
    "cons2prim": cons2prim_section,
    "phantom": srshock_section,
    "phantom_michel": michel_section,
    "phantom_disc": disc_section,
    "phantom_tde": tde_side_by_side,
}


def _chunks(text: str) -> list[str]:
    """The report (or template) cut before each '## N.' section heading; the first is the preamble."""
    parts = re.split(r"(?m)^(?=## \d+\.)", text)
    return [p for p in parts if p]


def _number(chunk: str) -> str | None:
    """The section number of a chunk ('## 3. ...' -> '3'), None for the preamble."""
    m = re.match(r"## (\d+)\.", chunk)
    return m.group(1) if m else None


def main(out: Path, only: list[str] | None = None) -> None:
    """Run every section and write the report to ``out``: the prose is the template
    (benchmarks_template.md beside this module), the numbers are this run's. With ``only``
    (names of SECTIONS) just the report's sections holding those tables are measured again and
    replaced in the existing report, each marked with where and when it was re-measured; the
    others are kept as they were."""
    template = (Path(__file__).with_name("benchmarks_template.md")).read_text()
    if only is None:
        text = template
        for name, section in SECTIONS.items():
            text = text.replace("{{" + name + "}}", section())
    else:
        unknown = sorted(set(only) - set(SECTIONS) | ({"machine"} & set(only)))
        if unknown:
            raise SystemExit(f"grsph-bench --only: unknown section(s) {', '.join(unknown)}; "
                             f"expected some of {', '.join(k for k in SECTIONS if k != 'machine')}")  # fmt: skip
        if not out.exists():
            raise SystemExit(f"grsph-bench --only: {out} does not exist; run make bench first")
        kept = {_number(c): c for c in _chunks(out.read_text())}
        where = machine()
        chunks = []
        for chunk in _chunks(template):
            names = [n for n in SECTIONS if "{{" + n + "}}" in chunk]
            if not set(names) & set(only):
                names = []
            number = _number(chunk)
            if not names:
                if number not in kept:
                    raise SystemExit(f"grsph-bench --only: {out} has no section {number}")
                chunks.append(kept[number])
                continue
            for name in names:
                chunk = chunk.replace("{{" + name + "}}", SECTIONS[name]())
            heading, _, body = chunk.partition("\n")
            chunks.append(f"{heading}\n\n*Re-measured alone ({where}).*\n{body}")
        text = "".join(chunks)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text)
