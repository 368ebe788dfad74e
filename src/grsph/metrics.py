"""The registry of spacetimes: names, core selectors and what each needs.

``METRICS`` mirrors the Fortran constants of src/fortran/metric.f90 (a test checks it against
``grsph.core.metric_ids()``).
"""

from __future__ import annotations

import numpy as np

METRICS: dict[str, int] = {"minkowski": 1, "schwarzschild": 2, "kerr": 3, "kerrschild": 4}

#: metrics whose horizon is a coordinate singularity (particles must be accreted outside it)
BOYER_LINDQUIST = ("schwarzschild", "kerr")

DESCRIPTIONS: dict[str, str] = {
    "minkowski": "flat spacetime, Cartesian coordinates",
    "schwarzschild": "non-rotating hole, Cartesian Boyer-Lindquist coordinates",
    "kerr": "rotating hole, Cartesian Boyer-Lindquist coordinates (Liptai & Price 2019)",
    "kerrschild": "rotating hole, Cartesian Kerr-Schild coordinates (regular through the horizon)",
}


def available() -> dict[str, int]:
    """Names and core selectors of every metric."""
    return dict(METRICS)


def is_spinning(metric: str) -> bool:
    """True for the metrics that take a spin parameter."""
    return metric in ("kerr", "kerrschild")


def horizon_radius(metric: str, spin: float, mass: float = 1.0) -> float:
    """Outer horizon r_+ (0 for Minkowski)."""
    if metric == "minkowski":
        return 0.0
    return mass * (1.0 + np.sqrt(1.0 - spin * spin))


def default_accradius(metric: str, spin: float, mass: float = 1.0) -> float:
    """Default accretion radius: just outside the horizon (1.05 r_+) in Boyer-Lindquist forms,
    where the horizon is a coordinate singularity; between the horizons (r = M) in Kerr-Schild,
    where r is timelike so every particle reaches it; none (0) in Minkowski."""
    if metric == "minkowski":
        return 0.0
    if metric == "kerrschild":
        return mass
    return 1.05 * horizon_radius(metric, spin, mass)
