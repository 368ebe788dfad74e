"""Particle arrangements for spherical set-ups: geodesic spheres and radially stretched lattices."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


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


def shell_mass(rin: float, rout: float, rhostar: Callable[[np.ndarray], np.ndarray]) -> float:
    """4 pi int_rin^rout rho*(r) r^2 dr."""
    grid = np.linspace(rin, rout, 4001)
    return float(np.trapezoid(4 * np.pi * grid**2 * rhostar(grid), grid))


def _lattice_in_shell(rin: float, rout: float, dx: float) -> np.ndarray:
    g = np.arange(-rout, rout + dx, dx) + 0.5 * dx
    x = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T
    r = np.linalg.norm(x, axis=1)
    return x[(r > rin) & (r < rout)]


def stretched_shell(
    rin: float, rout: float, rhostar: Callable[[np.ndarray], np.ndarray], npart: int
) -> np.ndarray:
    """About npart positions between rin and rout whose number density follows rho*(r): a cubic
    lattice in the shell (its spacing bisected until it holds npart points, or the nearest count
    the lattice allows), stretched radially so that the mass inside each radius matches."""
    lo, hi = 0.3, 3.0
    dx0 = (4 * np.pi / 3 * (rout**3 - rin**3) / npart) ** (1 / 3)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if len(_lattice_in_shell(rin, rout, mid * dx0)) > npart:
            lo = mid
        else:
            hi = mid
    x = _lattice_in_shell(rin, rout, hi * dx0)
    r0 = np.linalg.norm(x, axis=1)
    grid = np.linspace(rin, rout, 4001)
    dm = 4 * np.pi * grid**2 * rhostar(grid)
    mass = np.concatenate([[0.0], np.cumsum(0.5 * (dm[1:] + dm[:-1]) * np.diff(grid))])
    frac = (r0**3 - rin**3) / (rout**3 - rin**3)
    r = np.interp(frac * mass[-1], mass, grid)
    return x * (r / r0)[:, None]
