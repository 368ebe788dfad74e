"""``grsph-run NAME.in``: evolve from the dump named in the .in file (or any dump) to tmax.

Each output interval is one call into the Fortran core; after it the driver writes the dump
NAME_NNNNN.h5 (atomically) and a row of NAME.ev. Output times are the multiples of dtmax
(and tmax), so a run restarted from any dump takes the same steps as the uninterrupted run
and ends in the same state, bit for bit. SIGINT and SIGTERM are caught: the run stops after
the current interval with a final dump and a message. On a core error the last good dump
stays as it was and the error names the particle.
"""

from __future__ import annotations

import math
import signal
import sys
import time as wallclock
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from grsph import core, params
from grsph.dump import Dump, dump_name, read_dump, split_dump_name, write_dump
from grsph.evfile import EvFile, diagnostics
from grsph.inject import MichelInflow
from grsph.variants import metric


@dataclass
class RunResult:
    """What a run did."""

    dumps: list[Path] = field(default_factory=list)
    time: float = 0.0
    nsteps: int = 0
    walltime: float = 0.0
    stopped_by: str | None = None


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
    core.set_timestep(ts["C_cour"], ts["C_force"], ts["dtfixed"], ts["tolv"])
    core.set_leapfrog(lf["ptol"], lf["xtol"], lf["itsmax"], lf["iorder"])
    core.set_accretion(values["accretion"]["accradius1"])
    core.set_eos(values["eos"]["ieos"], values["eos"]["gamma"])
    if "ndim" in header:  # an SPH scene
        core.set_kernel(values["kernel"]["kernel"], int(header["ndim"]))
        core.set_boundaries(np.asarray(header["periodic"]) != 0, header["xmin"], header["xmax"])
        core.set_density_params(values["density"]["hfact"], values["density"]["tolh"])
        v = values["viscosity"]
        core.set_viscosity(v["alpha"], v["alphau"], v["beta"], v["viscosity"])


class DustStepper:
    """Advances test particles (ieos = 11): each particle independently to the output time."""

    def __init__(self, dump: Dump, values: params.Values):
        self.p = dump.particles

    def advance(self, t: float, tout: float) -> int:
        """Evolve to tout; returns particle-steps taken."""
        p = self.p
        return core.evolve_dust(t, tout, p.xyz, p.pxyz, p.vxyz, p.h)

    def header(self) -> dict:
        return {}


class HydroStepper:
    """Advances an SPH fluid (ieos = 2) with global steps (step_sph.f90)."""

    def __init__(self, dump: Dump, values: params.Values):
        p, hdr, eos = dump.particles, dump.header, values["eos"]
        ien_type = values["cons2prim"]["ien_type"]
        if not p.is_fluid:
            raise params.ParamError(
                f"&eos ieos = {eos['ieos']}: the dump holds test particles, not a fluid "
                "(use ieos = 11, or set up an SPH scene)"
            )
        if hdr.get("ien_type") != ien_type:
            raise params.ParamError(
                f"&cons2prim ien_type = '{ien_type}': the dump's energy variable is "
                f"'{hdr.get('ien_type')}'; it cannot change during a run"
            )
        self.p, self.ien = p, ien_type
        self.pmass = float(p.massoftype[0])
        self.nsubsteps = 0
        self.inflow = MichelInflow.from_header(hdr) if hdr.get("inject") == "michel" else None
        self.dtnext = float(hdr.get("dtnext", 0.0))
        if not self.dtnext > 0:  # a fresh initial dump: forces of the starting state
            self.dtnext = core.derivs_hydro(p, self.pmass, self.ien)

    def advance(self, t: float, tout: float) -> int:
        """Evolve to tout; returns particle-updates (metric sub-steps are counted in nsubsteps).
        With an inflow boundary, one step at a time, the inflow updated after each."""
        if self.inflow is None:
            return self._evolve(t, tout)
        nupdates = 0
        while t < tout:
            tstep = tout if tout - t <= self.dtnext * (1 + 1e-6) else t + self.dtnext
            nupdates += self._evolve(t, tstep)
            self.inflow.update(self.p, t, tstep)
            t = tstep
        return nupdates

    def _evolve(self, t: float, tout: float) -> int:
        self.dtnext, _, nupdates, nsub = core.evolve_hydro(
            self.p, t, tout, self.dtnext, self.pmass, self.ien
        )
        self.nsubsteps += nsub
        return nupdates

    def header(self) -> dict:
        return {"dtnext": self.dtnext}


def output_times(t: float, tmax: float, dtmax: float) -> Iterator[float]:
    """The output times after t: multiples of dtmax, and tmax."""
    k = round(t / dtmax)
    if abs(t / dtmax - k) > 1e-9:
        k = math.floor(t / dtmax)
    while True:
        k += 1
        tout = k * dtmax
        if tout > tmax or tmax - tout < 1e-9 * dtmax:  # no sliver of an interval before tmax
            tout = tmax
        yield tout
        if tout >= tmax:
            return


@contextmanager
def stop_signals() -> Iterator[dict[str, str | None]]:
    """Catch SIGINT/SIGTERM: the flag says which arrived; the run stops at the next dump."""
    flag: dict[str, str | None] = {"signal": None}

    def handler(signum, frame):
        flag["signal"] = signal.Signals(signum).name

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield flag
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def run(
    infile: str | Path, restart_from: str | Path | None = None, progress: bool = True
) -> RunResult:
    """Run the .in file ``infile``; ``restart_from`` overrides its dumpfile."""
    infile = Path(infile)
    notes: list[str] = []
    values = params.read(infile, params.RUN_SCHEMA, notes)
    for note in notes:
        print(f"grsph-run: note: {note} (grsph-setup writes the new layout)", file=sys.stderr)
    check_run_values(values, str(infile))
    start = Path(restart_from) if restart_from else infile.parent / values["run"]["dumpfile"]
    if not start.is_file():
        raise params.ParamError(f"{infile}: &run dumpfile = '{start}': no such dump")
    dump = read_dump(start)
    prefix, idump = split_dump_name(start)
    if (
        dump.header.get("metric") != values["metric"]["metric"]
        or dump.header.get("spin") != values["metric"]["spin"]
    ):
        print(
            f"grsph-run: note: {start} was set up for metric {dump.header.get('metric')!r}, spin "
            f"{dump.header.get('spin')}; running with {values['metric']['metric']!r}, spin "
            f"{values['metric']['spin']} from {infile}",
            file=sys.stderr,
        )
    configure_core(values, dump.header)
    stepper = (DustStepper if values["eos"]["ieos"] == 11 else HydroStepper)(dump, values)

    p, t = dump.particles, dump.time
    tmax, dtmax = values["run"]["tmax"], values["run"]["dtmax"]
    ev = EvFile(prefix.with_suffix(".ev"))
    nsteps = int(dump.header.get("nstep", 0))
    if idump == 0 and t == 0.0:
        ev.start()
        ev.append(diagnostics(p, t, nsteps))
    else:
        ev.restart_at(t)
    header = {
        **dump.header,
        "metric": values["metric"]["metric"],
        "mass1": values["metric"]["mass1"],
        "spin": values["metric"]["spin"],
        "accradius1": values["accretion"]["accradius1"],
    }

    result = RunResult(time=t, nsteps=nsteps)
    t0 = wallclock.perf_counter()
    bar = tqdm(
        total=tmax,
        initial=t,
        unit="t",
        disable=not progress or not sys.stderr.isatty(),
        bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}] {postfix}",
    )
    with stop_signals() as flag, bar:
        for tout in output_times(t, tmax, dtmax) if t < tmax else ():
            nsteps += stepper.advance(t, tout)
            t = tout
            idump += 1
            header.update(time=t, nstep=nsteps, **stepper.header())
            path = write_dump(dump_name(prefix, idump), Dump(header, p, values))
            ev.append(diagnostics(p, t, nsteps))
            result.dumps.append(path)
            bar.update(t - bar.n)
            rate = (nsteps - result.nsteps) / max(wallclock.perf_counter() - t0, 1e-9)
            bar.set_postfix_str(
                f"{path.name}, {rate:.3g} particle-steps/s, {int(p.alive.sum())} alive"
            )
            if flag["signal"]:
                result.stopped_by = flag["signal"]
                break
    result.walltime = wallclock.perf_counter() - t0
    result.nsteps, result.time = nsteps, t
    return result
