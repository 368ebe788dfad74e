"""The k-d tree neighbour search against brute force: uniform, clustered and periodic sets, 1-3D."""

from __future__ import annotations

import numpy as np
import pytest

from grsph import core


def _brute_force(x, h, ndim, periodic, symmetric, radkern=2.0):
    dx = x[:, None, :ndim] - x[None, :, :ndim]
    if periodic:
        dx -= np.round(dx)  # unit box
    r = np.sqrt((dx**2).sum(-1))
    hh = np.maximum(h[:, None], h[None, :]) if symmetric else np.broadcast_to(h[:, None], r.shape)
    return (r < radkern * hh).sum(axis=1) - 1


def _particles(kind, n, ndim, rng):
    x = np.zeros((n, 3))
    x[:, :ndim] = rng.random((n, ndim))
    h = np.full(n, 1.2 * n ** (-1.0 / ndim)) * (1 + 0.5 * rng.random(n))
    if kind == "clustered":  # half the particles in a blob 100 times denser per dimension
        m = n // 2
        x[:m, :ndim] = 0.5 + 0.005 * rng.standard_normal((m, ndim))
        h[:m] *= 0.01
    elif kind == "stream":  # a thin filament along x, as a tidal stream
        x[:, 1:ndim] = 0.5 + 1e-3 * rng.standard_normal((n, ndim - 1))
        h *= 0.2
    x[:, :ndim] %= 1.0
    return x, h


@pytest.mark.parametrize("ndim", [1, 2, 3])
@pytest.mark.parametrize("kind", ["uniform", "clustered", "stream"])
@pytest.mark.parametrize("periodic", [False, True])
def test_neighbours_match_brute_force(ndim, kind, periodic):
    """Every particle finds exactly the neighbours brute force finds, gather and symmetric."""
    if kind == "stream" and ndim == 1:
        pytest.skip("a filament needs two or more dimensions")
    rng = np.random.default_rng(7 + ndim)
    core.set_kernel("cubic", ndim)
    core.set_boundaries([periodic and d < ndim for d in range(3)], (0, 0, 0), (1, 1, 1))
    x, h = _particles(kind, 2000, ndim, rng)
    for symmetric in (False, True):
        got = core.neighbour_count(x, h, symmetric)
        np.testing.assert_array_equal(got, _brute_force(x, h, ndim, periodic, symmetric))


def test_dead_particles_are_skipped():
    """Particles with h <= 0 (accreted) are neither searched nor found."""
    rng = np.random.default_rng(1)
    core.set_kernel("quintic", 3)
    core.set_boundaries()
    x, h = _particles("uniform", 500, 3, rng)
    h[::3] = -1.0
    got = core.neighbour_count(x, h)
    live = h > 0
    ref = _brute_force(x[live], h[live], 3, False, False, radkern=3.0)
    np.testing.assert_array_equal(got[live], ref)
    assert np.all(got[~live] == 0)
