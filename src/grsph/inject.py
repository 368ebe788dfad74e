"""The inflow boundary of the steady Bondi (Michel) flow: LP19's injection (LP19 Sec. 5).

At t = 0 the region inside the injection radius holds the exact flow on a radially stretched
lattice (``initial``). Shells of particles on icosahedral geodesic spheres (10 nfreq^2 + 2 points, each shell turned by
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
from grsph.spheres import geodesic_sphere, shell_mass, stretched_shell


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
    ien_type: str = "entropy"  #: the run's energy variable (grsph.variants.ENERGY_VARIABLES)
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
            ien_type=header["ien_type"],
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
        """The exact solution at radii r (solved once per distinct radius: a shell shares one)."""
        ru, inv = np.unique(np.asarray(r, dtype=float), return_inverse=True)
        f = bondi.michel(ru, self.constants, self.coords)
        return bondi.Flow(*(getattr(f, name)[inv] for name in bondi.Flow.__dataclass_fields__))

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
        return self._exact_particles(units, r, itype)

    def _exact_particles(self, units: np.ndarray, r: np.ndarray, itype: int) -> Particles:
        """Particles of type itype at radii r along units, on the exact solution, h from its rho*."""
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
        """The flow at t = 0: gas on a radially stretched lattice from rmin to half a spacing inside
        r_inj (a lattice, not shells: shells of equal time spacing would be stretched radially
        tenfold by r = 4M, beyond the kernel's reach), shell 0 at r_inj, and the boundary shells."""
        rtop = self.rinj - 0.5 * self.spacing

        def rhostar(r: np.ndarray) -> np.ndarray:
            return self.flow(r).rhostar

        npart = round(shell_mass(self.rmin, rtop, rhostar) / self.mass)
        x = stretched_shell(self.rmin, rtop, rhostar, npart)
        r = np.linalg.norm(x, axis=1)
        gas = self._exact_particles(x / r[:, None], r, ITYPE_GAS)
        gas.append(self.shells([0], 0.0, ITYPE_GAS))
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
        and internal energy there, and their conserved p and energy variable (rho* and h stay the SPH ones)."""
        flow = self.flow(r)
        f = p.fluid
        xyz = np.ascontiguousarray(units * r[:, None])
        vxyz = np.ascontiguousarray(units * flow.drdt[:, None])
        dens, u = np.ascontiguousarray(flow.rho), np.ascontiguousarray(flow.u)
        rhostar, pxyz, en = np.zeros(len(idx)), np.zeros((len(idx), 3)), np.zeros(len(idx))
        with core.saved_settings():  # the flow's own metric and gas, whatever the core holds
            core.set_metric(self.coords)
            core.set_eos(2, self.gamma)
            core.prim2cons(xyz, vxyz, dens, u, self.ien_type, rhostar, pxyz, en)
        p.xyz[idx], p.vxyz[idx], p.pxyz[idx] = xyz, vxyz, pxyz
        f["en"][idx], f["dens"][idx], f["u"][idx] = en, dens, u
        f["pr"][idx] = (self.gamma - 1) * dens * u
        f["w"][idx] = 1 + self.gamma * u
        f["fxyz"][idx] = 0.0
        f["den"][idx] = 0.0
