"""``grsph-run NAME.in``: evolve from the dump named in the .in file (or any dump) to tmax.

Each output interval is one call into the Fortran core; after it the driver writes the dump
NAME_NNNNN.h5 (atomically) and a row of NAME.ev. Output times are the multiples of dtmax
(and tmax), so a run restarted from any dump takes the same steps as the uninterrupted run
and ends in the same state, bit for bit. Output always goes to the prefix of the .in file's
``&run dumpfile``, next to the .in file, whatever dump the run starts from; one run at a time
holds a prefix (grsph.runlock), and a run that would overwrite the dumps of a finished run
refuses unless told to (``overwrite``). Before anything is written the .in file is checked
against the dump (the physics a dump was set up with cannot change in a run). SIGINT, SIGTERM
and SIGHUP stop the run after the current interval with a final dump; a second one stops it
within one step (grsph.stopsignals). On any failure the dumps already written stay as they
were, and the error (RunError) names the last good one.
"""

from __future__ import annotations

import math
import sys
import time as wallclock
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
from tqdm import tqdm

from grsph import core, params
from grsph.dump import (
    Dump,
    DumpError,
    dump_name,
    dump_numbers,
    dump_time,
    read_dump,
    split_dump_name,
    write_dump,
)
from grsph.evfile import EvFile, diagnostics, trajectory_columns, trajectory_row
from grsph.particles import ITYPE_BOUNDARY, Particles
from grsph.runlock import PrefixLock
from grsph.stopsignals import StopRequests
from grsph.variants import EOS, metric


@dataclass
class RunResult:
    """What a run did."""

    dumps: list[Path] = field(default_factory=list)
    time: float = 0.0
    nsteps: int = 0  #: particle-steps (or -updates) since t = 0
    steps_this_run: int = 0  #: particle-steps of this run alone
    walltime: float = 0.0
    stopped_by: str | None = None  #: the signal that stopped the run (SIGINT, SIGTERM, SIGHUP)
    stopped_at_once: bool = False  #: a second signal stopped it within one step
    last_dump: Path | None = None
    emptied: bool = False  #: ended before tmax because no particle was left (all accreted)
    outputs: int = 0  #: output times reached (a .ev row each; full dumps are ``dumps``)
    integration_time: float = 0.0  #: wall time inside the core's evolution (the rest: output)


def check_run_values(values: params.Values, source: str) -> None:
    """Cross-key checks that a schema cannot express."""
    m = values["metric"]
    spacetime = metric(m["metric"])
    why = spacetime.spin_error(m["spin"])
    if why:
        raise params.ParamError(f"{source}: &metric spin = {m['spin']}: {why}")
    racc = values["accretion"]["accradius1"]
    rh = spacetime.horizon(m["spin"], m["mass1"])
    if spacetime.singular_horizon and racc <= rh:
        raise params.ParamError(
            f"{source}: &accretion accradius1 = {racc}: must exceed the horizon r_+ = {rh:.6g} in "
            f"Boyer-Lindquist coordinates (the horizon is a coordinate singularity there)"
        )


def configure_core(values: params.Values, header: dict | None = None) -> None:
    """Send every group of the .in values to the core module that owns it (params.GROUP_DOCS);
    the dump's header gives what the run cannot change: the number of dimensions and the box."""
    header = header or {}
    m, ts, lf = values["metric"], values["timestep"], values["leapfrog"]
    core.set_metric(m["metric"], m["mass1"], m["spin"])
    core.set_timestep(ts["C_cour"], ts["C_force"], ts["dtfixed"], ts["tolv"], ts["limiter"])
    core.set_leapfrog(lf["ptol"], lf["xtol"], lf["itsmax"], lf["iorder"])
    core.set_accretion(values["accretion"]["accradius1"])
    core.set_eos(values["eos"]["ieos"], values["eos"]["gamma"])
    if "ndim" in header:  # an SPH scene
        core.set_kernel(values["kernel"]["kernel"], int(header["ndim"]))
        core.set_boundaries(np.asarray(header["periodic"]) != 0, header["xmin"], header["xmax"])
        d = values["density"]
        core.set_density_params(d["hfact"], d["tolh"], d["weight"])
        v = values["viscosity"]
        core.set_viscosity(v["alpha"], v["alphau"], v["beta"], v["viscosity"])
        g = values["gravity"]
        core.set_gravity(g["selfgravity"], g["tree_accuracy"])


class DustStepper:
    """Advances test particles (ieos = 11): each particle independently to the output time."""

    removal_work = 0.0  #: test particles take no energy from one another when accreted

    def __init__(self, dump: Dump, values: params.Values):
        self.p = dump.particles
        self._saved: tuple[np.ndarray, ...] = ()

    def advance(self, t: float, tout: float, interrupt: np.ndarray | None = None) -> int:
        """Evolve to tout; returns particle-steps taken. Raises core.Interrupted when
        ``interrupt`` (core.no_interrupt()) is set meanwhile (then ``restore`` returns the
        particles to t)."""
        p = self.p
        self._saved = tuple(a.copy() for a in (p.xyz, p.pxyz, p.vxyz, p.h))
        self.steps = core.evolve_dust(t, tout, p.xyz, p.pxyz, p.vxyz, p.h, interrupt)
        return self.steps

    def restore(self) -> None:
        """The particles as they were at the start of the interrupted interval."""
        for arr, saved in zip(
            (self.p.xyz, self.p.pxyz, self.p.vxyz, self.p.h), self._saved, strict=True
        ):
            arr[...] = saved

    def header(self) -> dict:
        return {}

    def activity(self) -> tuple[int, int]:
        """(0, particle-steps) of the last interval: each particle takes steps of its own."""
        return 0, getattr(self, "steps", 0)

    def progress(self) -> str:
        return ""


class HydroStepper:
    """Advances an SPH fluid (ieos = 2) with global steps (step_sph.f90), or with individual
    ones (&timestep ind_timesteps; block_steps.f90) on a grid of power-of-two bins below the
    output interval: the bins are in the fluid's ``ibin``, and the header records the grid they
    refer to (``bins_t0``, ``bins_dt``, and ``bins_tick``, the tick of a synchronisation point
    where an interrupted run stopped inside it), so that a run restarts from any dump in the
    same steps."""

    def __init__(self, dump: Dump, values: params.Values):
        p, hdr = dump.particles, dump.header
        self.p, self.ien = p, values["cons2prim"]["ien_type"]
        self.pmass = float(p.massoftype[0])
        self.nsubsteps = 0
        self.inflow = None
        if hdr.get("inject") == "michel":
            # imported here: the analytic flows and scipy (~45 MB resident) serve only the runs that inject
            from grsph.inject import MichelInflow

            self.inflow = MichelInflow.from_header(hdr)
        self.individual = bool(values["timestep"]["ind_timesteps"])
        self.dtmax = float(values["run"]["dtmax"])
        self.bins_t0 = float(hdr.get("bins_t0", dump.time))
        self.bins_dt = float(hdr.get("bins_dt", 0.0)) if self.individual else 0.0
        self.bins_tick = int(hdr.get("bins_tick", 0)) if self.individual else 0
        self.dtnext = float(hdr.get("dtnext", 0.0))
        #: energy accretion has taken from the live gas besides the accreted particles' own
        #: (entropy form: step_sph.f90, add_removal_work), for the .ev's totals
        self.removal_work = dump_removal_work(hdr)
        if not values["gravity"]["selfgravity"]:
            # phi is the self-gravity potential, 0 without it (a star relaxed with it and then run
            # without, the mock disruption, must not carry its old potential into the .ev's epot)
            p.fluid["phi"][:] = 0.0
        if not self.dtnext > 0:  # a fresh initial dump: forces of the starting state
            run_group = values["run"]
            times = output_times(dump.time, run_group["tmax"], run_group["dtmax"])
            tout = next(times, dump.time + run_group["dtmax"])
            self.bins_dt = tout - dump.time if self.individual else 0.0
            # with individual steps, each particle in the bin of its own step
            self.dtnext = core.derivs_hydro(p, self.pmass, self.ien, self.bins_dt)
        self.substeps = self.updates = 0  #: substeps and particle-updates of the last interval

    def advance(self, t: float, tout: float, interrupt: np.ndarray | None = None) -> int:
        """Evolve to tout; returns particle-updates (metric sub-steps are counted in nsubsteps).
        With an inflow boundary, one step at a time, the inflow updated after each. Raises
        core.Interrupted at a step boundary (individual timesteps: a synchronisation point) when
        ``interrupt`` (core.no_interrupt()) is set meanwhile."""
        interrupt = core.no_interrupt() if interrupt is None else interrupt
        self.substeps = self.updates = 0
        evolve = self._evolve_blocks if self.individual else self._evolve
        if self.inflow is None:
            return evolve(t, tout, interrupt)
        nupdates = 0
        for tstep in self._inflow_times(t, tout):
            try:
                nupdates += evolve(t, tstep, interrupt)
            except core.Interrupted as exc:
                exc.nupdates += nupdates
                raise
            boundary = self.p.itype == ITYPE_BOUNDARY
            self.inflow.update(self.p, t, tstep)
            if self.individual:
                self._bins_of_new_gas(boundary)
            t = tstep
        return nupdates

    def _bins_of_new_gas(self, boundary: np.ndarray) -> None:
        """Shells that the inflow turned from boundary (``boundary``: the mask before) into gas
        start on the shortest step in use (a safe first step; longer ones follow at grid points)."""
        p, nb = self.p, len(boundary)
        fresh = np.zeros(p.n, dtype=bool)
        fresh[:nb] = boundary & (p.itype[:nb] != ITYPE_BOUNDARY)
        stepping = p.alive & (p.itype != ITYPE_BOUNDARY) & ~fresh
        if fresh.any() and stepping.any():
            p.fluid["ibin"][fresh] = p.fluid["ibin"][stepping].max()

    def _inflow_times(self, t: float, tout: float) -> Iterator[float]:
        """The times in (t, tout] at which the inflow boundary is updated: after every step with
        global steps; with individual ones, at equal divisions of the output interval of at most
        a quarter of the injection interval (the boundary then moves a quarter of a shell spacing
        at a time, about what the gas beside it moves in one of its own steps), counted from the
        interval's start so that a run stopped inside one resumes on the same divisions."""
        if not self.individual:
            while t < tout:
                t = tout if tout - t <= self.dtnext * (1 + 1e-6) else t + self.dtnext
                yield t
            return
        start = interval_start(t, self.dtmax)
        nchunk = max(1, math.ceil((tout - start) / (0.25 * self.inflow.dt_inj) - 1e-9))
        for k in range(1, nchunk + 1):
            tk = tout if k == nchunk else start + k * (tout - start) / nchunk
            if tk > t + 1e-12 * (tout - start):
                yield tk

    def _evolve(self, t: float, tout: float, interrupt: np.ndarray) -> int:
        try:
            self.dtnext, nsteps, nupdates, nsub, self.removal_work = core.evolve_hydro(
                self.p, t, tout, self.dtnext, self.pmass, self.ien, interrupt, self.removal_work
            )
        except core.Interrupted as exc:
            self.dtnext, self.removal_work = exc.dtnext, exc.removal_work
            raise
        self.nsubsteps += nsub
        self.substeps += nsteps
        self.updates += nupdates
        return nupdates

    def _evolve_blocks(self, t: float, tout: float, interrupt: np.ndarray) -> int:
        """One grid interval [t, tout] (or the rest of the one an interrupted run stopped in)."""
        ibin = self.p.fluid["ibin"]
        if self.bins_tick:  # resume inside the grid of the interval the run stopped in
            t0 = self.bins_t0
            if not math.isclose(tout - t0, self.bins_dt, rel_tol=1e-9):
                raise DumpError(
                    f"the dump stopped at tick {self.bins_tick} of the timestep grid "
                    f"[{t0}, {t0 + self.bins_dt}], but the run's next output is at {tout}: "
                    "restart with the dtmax it was run with"
                )
        else:
            t0 = t
            if self.bins_dt > 0:  # the bins of the last interval, on this one's grid
                shift = math.ceil(math.log2((tout - t0) / self.bins_dt) - 1e-12)
                ibin[:] = np.clip(ibin.astype(int) + shift, 0, core.BIN_MAX)
            else:  # a dump of global steps: each particle in the bin of its own step
                core.derivs_hydro(self.p, self.pmass, self.ien, tout - t0)
        try:
            *_, nsteps, nupdates, nsub, self.removal_work = core.evolve_hydro_blocks(
                self.p,
                t0,
                tout,
                self.bins_tick,
                self.pmass,
                self.ien,
                interrupt,
                self.removal_work,
            )
        except core.Interrupted as exc:
            self.bins_t0, self.bins_dt, self.bins_tick = t0, tout - t0, exc.tick
            self.removal_work = exc.removal_work
            raise
        self.bins_t0, self.bins_dt, self.bins_tick = tout, tout - t0, 0
        live = self.p.alive & (self.p.itype != ITYPE_BOUNDARY)
        if live.any():  # the smallest step in use, for a switch back to global steps
            self.dtnext = self.bins_dt / 2.0 ** int(ibin[live].max())
        self.nsubsteps += nsub
        self.substeps += nsteps
        self.updates += nupdates
        return nupdates

    def progress(self) -> str:
        """The bins in use and the mean fraction of particles updated per substep (individual
        timesteps; empty otherwise), for the progress display."""
        live = self.p.alive & (self.p.itype != ITYPE_BOUNDARY)
        if not self.individual or not live.any() or not self.substeps:
            return ""
        ibin = self.p.fluid["ibin"][live]
        active = self.updates / (self.substeps * int(live.sum()))
        return f", bins {int(ibin.min())}-{int(ibin.max())}, {active:.2%} active per substep"

    def header(self) -> dict:
        steps = {
            "interval_steps": self.substeps,
            "interval_updates": self.updates,
            "removal_work": self.removal_work,
        }
        if not self.individual:
            return {"dtnext": self.dtnext, **steps}
        return {
            "dtnext": self.dtnext,
            "bins_t0": self.bins_t0,
            "bins_dt": self.bins_dt,
            "bins_tick": self.bins_tick,
            **steps,
        }

    def activity(self) -> tuple[int, int]:
        """(steps, particle-updates) of the last interval (steps: substeps of the smallest bin in
        use, with individual timesteps)."""
        return self.substeps, self.updates


def interval_start(t: float, dtmax: float) -> float:
    """The output time at or before t (a multiple of dtmax), where the interval holding t began."""
    k = round(t / dtmax)
    if abs(t / dtmax - k) > 1e-9:
        k = math.floor(t / dtmax)
    return k * dtmax


def output_times(t: float, tmax: float, dtmax: float) -> Iterator[float]:
    """The output times after t: multiples of dtmax, and tmax."""
    k = round(interval_start(t, dtmax) / dtmax)
    while True:
        k += 1
        tout = k * dtmax
        if tout > tmax or tmax - tout < 1e-9 * dtmax:  # no sliver of an interval before tmax
            tout = tmax
        yield tout
        if tout >= tmax:
            return


class RunError(RuntimeError):
    """A run that cannot start as asked (it would overwrite a finished run's dumps). A failure
    once the run is under way keeps its own type (core.GrsphError, DumpError, OSError) and gains
    ``last_dump``, the last good dump, for the restart advice."""


def read_run_file(infile: Path) -> params.Values:
    """The validated values of a .in file (notes on an earlier layout go to stderr)."""
    notes: list[str] = []
    values = params.read(infile, params.RUN_SCHEMA, notes, required=REQUIRED_GROUPS)
    for note in notes:
        print(f"grsph-run: note: {note} (grsph-setup writes the new layout)", file=sys.stderr)
    return values


#: the groups a .in file must write out: the physics of the run, which must match its dump's
REQUIRED_GROUPS = ("run", "metric", "eos")


def check_physics(values: params.Values, dump: Dump, infile: Path, start: Path) -> None:
    """The .in file against its dump: the kind of matter, the equation of state and the spacetime
    a dump was set up with cannot change during a run (its momenta, entropies and positions are
    those of that physics)."""
    hdr, eos, m = dump.header, values["eos"], values["metric"]
    fluid = dump.particles.is_fluid
    if fluid == (eos["ieos"] == 11):
        has = "an SPH fluid" if fluid else "test particles"
        want = "ieos = 2 (or another gas EoS)" if fluid else "ieos = 11"
        raise params.ParamError(
            f"{infile}: &eos ieos = {eos['ieos']} ({EOS[eos['ieos']].doc}), but {start} holds "
            f"{has}: use {want}, or set up the scene you mean"
        )
    checks = [("metric", "metric", m["metric"]), ("metric", "spin", m["spin"])]
    checks.append(("metric", "mass1", m["mass1"]))
    if fluid:
        checks += [("eos", "ieos", eos["ieos"]), ("eos", "gamma", eos["gamma"])]
        checks.append(("cons2prim", "ien_type", values["cons2prim"]["ien_type"]))
    if values["gravity"]["selfgravity"]:
        ndim = int(hdr.get("ndim", 0))
        periodic = bool(np.any(np.asarray(hdr.get("periodic", 0)) != 0))
        has = "test particles" if not fluid else f"a {ndim}D fluid" if ndim != 3 else ""
        has = has or ("a periodic box" if periodic else "")
        if has:
            raise params.ParamError(
                f"{infile}: &gravity selfgravity = .true. needs a 3D fluid without periodic "
                f"directions (softened by the 3D kernel, no periodic images), but {start} holds "
                f"{has}: set it to .false."
            )
    for group, key, value in checks:
        if key not in hdr and group == "metric":
            raise DumpError(f"{start}: header/{key} is missing (a run needs the dump's spacetime)")
        if key in hdr and hdr[key] != value:
            raise params.ParamError(
                f"{infile}: &{group} {key} = {value!r}, but {start} was set up with {key} = "
                f"{hdr[key]!r}; a run cannot change it (set the scene up again for the "
                f"{key} you want)"
            )


def check_accreted(dump: Dump, values: params.Values, start: Path) -> None:
    """Particles with h < 0 must be accreted ones, frozen inside the accretion radius (h < 0
    anywhere else is a corrupt dump, and would silently drop the particle)."""
    p = dump.particles
    dead = np.flatnonzero(~p.alive)
    if not dead.size:
        return
    r, _ = core.metric_radius(p.xyz[dead])
    racc = values["accretion"]["accradius1"]
    outside = np.flatnonzero(r >= racc)
    if outside.size:
        i = int(dead[outside[0]])
        raise DumpError(
            f"{start}: particle {i} has h = {p.h[i]:.6g} < 0, the mark of an accreted particle, but "
            f"lies at r = {r[outside[0]]:.6g}, outside accradius1 = {racc:.6g}: h must be > 0"
        )


def later_dumps(prefix: Path, idump: int, overwrite: bool) -> list[Path]:
    """The dumps of ``prefix`` after number ``idump``, which a run from dump ``idump`` replaces.
    Those of a finished run (the last one at its own tmax) are refused unless ``overwrite``."""
    later = [path for num, path in dump_numbers(prefix).items() if num > idump]
    if later and not overwrite:
        try:
            last = read_dump(later[-1])
            finished = last.time >= float(last.params["run"]["tmax"])
        except (DumpError, KeyError, TypeError, ValueError):
            finished = False  # an unreadable or foreign last dump is no finished run's end
        if finished:
            raise RunError(
                f"{later[0]} to {later[-1].name} ({len(later)} dumps) are the output of a finished "
                f"run (t = {last.time:.8g} = its tmax); a run from dump {idump} would overwrite "
                "them: move them away, or run again with --overwrite"
            )
    return later


#: a row of the .ev or .traj: (particles, time, particle-steps so far, the steps and particle-updates
#: of the interval that ended there: Stepper.activity, or from a dump's header) -> values
#: one row of a .ev or .traj file: (particles, time, nsteps, activity, removal_work) -> values
RowMaker = Callable[[Particles, float, int, tuple[int, int], float], dict[str, float]]


def dump_activity(header: dict) -> tuple[int, int]:
    """The (steps, particle-updates) of the interval that ended at a dump, from its header."""
    return int(header.get("interval_steps", 0)), int(header.get("interval_updates", 0))


def dump_removal_work(header: dict) -> float:
    """The energy accretion had taken from the live gas by a dump, besides the accreted particles'
    own (HydroStepper.removal_work; 0 in dumps from before it was kept)."""
    return float(header.get("removal_work", 0.0))


def rebuilt_rows(
    rowfile: EvFile, make_row: RowMaker, prefix: Path, idump: int, start: Path, dump: Dump
) -> EvFile:
    """``rowfile`` (the .ev or .traj of ``prefix``) prepared to continue from the start dump
    (EvFile.rebuild), a row missing for an earlier dump of the prefix recomputed from that dump;
    a run from another prefix's dump begins a new file at that dump. The earlier dumps are opened
    only when rows are missing (fewer rows before the start than outputs since the first dump)."""
    earlier: dict[float, Callable[[], dict[str, float]]] = {}
    own = split_dump_name(start)[0].resolve() == prefix.resolve()
    dumps = [path for num, path in dump_numbers(prefix).items() if num < idump] if own else []
    if dumps:
        first = split_dump_name(dumps[0])[1]
        if sum(time < dump.time for time in rowfile.rows()) < idump - first:
            earlier = {dump_time(path): partial(_row_from_dump, make_row, path) for path in dumps}
    nsteps = int(dump.header.get("nstep", 0))
    header = dump.header
    row = make_row(
        dump.particles, dump.time, nsteps, dump_activity(header), dump_removal_work(header)
    )
    rowfile.rebuild(dump.time, row, earlier, keep=own)
    return rowfile


def _row_from_dump(make_row: RowMaker, path: Path) -> dict[str, float]:
    d = read_dump(path)
    nsteps = int(d.header.get("nstep", 0))
    return make_row(
        d.particles, d.time, nsteps, dump_activity(d.header), dump_removal_work(d.header)
    )


def run(
    infile: str | Path,
    restart_from: str | Path | None = None,
    progress: bool = True,
    overwrite: bool = False,
) -> RunResult:
    """Run the .in file ``infile`` from its &run dumpfile, or from the dump ``restart_from``;
    ``overwrite`` allows replacing the dumps of a finished run."""
    infile = Path(infile)
    values = read_run_file(infile)
    named = infile.parent / values["run"]["dumpfile"]
    try:
        prefix, _ = split_dump_name(named)
    except DumpError as exc:
        raise params.ParamError(
            f"{infile}: &run dumpfile = '{values['run']['dumpfile']}': {exc}"
        ) from None
    start = Path(restart_from) if restart_from else named
    where = f"--from {start}" if restart_from else f"{infile}: &run dumpfile = '{start.name}'"
    if not start.is_file():
        raise params.ParamError(f"{where}: no such dump")
    try:
        _, idump = split_dump_name(start)
    except DumpError as exc:
        raise params.ParamError(f"{where}: {exc}") from None
    dump = read_dump(start)
    check_physics(values, dump, infile, start)
    check_run_values(values, str(infile))
    configure_core(values, dump.header)
    check_accreted(dump, values, start)
    with PrefixLock(prefix, infile) as lock:
        if lock.stale:
            print(
                f"grsph-run: note: took over a stale lock ({lock.stale}; that run died)",
                file=sys.stderr,
            )
        if lock.unlocked:
            print(
                f"grsph-run: warning: {lock.path}: this file system cannot lock files "
                f"({lock.unlocked}); nothing stops a second run on this prefix",
                file=sys.stderr,
            )
        for tmp in prefix.parent.glob(f"{prefix.name}_[0-9][0-9][0-9][0-9][0-9].h5.tmp"):
            tmp.unlink()  # a dump half-written by a run that died: no run holds the prefix now
        return _evolve(values, infile, prefix, start, idump, dump, progress, overwrite)


def _evolve(
    values: params.Values,
    infile: Path,
    prefix: Path,
    start: Path,
    idump: int,
    dump: Dump,
    progress: bool,
    overwrite: bool,
) -> RunResult:
    """The run proper, with the prefix locked: one core call per output interval, then a .ev row
    (and a .traj row), and every nfulldump outputs a full dump."""
    later = later_dumps(prefix, idump, overwrite)
    stepper = (DustStepper if values["eos"]["ieos"] == 11 else HydroStepper)(dump, values)
    p, t = dump.particles, dump.time
    run_group = values["run"]
    tmax, dtmax, nfulldump = run_group["tmax"], run_group["dtmax"], run_group["nfulldump"]
    nsteps = int(dump.header.get("nstep", 0))
    rowfiles: list[tuple[EvFile, RowMaker]] = [
        (EvFile(prefix.with_name(prefix.name + ".ev")), diagnostics)
    ]
    if run_group["traj"]:
        traj = EvFile(prefix.with_name(prefix.name + ".traj"), trajectory_columns(p.n))
        rowfiles.append((traj, lambda q, time, *_: trajectory_row(q, time)))
    for rowfile, make_row in rowfiles:
        rebuilt_rows(rowfile, make_row, prefix, idump, start, dump)
    header = {
        **dump.header,
        "metric": values["metric"]["metric"],
        "mass1": values["metric"]["mass1"],
        "spin": values["metric"]["spin"],
        "accradius1": values["accretion"]["accradius1"],
    }
    result = RunResult(time=t, nsteps=nsteps)
    last_good = start
    full_at_last_output = True  # the start dump is one

    def full_dump() -> Path:
        header.update(time=t, nstep=nsteps, **stepper.header())
        path = write_dump(dump_name(prefix, idump), Dump(header, p, values))
        result.dumps.append(path)
        return path

    t0 = wallclock.perf_counter()
    bar = tqdm(
        total=tmax,
        initial=t,
        unit="t",
        disable=not progress or not sys.stderr.isatty(),
        # tqdm puts ", " before a postfix: "[00:01<00:02, orbit_00010.h5, ...]"
        bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}{postfix}]",
    )
    with StopRequests() as stop, bar:
        try:
            for tout in output_times(t, tmax, dtmax) if t < tmax else ():
                if not p.alive.any():  # everything accreted: nothing left to evolve
                    result.emptied = True
                    break
                tstep = wallclock.perf_counter()
                try:
                    nsteps += stepper.advance(t, tout, stop.interrupt)
                    t = tout
                except core.Interrupted as exc:
                    if exc.time is None:  # test particles: back to the last output
                        stepper.restore()
                        if not full_at_last_output:
                            last_good = full_dump()
                        break
                    nsteps += exc.nupdates
                    t = exc.time
                finally:
                    result.integration_time += wallclock.perf_counter() - tstep
                for path in later:  # superseded by this run (later_dumps): gone once it proceeds
                    path.unlink(missing_ok=True)
                later = []
                idump += 1
                full_at_last_output = (
                    idump % nfulldump == 0 or t >= tmax or bool(stop.first) or not p.alive.any()
                )
                if full_at_last_output:
                    last_good = full_dump()
                for rowfile, make_row in rowfiles:
                    rowfile.append(make_row(p, t, nsteps, stepper.activity(), stepper.removal_work))
                result.outputs += 1
                bar.update(t - bar.n)
                rate = (nsteps - result.nsteps) / max(wallclock.perf_counter() - t0, 1e-9)
                bar.set_postfix_str(
                    f"{last_good.name}, {rate:.3g} particle-steps/s, {int(p.alive.sum())} alive"
                    + stepper.progress()
                )
                if stop.first:
                    break
        except (core.GrsphError, DumpError, OSError) as exc:
            exc.last_dump = last_good  # type: ignore[attr-defined]  # for the restart advice
            raise
        result.stopped_by, result.stopped_at_once = stop.first, stop.now
    for rowfile, _ in rowfiles:  # a run with no output left (from its last dump) wrote no row
        rowfile.flush()
    result.walltime = wallclock.perf_counter() - t0
    result.steps_this_run = nsteps - result.nsteps
    result.nsteps, result.time, result.last_dump = nsteps, t, last_good
    return result
