"""grsph: general-relativistic smoothed particle hydrodynamics on fixed spacetimes.

Typical use, after ``grsph-setup orbit`` and ``grsph-run orbit.in``::

    import grsph
    d = grsph.read_dump("orbit_00010.h5")
    d.time, d.header["spin"], d.xyz, d.vxyz

The Fortran core is ``grsph._core``; ``grsph.core`` wraps it.
"""

from grsph.dump import Dump, read_dump

__version__ = "0.1.0"
__all__ = ["Dump", "__version__", "read_dump"]
