"""The inflow boundary of the steady Bondi (Michel) flow: LP19's injection (REFERENCES.md Sec. 1.8).

Shells of particles on icosahedral geodesic spheres (10 nfreq^2 + 2 points, each shell turned by
its own random rotation) follow the exact flow. Shell k crosses the injection radius r_inj at
time tau_k = k dt_inj; at time t it is at the radius R with s(R) = tau_k - t, where
s(r) = int_{r_inj}^r dr'/|dr/dt| is the time the flow takes from r to r_inj. dt_inj makes the
shells one particle spacing apart at r_inj (sqrt(4 pi r_inj^2/N), LP19's drdp = 1), and the
particle mass carries the exact accretion rate: m = Mdot dt_inj/N.

The nboundary shells outside r_inj are boundary particles (PHANTOM's type 3): the SPH step holds
them fixed and ``MichelInflow.update`` puts them back on the exact solution after every step. A
boundary shell that has crossed r_inj becomes gas, and a new one is added outside, forever. The
state lives in the dump: a boundary particle's shell follows from its radius, and shell k's
rotation from k, so a run restarts from any dump.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from grsph import core
from grsph.analytic import bondi
from grsph.particles import ITYPE_BOUNDARY, ITYPE_GAS, Particles


def geodesic_sphere(nfreq: int) -> np.ndarray:
    """The 10 nfreq^2 + 2 unit vectors of an icosahedron whose faces are cut into nfreq^2 triangles."""
    phi = (1 + np.sqrt(5)) / 2
    verts = np.array(
        [[-1, phi, 0], [1, phi, 0], [-1, -phi, 0], [1, -phi, 0], [0, -1, phi], [0, 1, phi],
         [0, -1, -phi], [0, 1, -phi], [phi, 0, -1], [phi, 0, 1], [-phi, 0, -1], [-phi, 0, 1]],
        dtype=float,
    )  # fmt: skip
    faces = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
        (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
        (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip
    ij = np.array([(i, j) for i in range(nfreq + 1) for j in range(nfreq + 1 - i)], dtype=float)
    pts = []
    for a, b, c in faces:
        pa, pb, pc = verts[a], verts[b], verts[c]
        pts.append(pa + np.outer(ij[:, 0], pb - pa) / nfreq + np.outer(ij[:, 1], pc - pa) / nfreq)
    pts = np.concatenate(pts)
    pts /= np.linalg.norm(pts, axis=1)[:, None]
    _, first = np.unique(np.round(pts, 9), axis=0, return_index=True)  # points shared by faces once
    return pts[np.sort(first)]


@dataclass
class MichelInflow:
    """Shells on the Michel flow of sonic radius rc (K = 1), injected at rinj (module header)."""

    rinj: float = 18.1
    rc: float = 8.0
    gamma: float = 5.0 / 3.0
    nfreq: int = 7
    nboundary: int = 3
    coords: str = "schwarzschild"
    rmin: float = 2.1  #: innermost radius the table of s(r) must reach (the accretion radius)
    seed: int = 1
    hfact: float = 1.0
    constants: bondi.MichelConstants = field(init=False)

    def __post_init__(self) -> None:
        self.constants = bondi.michel_constants(self.rc, self.gamma)
        self.directions = geodesic_sphere(self.nfreq)
        n = len(self.directions)
        self.spacing = np.sqrt(4 * np.pi * self.rinj**2 / n)
        vinj = -float(self.flow(np.array([self.rinj])).drdt[0])
        self.dt_inj = self.spacing / vinj
        self.mass = self.constants.mdot * self.dt_inj / n
        # s(r) on a grid from below rmin to beyond the outermost boundary shell
        grid = np.geomspace(
            0.95 * self.rmin, self.rinj + 2 * (self.nboundary + 2) * self.spacing, 4000
        )
        speed = -self.flow(grid).drdt
        ds = 0.5 * (1 / speed[1:] + 1 / speed[:-1]) * np.diff(grid)
        s = np.concatenate([[0.0], np.cumsum(ds)])
        self._r, self._s = grid, s - np.interp(self.rinj, grid, s)

    @classmethod
    def from_header(cls, header: dict) -> MichelInflow:
        """The inflow a dump header describes (``header_entries``)."""
        return cls(
            rinj=header["inject_rinj"],
            rc=header["bondi_rc"],
            gamma=header["gamma"],
            nfreq=int(header["inject_nfreq"]),
            nboundary=int(header["inject_nboundary"]),
            coords=header["metric"],
            rmin=header["accradius1"],
            seed=int(header["inject_seed"]),
            hfact=header["hfact"],
        )

    def header_entries(self) -> dict:
        """What a dump must carry for the run to rebuild the inflow."""
        return {
            "inject": "michel",
            "inject_rinj": self.rinj,
            "bondi_rc": self.rc,
            "inject_nfreq": self.nfreq,
            "inject_nboundary": self.nboundary,
            "inject_seed": self.seed,
        }

    def flow(self, r: np.ndarray) -> bondi.Flow:
        """The exact solution at radii r."""
        return bondi.michel(r, self.constants, self.coords)

    def shell_radius(self, k: np.ndarray, t: float) -> np.ndarray:
        """Radius of shell k at time t."""
        return np.interp(np.asarray(k) * self.dt_inj - t, self._s, self._r)

    def shell_index(self, r: np.ndarray, t: float) -> np.ndarray:
        """The shell a particle at radius r belongs to at time t."""
        return np.rint((t + np.interp(r, self._r, self._s)) / self.dt_inj).astype(int)

    def shell_directions(self, k: int) -> np.ndarray:
        """Unit vectors of shell k (the geodesic sphere turned by shell k's own random rotation)."""
        return Rotation.random(random_state=self.seed * 1_000_003 + k).apply(self.directions)

    def shells(self, ks: list[int], t: float, itype: int) -> Particles:
        """Particles of shells ks at time t, on the exact solution."""
        units = np.concatenate([self.shell_directions(k) for k in ks])
        r = np.concatenate([np.full(len(self.directions), self.shell_radius(k, t)) for k in ks])
        p = Particles.zeros(len(r), mass=self.mass)
        p.massoftype[ITYPE_BOUNDARY - 1] = self.mass
        p.itype[:] = itype
        p.add_fluid()
        self._set_exact(p, np.arange(p.n), units, r)
        p.fluid["rhostar"][:] = self.flow(r).rhostar
        p.fluid["omega"][:] = 1.0
        p.h[:] = self.hfact * (self.mass / p.fluid["rhostar"]) ** (1 / 3)
        return p

    def initial(self) -> Particles:
        """The flow at t = 0: gas from rmin out to r_inj, and the boundary shells outside it."""
        kmin = int(np.ceil(np.interp(self.rmin, self._r, self._s) / self.dt_inj))
        gas = self.shells(list(range(kmin, 1)), 0.0, ITYPE_GAS)
        gas.append(self.shells(list(range(1, self.nboundary + 1)), 0.0, ITYPE_BOUNDARY))
        return gas

    def update(self, p: Particles, tprev: float, t: float) -> int:
        """After a step from tprev to t (the boundary held where the last update put it, at tprev):
        boundary shells that crossed r_inj become gas, new ones are added outside, and every
        boundary particle is put back on the exact solution. Returns the number of particles added."""
        bnd = np.flatnonzero(p.itype == ITYPE_BOUNDARY)
        k = self.shell_index(np.linalg.norm(p.xyz[bnd], axis=1), tprev)
        crossed = k * self.dt_inj <= t
        p.itype[bnd[crossed]] = ITYPE_GAS
        kmax = int(k.max()) if len(k) else int(np.floor(t / self.dt_inj))
        new = [kk for kk in range(kmax + 1, int(np.floor(t / self.dt_inj)) + self.nboundary + 1)]
        bnd, k = bnd[~crossed], k[~crossed]
        if bnd.size:
            r0 = np.linalg.norm(p.xyz[bnd], axis=1)
            self._set_exact(p, bnd, p.xyz[bnd] / r0[:, None], self.shell_radius(k, t))
        if new:
            p.append(self.shells(new, t, ITYPE_BOUNDARY))
        return len(new) * len(self.directions)

    def _set_exact(self, p: Particles, idx: np.ndarray, units: np.ndarray, r: np.ndarray) -> None:
        """Put particles idx at radii r along the unit vectors units, with the exact velocity, density
        and internal energy there, and their conserved p and K (rho* and h stay the SPH ones)."""
        flow = self.flow(r)
        f = p.fluid
        xyz = np.ascontiguousarray(units * r[:, None])
        vxyz = np.ascontiguousarray(units * flow.drdt[:, None])
        dens, u = np.ascontiguousarray(flow.rho), np.ascontiguousarray(flow.u)
        rhostar, pxyz, en = np.zeros(len(idx)), np.zeros((len(idx), 3)), np.zeros(len(idx))
        core.prim2cons(xyz, vxyz, dens, u, "entropy", rhostar, pxyz, en)
        p.xyz[idx], p.vxyz[idx], p.pxyz[idx] = xyz, vxyz, pxyz
        f["en"][idx], f["dens"][idx], f["u"][idx] = en, dens, u
        f["pr"][idx] = (self.gamma - 1) * dens * u
        f["w"][idx] = 1 + self.gamma * u
        f["fxyz"][idx] = 0.0
        f["den"][idx] = 0.0
