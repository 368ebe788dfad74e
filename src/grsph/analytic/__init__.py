"""Exact and analytic solutions used by the setups, tests, plots and benchmarks.

Submodules
----------
kerr
    Characteristic radii, circular, eccentric-equatorial and spherical Kerr orbits, their
    constants of motion and fundamental frequencies (Boyer-Lindquist, M = 1 units allowed).
schwarzschild
    Apsidal precession of eccentric orbits and radial infall from rest (closed forms).
coordinates
    Boyer-Lindquist spherical states mapped to the Cartesian coordinates of each metric.
"""

from grsph.analytic import coordinates, kerr, schwarzschild

__all__ = ["coordinates", "kerr", "schwarzschild"]
