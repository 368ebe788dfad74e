"""The particle container: named numpy arrays owned by Python and passed to Fortran in place.

Vectors are C-ordered (n, 3) float64 arrays, handed to the core as their Fortran-ordered
(3, n) transposes without a copy. A particle with h <= 0 is dead (accreted), PHANTOM's
convention; its state stays frozen at the moment it was accreted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grsph import _core

NTYPES = 8  #: PHANTOM's maxtypes in a dust-free build
ITYPE_GAS = 1  #: PHANTOM's gas type; test particles are gas with ieos = 11 (zero pressure)
ITYPE_BOUNDARY = 3  #: PHANTOM's boundary type: fixed wall particles (shock-tube ends)
VECTORS = ("xyz", "vxyz", "pxyz")
SCALARS = ("h",)


def _core_fields() -> tuple[dict[str, int], dict[str, type]]:
    """The fluid fields of the core's record (fluid_state.f90), in its order: name -> components,
    and name -> numpy type ("name:3" a vector, "name@i1" a 1-byte integer, the others reals)."""
    ncomp: dict[str, int] = {}
    dtype: dict[str, type] = {}
    for entry in _core.api.api_fluid_fields().decode().split():
        name, _, kind = entry.partition("@")
        name, _, comps = name.partition(":")
        ncomp[name] = int(comps) if comps else 1
        dtype[name] = np.int8 if kind == "i1" else np.float64
    return ncomp, dtype


#: fluid arrays (None for test particles): name -> number of components (1 or 3), as the core
#: names them (en = entropy K or energy e, rhostar = rho*, omega = Omega, dens = rho, u, pr = P,
#: w = enthalpy, fxyz = dp/dt, den = d(en)/dt, phi = self-gravity potential, ibin = timestep bin)
FLUID, FLUID_DTYPE = _core_fields()


@dataclass
class Particles:
    """Positions xyz, coordinate velocities vxyz = dx/dt, canonical momenta pxyz = p_i,
    smoothing lengths h (negative when accreted), types itype and masses per type."""

    xyz: np.ndarray
    vxyz: np.ndarray
    pxyz: np.ndarray
    h: np.ndarray
    itype: np.ndarray
    massoftype: np.ndarray = field(default_factory=lambda: np.zeros(NTYPES))
    #: fluid state, the arrays of FLUID by name
    fluid: dict[str, np.ndarray] | None = None

    def __post_init__(self) -> None:
        n = len(self.xyz)
        for name in VECTORS:
            arr = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (n, 3):
                raise ValueError(f"particle array {name} has shape {arr.shape}, expected ({n}, 3)")
            setattr(self, name, arr)
        self.h = np.ascontiguousarray(self.h, dtype=np.float64)
        self.itype = np.ascontiguousarray(self.itype, dtype=np.int8)
        self.massoftype = np.asarray(self.massoftype, dtype=np.float64)
        if self.h.shape != (n,) or self.itype.shape != (n,):
            raise ValueError(f"h and itype must have shape ({n},)")
        if self.massoftype.shape != (NTYPES,):
            raise ValueError(f"massoftype must have {NTYPES} entries")
        if self.fluid is not None:
            for name, ncomp in FLUID.items():
                shape = (n, 3) if ncomp == 3 else (n,)
                arr = np.ascontiguousarray(
                    self.fluid.get(name, np.zeros(shape)), dtype=FLUID_DTYPE[name]
                )
                if arr.shape != shape:
                    raise ValueError(f"fluid array {name} has shape {arr.shape}, expected {shape}")
                self.fluid[name] = arr

    def add_fluid(self) -> None:
        """Allocate the fluid arrays (zeros)."""
        self.fluid = {}
        self.__post_init__()

    def append(self, other: Particles) -> None:
        """Add the particles of ``other`` (same kind, same masses per type) at the end, in place."""
        if other.is_fluid != self.is_fluid:
            raise ValueError("cannot append test particles to a fluid or the reverse")
        used = other.npartoftype > 0
        if not np.array_equal(other.massoftype[used], self.massoftype[used]):
            raise ValueError("appended particles must have the masses per type of the others")
        for name in (*VECTORS, "h", "itype"):
            setattr(self, name, np.concatenate([getattr(self, name), getattr(other, name)]))
        if self.fluid is not None:
            for name in FLUID:
                self.fluid[name] = np.concatenate([self.fluid[name], other.fluid[name]])
        self.__post_init__()

    @property
    def is_fluid(self) -> bool:
        """True for SPH particles, False for test particles."""
        return self.fluid is not None

    @property
    def ifixed(self) -> np.ndarray:
        """int8 flags of the particles the integrator does not move (boundary type)."""
        return (self.itype == ITYPE_BOUNDARY).astype(np.int8)

    @classmethod
    def zeros(cls, n: int, mass: float = 1.0, h: float = 1.0) -> Particles:
        """n gas particles at rest at the origin, each of mass ``mass``."""
        massoftype = np.zeros(NTYPES)
        massoftype[ITYPE_GAS - 1] = mass
        return cls(
            np.zeros((n, 3)),
            np.zeros((n, 3)),
            np.zeros((n, 3)),
            np.full(n, h),
            np.full(n, ITYPE_GAS, dtype=np.int8),
            massoftype,
        )

    @property
    def n(self) -> int:
        """Number of particles, alive or accreted."""
        return len(self.h)

    @property
    def alive(self) -> np.ndarray:
        """Mask of particles still evolved (h > 0)."""
        return self.h > 0

    @property
    def mass(self) -> np.ndarray:
        """Mass of each particle, massoftype[itype - 1]."""
        return self.massoftype[self.itype - 1]

    @property
    def npartoftype(self) -> np.ndarray:
        """Particle count per type (all particles, as PHANTOM counts)."""
        return np.bincount(self.itype - 1, minlength=NTYPES)[:NTYPES]
