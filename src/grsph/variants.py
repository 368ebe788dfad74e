"""The registries of the core's variant families: metrics, kernels, viscosities, energy variables
and equations of state.

Each family is written down once, here: a name (the word users write in ``.in`` and ``.setup``
files), the core's selector and a one-line description. What the core knows of a variant (a
kernel's support radius and default hfact, whether a metric takes a spin or has a coordinate
singularity at its horizon) is asked of the core at import, not copied. Parameter schemas,
scenes, plots and tests derive their choices from these dictionaries, and
``tests/test_build.py`` checks that each registry holds exactly the core's selectors, so a
variant added to the core without a name here (or the reverse) fails at once. How to add one:
docs/design.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grsph import _core

_api = _core.api

#: the family numbers of api_variant_ids (src/fortran/api/api.f90)
FAMILY_IDS: dict[str, int] = {"metric": 1, "kernel": 2, "viscosity": 3, "energy": 4, "eos": 5}


@dataclass(frozen=True)
class Metric:
    """A spacetime. ``rotating``: takes a spin; ``singular_horizon``: the horizon is a coordinate
    singularity (Boyer-Lindquist forms), so particles must be accreted outside it; ``curved``:
    there is a metric force at all."""

    name: str
    id: int
    doc: str
    rotating: bool = False
    singular_horizon: bool = False
    curved: bool = True

    def horizon(self, spin: float, mass: float = 1.0) -> float:
        """Outer horizon r_+ = M + sqrt(M^2 - a^2) (0 in flat spacetime)."""
        return mass * (1.0 + np.sqrt(1.0 - spin * spin)) if self.curved else 0.0

    def default_accradius(self, spin: float, mass: float = 1.0) -> float:
        """Just outside the horizon (1.05 r_+) where it is a coordinate singularity; between the
        horizons (r = M) where the coordinates go through it, since r is timelike there and every
        particle reaches it; none (0) in flat spacetime."""
        if not self.curved:
            return 0.0
        return 1.05 * self.horizon(spin, mass) if self.singular_horizon else mass

    def spin_error(self, spin: float) -> str | None:
        """Why ``spin`` is not allowed in this metric, or None."""
        if not -1.0 <= spin <= 1.0:
            return f"spin must lie in [-1, 1], got {spin}"
        if spin != 0.0 and not self.rotating:
            rotating = ", ".join(m.name for m in METRICS.values() if m.rotating)
            return f"the {self.name} metric has no spin (use {rotating})"
        return None


@dataclass(frozen=True)
class Kernel:
    """An SPH kernel: support radius ``radkern`` in units of h and its default ``hfact``."""

    name: str
    id: int
    doc: str
    radkern: float = 0.0
    hfact: float = 0.0


@dataclass(frozen=True)
class Variant:
    """A variant with no properties beyond its name and selector."""

    name: str
    id: int
    doc: str


def _metric(name: str, ident: int, doc: str) -> Metric:
    rotating, singular, curved, ierr = _api.api_metric_properties(ident)
    if ierr:
        raise RuntimeError(f"the core has no metric {ident} ({name})")
    return Metric(name, ident, doc, bool(rotating), bool(singular), bool(curved))


def _kernel(name: str, ident: int, doc: str) -> Kernel:
    radkern, hfact, ierr = _api.api_kernel_properties(ident)
    if ierr:
        raise RuntimeError(f"the core has no kernel {ident} ({name})")
    return Kernel(name, ident, doc, float(radkern), float(hfact))


METRICS: dict[str, Metric] = {
    m.name: m
    for m in (
        _metric("minkowski", 1, "flat spacetime, Cartesian coordinates"),
        _metric("schwarzschild", 2, "non-rotating hole, Cartesian Boyer-Lindquist coordinates"),
        _metric("kerr", 3, "rotating hole, Cartesian Boyer-Lindquist coordinates (LP19)"),
        _metric(
            "kerrschild",
            4,
            "rotating hole, Cartesian Kerr-Schild coordinates (through the horizon)",
        ),
    )
}

KERNELS: dict[str, Kernel] = {
    k.name: k
    for k in (
        _kernel("cubic", 1, "M4 cubic spline (Monaghan & Lattanzio 1985)"),
        _kernel("quintic", 2, "M6 quintic spline (Schoenberg 1946; LP19's choice)"),
        _kernel("wendlandc4", 3, "Wendland C4 (Wendland 1995; Dehnen & Aly 2012)"),
    )
}

VISCOSITIES: dict[str, Variant] = {
    v.name: v
    for v in (
        Variant("standard", 0, "the pair's velocity jump (LP19)"),
        Variant(
            "reconstructed",
            1,
            "what a limited linear reconstruction to the pair midpoint leaves of the jump "
            "(a smooth shear meets no viscosity)",
        ),
    )
}

ENERGY_VARIABLES: dict[str, Variant] = {
    v.name: v
    for v in (
        Variant("entropy", 1, "entropy K = P/rho^gamma (LP19's choice)"),
        Variant("energy", 2, "canonical energy e = -p_0 (total energy conserved exactly)"),
    )
}

EOS: dict[int, Variant] = {
    v.id: v
    for v in (
        Variant("adiabatic", 2, "adiabatic ideal gas P = (gamma - 1) rho u"),
        Variant("dust", 11, "zero pressure (test particles)"),
    )
}

REGISTRIES: dict[str, dict] = {
    "metric": METRICS,
    "kernel": KERNELS,
    "viscosity": VISCOSITIES,
    "energy": ENERGY_VARIABLES,
    "eos": EOS,
}


def core_ids(family: str) -> set[int]:
    """The selectors the core has for ``family`` (one of FAMILY_IDS)."""
    ids, nids, ierr = _api.api_variant_ids(FAMILY_IDS[family])
    if ierr:
        raise ValueError(f"unknown variant family {family!r}")
    return {int(i) for i in ids[:nids]}


def metric(name: str) -> Metric:
    """The registered metric ``name``; ValueError naming the choices otherwise."""
    if name not in METRICS:
        raise ValueError(f"unknown metric {name!r}; expected one of {', '.join(METRICS)}")
    return METRICS[name]


def kernel(name: str) -> Kernel:
    """The registered kernel ``name``; ValueError naming the choices otherwise."""
    if name not in KERNELS:
        raise ValueError(f"unknown kernel {name!r}; expected one of {', '.join(KERNELS)}")
    return KERNELS[name]
