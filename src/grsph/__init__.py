"""grsph: general-relativistic smoothed particle hydrodynamics on fixed spacetimes.

Typical use, after ``grsph-setup orbit`` and ``grsph-run orbit.in``::

    import grsph
    d = grsph.read_dump("orbit_00010.h5")
    d.time, d.header["spin"], d.xyz, d.vxyz
    sdf = grsph.to_sarracen(d)  # sarracen's renderers and analysis on the dump

The Fortran core is ``grsph._core``; ``grsph.core`` wraps it.

OpenMP threads that wait for work spin for a while before they sleep. libgomp spins 300000
times by default, which on a machine shared with other work costs far more than a fair share
(a 128-particle sound wave: 8.2 s instead of 1.8 s with four other busy processes on 2 cores).
Unless the user chose (OMP_WAIT_POLICY or GOMP_SPINCOUNT set), grsph sets GOMP_SPINCOUNT = 1000
before the core, and with it libgomp, is loaded: as fast as the default on an idle machine for
runs of 1e4 particles and more, 10-25 % slower on runs of a few hundred (docs/building.md,
OpenMP threads; docs/benchmarks.md measures both).
"""

import os

#: libgomp's spin count grsph sets unless the user set a wait policy (module header)
GOMP_SPINCOUNT_DEFAULT = "1000"
if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
    os.environ["GOMP_SPINCOUNT"] = GOMP_SPINCOUNT_DEFAULT

from grsph.dump import Dump, read_dump  # noqa: E402 (after the OpenMP setting, which must come first)

__version__ = "0.1.0"
__all__ = ["Dump", "__version__", "read_dump", "to_sarracen"]


def to_sarracen(dump, live_only: bool = True):
    """The dump (a Dump or a file name) as a SarracenDataFrame (grsph.interop; needs sarracen)."""
    from grsph.interop import to_sarracen as convert

    return convert(dump, live_only)
