"""Uniform particle lattices filling a periodic cube of side ``side`` centred on the origin.

- cubic: n^3 points at the centres of n^3 cells;
- close-packed: face-centred cubic, as triangular layers stacked ABC (each layer shifted by a
  third of a row spacing over the holes of the one below); n points along x, an even number of
  rows (spacing dx sqrt(3)/2) and a multiple of three layers (dx sqrt(6)/3), each stretched by
  less than a spacing so that the lattice is periodic in the box (PHANTOM's set_unifdis makes
  the same choice of counts, so the two codes put the same number of particles in a box).
"""

from __future__ import annotations

import numpy as np


def cubic_box(n: int, side: float) -> np.ndarray:
    """(n^3, 3) points of a cubic lattice of spacing side/n."""
    g = ((np.arange(n) + 0.5) / n - 0.5) * side
    return np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T


def close_packed_counts(n: int) -> tuple[int, int, int]:
    """Points along x, rows along y and layers along z of the periodic close-packed lattice with
    n points along x in a cube: as many rows and layers as fit at the ideal spacings, rounded
    down to an even number and a multiple of three."""
    ny = int((1 - 1e-12) * n / np.sqrt(0.75)) + 1
    nz = int((1 - 1e-12) * n / (np.sqrt(6.0) / 3)) + 1
    return n, 2 * (ny // 2), 3 * (nz // 3)


def close_packed_box(n: int, side: float) -> np.ndarray:
    """(nx ny nz, 3) points of the periodic face-centred-cubic lattice with n points along x."""
    nx, ny, nz = close_packed_counts(n)
    dx, dy, dz = side / nx, side / ny, side / nz
    i, j, k = (
        a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    )
    layer = k % 3  # A, B, C
    x = (i + 0.25 + 0.5 * ((j + layer) % 2)) * dx
    y = (j + (layer + 0.5) / 3) * dy
    z = (k + 0.5) * dz
    return np.column_stack([x, y, z]) - 0.5 * side


#: Roberts' 2D additive recurrence (2018): alpha_k = 1/phi^k, phi the plastic number (phi^3 = phi + 1)
PLASTIC = 1.324717957244746
ROBERTS_2D = np.array([1 / PLASTIC, 1 / PLASTIC**2])


def roberts_2d(n: int) -> np.ndarray:
    """(n, 2) points of Roberts' quasi-random sequence in the unit square, frac(1/2 + i alpha), i = 1..n."""
    return np.mod(0.5 + np.outer(np.arange(1, n + 1), ROBERTS_2D), 1.0)
