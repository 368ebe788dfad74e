"""grsph dumps as other tools' data: a SarracenDataFrame (sarracen, Harris & Tricco 2023, JOSS 8,
5263) with the particle mass, hfact and kernel its renderers and analysis need.

Sarracen weights a particle by m/rho, so its ``rho`` column holds rho* (the kernel-summed density,
whose m/rho* is the particle's coordinate volume, as in grsph.render); the rest-mass density is
``dens``. Sarracen's column density of ``rho`` is then the coordinate mass per area, and that of
``dens`` (with dens_weight=False) the integral of rho along the line of sight. sarracen has no
Wendland C4 kernel: WendlandC4Kernel below supplies it (Dehnen & Aly 2012, Table 1).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from grsph.dump import Dump, read_dump

if TYPE_CHECKING:
    import sarracen


def _wendland_kernel():
    """sarracen's BaseKernel for Wendland C4 (3D and 2D form; the 1D form of kernel.f90 too)."""
    from numba import njit
    from sarracen.kernels import BaseKernel

    class WendlandC4Kernel(BaseKernel):
        """Wendland C4, support 2h: f = (1 - q/2)^6 (1 + 3q + 35q^2/12) in 2D and 3D."""

        @staticmethod
        def get_radius() -> float:
            return 2.0

        @staticmethod
        @njit(fastmath=True)
        def w(q: float, ndim: int) -> float:
            if q >= 2.0 or q < 0.0:
                return 0.0
            t = 1.0 - 0.5 * q
            if ndim == 1:
                return 0.75 * t**5 * (1.0 + 2.5 * q + 2.0 * q * q)
            norm = 9.0 / (4.0 * np.pi) if ndim == 2 else 495.0 / (256.0 * np.pi)
            return norm * t**6 * (1.0 + 3.0 * q + 35.0 / 12.0 * q * q)

    return WendlandC4Kernel()


def sarracen_kernel(name: str):
    """The sarracen kernel object of grsph kernel ``name``."""
    from sarracen.kernels import CubicSplineKernel, QuinticSplineKernel

    if name == "cubic":
        return CubicSplineKernel()
    if name == "quintic":
        return QuinticSplineKernel()
    if name == "wendlandc4":
        return _wendland_kernel()
    raise ValueError(f"no sarracen kernel for grsph kernel {name!r}")


def to_sarracen(dump: Dump | str, live_only: bool = True) -> sarracen.SarracenDataFrame:
    """A SarracenDataFrame of a grsph dump (a Dump or a file name): x, y, z, h, vx, vy, vz, px,
    py, pz, itype, m, and for gas rho (= rho*), dens, u, pr, en; params mass (of gas), hfact,
    time, units, gamma, metric and spin; the dump's kernel set. Accreted particles (h <= 0) are
    left out unless ``live_only`` is False."""
    import sarracen

    d = dump if isinstance(dump, Dump) else read_dump(dump)
    p = d.particles
    keep = p.h > 0 if live_only else np.ones(p.n, bool)
    data = {c: p.xyz[keep, k] for k, c in enumerate("xyz")}
    data["h"] = p.h[keep]
    data |= {f"v{c}": p.vxyz[keep, k] for k, c in enumerate("xyz")}
    data |= {f"p{c}": p.pxyz[keep, k] for k, c in enumerate("xyz")}
    data["itype"] = p.itype[keep]
    data["m"] = p.massoftype[p.itype[keep] - 1]
    if p.fluid is not None:
        f = p.fluid
        data["rho"] = f["rhostar"][keep]
        for name in ("dens", "u", "pr", "en"):
            data[name] = f[name][keep]
    h = d.header
    params = {
        "mass": float(p.massoftype[0]),
        "hfact": float(h.get("hfact", 1.2)),
        "time": d.time,
        **{u: float(h[u]) for u in ("udist", "umass", "utime") if u in h},
        "gamma": float(h.get("gamma", 5.0 / 3.0)),
        "metric": str(h.get("metric", "minkowski")),
        "spin": float(h.get("spin", 0.0)),
    }
    sdf = sarracen.SarracenDataFrame(data, params=params)
    kernel = str(d.params.get("kernel", {}).get("kernel", "cubic"))
    sdf.kernel = sarracen_kernel(kernel)
    return sdf
