"""Uniform particle lattices filling a periodic cube of side ``side`` centred on the origin.

- cubic: n^3 points at the centres of n^3 cells (``cubic`` for any box of cells);
- close-packed: face-centred cubic, as triangular layers stacked ABC (each layer shifted by a
  third of a row spacing over the holes of the one below); n points along x, an even number of
  rows (spacing dx sqrt(3)/2) and a multiple of three layers (dx sqrt(6)/3), each stretched by
  less than a spacing so that the lattice is periodic in the box (PHANTOM's set_unifdis makes
  the same choice of counts, so the two codes put the same number of particles in a box);
  ``close_packed`` lays the same lattice in any box of rows and layers.
"""

from __future__ import annotations

import numpy as np


def cubic(
    nx: int, ny: int, nz: int, spacing: tuple[float, float, float], i0: int = 0
) -> np.ndarray:
    """(nx ny nz, 3) cell centres of a rectangular lattice in [i0 dx, (i0 + nx) dx] x [0, ny dy]
    x [0, nz dz] (spacing = dx, dy, dz)."""
    axes = [
        (np.arange(i0, i0 + nx) + 0.5) * spacing[0],
        (np.arange(ny) + 0.5) * spacing[1],
        (np.arange(nz) + 0.5) * spacing[2],
    ]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T


def cubic_box(n: int, side: float) -> np.ndarray:
    """(n^3, 3) points of a cubic lattice of spacing side/n."""
    return cubic(n, n, n, (side / n,) * 3) - 0.5 * side


def close_packed_counts(n: int) -> tuple[int, int, int]:
    """Points along x, rows along y and layers along z of the periodic close-packed lattice with
    n points along x in a cube: as many rows and layers as fit at the ideal spacings, rounded
    down to an even number and a multiple of three."""
    ny = int((1 - 1e-12) * n / np.sqrt(0.75)) + 1
    nz = int((1 - 1e-12) * n / (np.sqrt(6.0) / 3)) + 1
    return n, 2 * (ny // 2), 3 * (nz // 3)


def close_packed(
    nx: int, ny: int, nz: int, spacing: tuple[float, float, float], i0: int = 0
) -> np.ndarray:
    """(nx ny nz, 3) points of a face-centred-cubic lattice in [i0 dx, (i0 + nx) dx] x [0, ny dy]
    x [0, nz dz] (spacing = dx, dy, dz): rows along x, an even number ny of them per layer (each
    row shifted by dx/2 from the last), nz layers stacked ABC (nz = 1: one triangular layer, the
    2D close packing). Periodic in y and z when ny is even and nz a multiple of three (or 1)."""
    dx, dy, dz = spacing
    i, j, k = (
        a.ravel()
        for a in np.meshgrid(np.arange(i0, i0 + nx), np.arange(ny), np.arange(nz), indexing="ij")
    )
    layer = k % 3 if nz > 1 else np.zeros_like(k)  # A, B, C
    x = (i + 0.25 + 0.5 * ((j + layer) % 2)) * dx
    y = (j + (layer + 0.5) / 3 if nz > 1 else j + 0.5) * dy
    z = (k + 0.5) * dz
    return np.column_stack([x, y, z])


def close_packed_box(n: int, side: float) -> np.ndarray:
    """(nx ny nz, 3) points of the periodic face-centred-cubic lattice with n points along x."""
    counts = close_packed_counts(n)
    return close_packed(*counts, tuple(side / c for c in counts)) - 0.5 * side


#: Roberts' 2D additive recurrence (2018): alpha_k = 1/phi^k, phi the plastic number (phi^3 = phi + 1)
PLASTIC = 1.324717957244746
ROBERTS_2D = np.array([1 / PLASTIC, 1 / PLASTIC**2])


def roberts_2d(n: int) -> np.ndarray:
    """(n, 2) points of Roberts' quasi-random sequence in the unit square, frac(1/2 + i alpha), i = 1..n."""
    return np.mod(0.5 + np.outer(np.arange(1, n + 1), ROBERTS_2D), 1.0)
