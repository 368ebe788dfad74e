"""The ``NAME.ev`` time-series file: global diagnostics at every dump, one row per output time.

Whitespace-separated columns under a '#' header naming each, as PHANTOM's .ev files. Totals
include the accreted particles, whose state is frozen at accretion, so the conserved energy
sum_a m_a e_a and angular momentum sum_a m_a L_z,a stay constant in a stationary, axisymmetric
metric even while particles are accreted.

An accreted particle is counted with the energy it carried out of the gas. With the energy
variable e evolved, that is its e: its neighbours keep theirs. With the entropy evolved, the
neighbours' densities fall when it goes, and with them their energies, by the pdV work its
pressure did on them (about m P/(rho U^0)); the core adds that work up as those neighbours next
compute their densities (step_sph.f90: add_removal_work), and it is counted with the accreted
energy (docs/theory.md, accretion).

A restart rebuilds the file to match the dumps on disk (EvFile.rebuild): after any sequence of
kills and restarts it holds the rows the uninterrupted run would have written.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from grsph import core
from grsph.dump import os_reason
from grsph.particles import Particles

COLUMNS: tuple[tuple[str, str], ...] = (
    ("time", "simulation time [GM/c^3]"),
    ("etot", "conserved energy sum m e (e = -p_0) + epot, the accreted particles' eacc included"),
    ("epot", "self-gravity potential energy (1/2) sum m phi of live particles (0 without it)"),
    ("etherm", "thermal energy sum m u of live particles"),
    ("angmomz", "conserved angular momentum sum m (x p_y - y p_x), accreted included"),
    ("totmom", "|sum m p_i| of live particles"),
    ("mass", "rest mass of live particles"),
    ("macc", "accreted rest mass"),
    (
        "eacc",
        "energy carried into the hole: sum m e of accreted gas, and the work its removal took",
    ),
    ("lzacc", "angular momentum carried into the hole"),
    ("nalive", "number of live particles"),
    ("lorentzmax", "largest normal-frame Lorentz factor of live particles"),
    ("ibinmin", "longest step's bin among live particles, dtmax/2^ibin (0 with global steps)"),
    ("ibinmax", "shortest step's bin among live particles (individual timesteps)"),
    ("nsteps", "particle-steps (test particles) or particle-updates (SPH) since the start"),
    (
        "intsteps",
        "steps of the SPH fluid in the interval ending here (individual timesteps: substeps)",
    ),
    ("nactive", "mean number of particles updated per step in that interval"),
    ("mbound", "rest mass of live particles bound to the hole: geodesic energy -u_t < 1"),
    ("munbound", "rest mass of live particles with -u_t >= 1 (unbound from the hole)"),
)


def energy_and_lorentz(p: Particles) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Canonical energy e = p_i v^i + (1 + u)/U^0, Lorentz factor Gamma = alpha U^0 and geodesic
    energy -u_t = -U^0 g_{t mu} v^mu of every particle."""
    gcov, gcon, _ = core.metric_at(p.xyz)
    v4 = np.column_stack([np.ones(p.n), p.vxyz])
    u0 = 1 / np.sqrt(-np.einsum("na,nab,nb->n", v4, gcov, v4))
    minus_ut = -u0 * np.einsum("nb,nb->n", gcov[:, 0, :], v4)
    if not p.is_fluid:
        energy, lorentz, v = np.zeros(p.n), np.zeros(p.n), np.zeros_like(p.vxyz)
        core.cons2prim_dust(p.xyz, p.pxyz, v, energy, lorentz)
        return energy, lorentz, minus_ut
    energy = np.einsum("ni,ni->n", p.pxyz, p.vxyz) + (1 + p.fluid["u"]) / u0
    return energy, u0 / np.sqrt(-gcon[:, 0, 0]), minus_ut


def diagnostics(
    p: Particles,
    t: float,
    nsteps: int,
    activity: tuple[int, int] = (0, 0),
    removal_work: float = 0.0,
) -> dict[str, float]:
    """One .ev row for the particles at time t; activity is the (steps, particle-updates) of the
    interval that ended there, removal_work the energy accretion has taken from the live gas
    besides the accreted particles' own e (module header)."""
    energy, lorentz, minus_ut = energy_and_lorentz(p)
    if not np.all(np.isfinite(energy)):  # loudly: a NaN total hides which particle went wrong
        bad = np.flatnonzero(~np.isfinite(energy))
        i = int(bad[0])
        raise core.GrsphError(
            f"t = {t}: {len(bad)} particle(s) without a finite energy e = p_i v^i + (1 + u)/U^0, the first "
            f"{i} ({'live' if p.alive[i] else 'accreted'}) at x = {p.xyz[i].tolist()}, p = {p.pxyz[i].tolist()}, "
            f"v = {p.vxyz[i].tolist()}",
            core.IERR_NONFINITE,
            i,
        )
    m = p.mass
    lz = p.xyz[:, 0] * p.pxyz[:, 1] - p.xyz[:, 1] * p.pxyz[:, 0]
    live = p.alive
    dead = ~live
    epot = 0.5 * float(np.sum(m[live] * p.fluid["phi"][live])) if p.is_fluid else 0.0
    ibin = p.fluid["ibin"][live] if p.is_fluid and live.any() else np.zeros(1, dtype=np.int8)
    etherm = float(np.sum(m[live] * p.fluid["u"][live])) if p.is_fluid else 0.0
    return {
        "time": t,
        "etot": float(np.sum(m * energy)) + epot + removal_work,
        "epot": epot,
        "etherm": etherm,
        "angmomz": float(np.sum(m * lz)),
        "totmom": float(np.linalg.norm((m[live, None] * p.pxyz[live]).sum(axis=0))),
        "mass": float(m[live].sum()),
        "macc": float(m[dead].sum()),
        "eacc": float(np.sum(m[dead] * energy[dead])) + removal_work,
        "lzacc": float(np.sum(m[dead] * lz[dead])),
        "nalive": int(live.sum()),
        "lorentzmax": float(lorentz[live].max()) if live.any() else 0.0,
        "ibinmin": int(ibin.min()),
        "ibinmax": int(ibin.max()),
        "nsteps": nsteps,
        "intsteps": activity[0],
        "nactive": activity[1] / activity[0] if activity[0] else 0.0,
        "mbound": float(m[live & (minus_ut < 1)].sum()),
        "munbound": float(m[live & (minus_ut >= 1)].sum()),
    }


def trajectory_columns(n: int) -> tuple[tuple[str, str], ...]:
    """The columns of a NAME.traj file of n particles: time, then x, y, z, p_x, p_y, p_z, h of each."""
    quantities = (("x", "y", "z"), ("px", "py", "pz"), ("h",))
    docs = ("position [GM/c^2]", "canonical momentum p_i", "smoothing length (< 0: accreted)")
    per_particle = [
        (f"{q}{i}", f"{docs[k]} of particle {i}")
        for i in range(n)
        for k, group in enumerate(quantities)
        for q in group
    ]
    return (("time", COLUMNS[0][1]), *per_particle)


def trajectory_row(p: Particles, t: float) -> dict[str, float]:
    """One NAME.traj row: every particle's position, momentum and smoothing length at time t."""
    values = np.column_stack([p.xyz, p.pxyz, p.h]).ravel()
    names = [name for name, _ in trajectory_columns(p.n)[1:]]
    return {"time": t, **dict(zip(names, values.tolist(), strict=True))}


def read_trajectory(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t (nrow,), xyz (nrow, n, 3), pxyz (nrow, n, 3), h (nrow, n)) from a NAME.traj file."""
    data = np.loadtxt(path, comments="#", ndmin=2)
    per = data[:, 1:].reshape(len(data), -1, 7)
    return data[:, 0], per[..., 0:3], per[..., 3:6], per[..., 6]


class EvFile:
    """A file of one row per output time: the .ev file of a run (``columns`` = COLUMNS), or its
    .traj file (trajectory_columns). ``rebuild`` prepares the rows a restart continues from (kept
    in memory until ``append`` writes the first new row, so a run that fails at once leaves the file
    as it was); every rewrite is atomic (a .tmp renamed). Appends are not fsync'ed (a row costs
    a tenth of an fsync; a killed process loses no written row, and a restart rebuilds the rows of
    its dumps)."""

    def __init__(self, path: str | Path, columns: tuple[tuple[str, str], ...] = COLUMNS):
        self.path = Path(path)
        self.columns = columns
        self._pending: list[str] | None = None

    def header(self) -> str:
        """The legend and the column names."""
        cols = self.columns
        names = "".join(f"{f'[{i + 1:02d} {name}]':>24}" for i, (name, _) in enumerate(cols))
        legend = "\n".join(f"# {i + 1:2d} {name}: {doc}" for i, (name, doc) in enumerate(cols))
        return f"{legend}\n#{names}\n"

    def format_row(self, row: dict[str, float]) -> str:
        return " " + "".join(f"{row[name]:24.16e}" for name, _ in self.columns)

    def rows(self) -> dict[float, str]:
        """The complete rows on disk by time (a later row for the same time replaces an earlier
        one; a partial or unreadable line, as a kill during a write leaves, is dropped)."""
        if not self.path.is_file():
            return {}
        out: dict[float, str] = {}
        for line in self.path.read_text(errors="replace").splitlines():
            words = line.split()
            if line.startswith("#") or len(words) != len(self.columns):
                continue
            try:
                values = [float(w) for w in words]
            except ValueError:
                continue
            out[values[0]] = line
        return out

    def rebuild(
        self,
        t: float,
        start_row: dict[str, float],
        earlier: dict[float, Callable[[], dict[str, float]]],
        keep: bool = True,
    ) -> None:
        """Prepare the file a run continuing from time t writes on: the rows before t, a row for
        each earlier dump missing one (``earlier``: dump time -> its row, computed on demand), and
        ``start_row`` at t (from the start dump itself, so that it matches it whatever happened to
        the file). Rows after t go (all rows on disk unless ``keep``); nothing is written until the
        next ``append``."""
        rows = {time: line for time, line in self.rows().items() if keep and time < t}
        for time, make_row in earlier.items():
            if time < t and time not in rows:
                rows[time] = self.format_row(make_row())
        rows[t] = self.format_row(start_row)
        self._pending = [rows[time] for time in sorted(rows)]

    def append(self, row: dict[str, float]) -> None:
        """Append one row (after writing the rows ``rebuild`` prepared, if any)."""
        line = self.format_row(row) + "\n"
        try:
            if self._pending is not None:
                self._rewrite(line)
                return
            with self.path.open(
                "a"
            ) as f:  # in the kernel's hands once closed: a kill loses nothing
                f.write(line)
        except OSError as exc:
            raise EvError(
                f"{self.path}: cannot write the .ev row for t = {row['time']:.8g}: {os_reason(exc)}"
            ) from exc

    def flush(self) -> None:
        """Write the rows ``rebuild`` prepared if no ``append`` has: a run that ends without a
        new row (restarted from its last dump) leaves the rows of its dumps all the same."""
        if self._pending is None:
            return
        try:
            self._rewrite("")
        except OSError as exc:
            raise EvError(f"{self.path}: cannot write the .ev rows: {os_reason(exc)}") from exc

    def _rewrite(self, line: str) -> None:
        """The prepared rows, then line, as the whole file (atomically: a .tmp renamed)."""
        assert self._pending is not None
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            tmp.write_text(self.header() + "".join(r + "\n" for r in self._pending) + line)
            tmp.replace(self.path)
        finally:
            tmp.unlink(missing_ok=True)
        self._pending = None


class EvError(OSError):
    """The .ev file cannot be written."""


def read_ev(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a .ev file by the names its header gives (a file written before a column was
    added reads without it)."""
    names = [name for name, _ in COLUMNS]
    with open(path, errors="replace") as f:
        for line in f:
            if not line.startswith("#"):
                break
            found = re.findall(r"\[\d+ (\S+)\]", line)
            if found:
                names = found
    data = np.loadtxt(path, comments="#", ndmin=2)
    if not data.size:
        return {name: np.zeros(0) for name in names}
    return {name: data[:, i] for i, name in enumerate(names[: data.shape[1]])}
