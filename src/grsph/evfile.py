"""The ``NAME.ev`` time-series file: global diagnostics at every dump, one row per output time.

Whitespace-separated columns under a '#' header naming each, as PHANTOM's .ev files. Totals
include the accreted particles, whose state is frozen at accretion, so the conserved energy
sum_a m_a e_a and angular momentum sum_a m_a L_z,a stay constant in a stationary, axisymmetric
metric even while particles are accreted.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from grsph import core
from grsph.particles import Particles

COLUMNS: tuple[tuple[str, str], ...] = (
    ("time", "simulation time [GM/c^3]"),
    ("etot", "conserved energy sum m e (e = -p_0), accreted particles included"),
    ("angmomz", "conserved angular momentum sum m (x p_y - y p_x), accreted included"),
    ("totmom", "|sum m p_i| of live particles"),
    ("mass", "rest mass of live particles"),
    ("macc", "accreted rest mass"),
    ("eacc", "energy carried into the hole"),
    ("lzacc", "angular momentum carried into the hole"),
    ("nalive", "number of live particles"),
    ("lorentzmax", "largest normal-frame Lorentz factor of live particles"),
    ("nsteps", "particle-steps (test particles) or particle-updates (SPH) since the start"),
)


def energy_and_lorentz(p: Particles) -> tuple[np.ndarray, np.ndarray]:
    """Canonical energy e = p_i v^i + (1 + u)/U^0 and Lorentz factor Gamma = alpha U^0 of every particle."""
    if not p.is_fluid:
        energy, lorentz, v = np.zeros(p.n), np.zeros(p.n), np.zeros_like(p.vxyz)
        core.cons2prim_dust(p.xyz, p.pxyz, v, energy, lorentz)
        return energy, lorentz
    gcov, gcon, _ = core.metric_at(p.xyz)
    v4 = np.column_stack([np.ones(p.n), p.vxyz])
    u0 = 1 / np.sqrt(-np.einsum("na,nab,nb->n", v4, gcov, v4))
    energy = np.einsum("ni,ni->n", p.pxyz, p.vxyz) + (1 + p.fluid["u"]) / u0
    return energy, u0 / np.sqrt(-gcon[:, 0, 0])


def diagnostics(p: Particles, t: float, nsteps: int) -> dict[str, float]:
    """One .ev row for the particles at time t."""
    energy, lorentz = energy_and_lorentz(p)
    m = p.mass
    lz = p.xyz[:, 0] * p.pxyz[:, 1] - p.xyz[:, 1] * p.pxyz[:, 0]
    live = p.alive
    dead = ~live
    return {
        "time": t,
        "etot": float(np.sum(m * energy)),
        "angmomz": float(np.sum(m * lz)),
        "totmom": float(np.linalg.norm((m[live, None] * p.pxyz[live]).sum(axis=0))),
        "mass": float(m[live].sum()),
        "macc": float(m[dead].sum()),
        "eacc": float(np.sum(m[dead] * energy[dead])),
        "lzacc": float(np.sum(m[dead] * lz[dead])),
        "nalive": int(live.sum()),
        "lorentzmax": float(lorentz[live].max()) if live.any() else 0.0,
        "nsteps": nsteps,
    }


class EvFile:
    """Append-only .ev writer; ``restart_at(t)`` drops rows after t so a restart continues cleanly."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def start(self) -> None:
        """Begin a new file with the column header."""
        names = "".join(f"{f'[{i + 1:02d} {name}]':>24}" for i, (name, _) in enumerate(COLUMNS))
        legend = "\n".join(f"# {i + 1:2d} {name}: {doc}" for i, (name, doc) in enumerate(COLUMNS))
        self.path.write_text(f"{legend}\n#{names}\n")

    def restart_at(self, t: float) -> None:
        """Keep the header and the rows with time <= t (a new file if none exists)."""
        if not self.path.is_file():
            self.start()
            return
        kept = [
            line
            for line in self.path.read_text().splitlines()
            if line.startswith("#") or (line.strip() and float(line.split()[0]) <= t)
        ]
        self.path.write_text("\n".join(kept) + "\n")

    def last_nsteps(self) -> int:
        """The nsteps column of the last row (0 if there is none)."""
        rows = read_ev(self.path) if self.path.is_file() else {}
        return int(rows["nsteps"][-1]) if rows and len(rows["nsteps"]) else 0

    def append(self, row: dict[str, float]) -> None:
        """Append one row."""
        with self.path.open("a") as f:
            f.write(" " + "".join(f"{row[name]:24.16e}" for name, _ in COLUMNS) + "\n")


def read_ev(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a .ev file by name."""
    data = np.loadtxt(path, comments="#", ndmin=2)
    return (
        {name: data[:, i] for i, (name, _) in enumerate(COLUMNS)}
        if data.size
        else {name: np.zeros(0) for name, _ in COLUMNS}
    )
