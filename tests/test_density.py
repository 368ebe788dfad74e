"""Density summation and the h iteration: lattices, random and clustered sets, against numpy."""

from __future__ import annotations

import numpy as np
import pytest

from grsph import core
from grsph.variants import KERNELS

CASES = [(k, d) for k in KERNELS for d in (1, 2, 3)]


def _setup(kernel, ndim, periodic=True, tolh=1e-8):
    core.set_kernel(kernel, ndim)
    _, _, radkern, cnorm, hfact = core.kernel_values(np.zeros(1))
    core.set_density_params(hfact, tolh)
    core.set_boundaries([periodic and d < ndim for d in range(3)], (0, 0, 0), (1, 1, 1))
    return radkern, cnorm, hfact


def _brute(x, h, m, ndim, periodic):
    """rho*_a and Omega_a by direct summation over all pairs (numpy, independent of the tree)."""
    dx = x[:, None, :ndim] - x[None, :, :ndim]
    if periodic:
        dx -= np.round(dx)
    r = np.sqrt((dx**2).sum(-1))
    q = r / h[:, None]
    f, df, *_ = core.kernel_values(q.ravel())
    f, df = f.reshape(q.shape), df.reshape(q.shape)
    cnorm = core.kernel_values(np.zeros(1))[3]
    rho = m * cnorm / h**ndim * f.sum(1)
    drho = -m * cnorm / h ** (ndim + 1) * (ndim * f + q * df).sum(1)
    return rho, 1 + h / (ndim * rho) * drho


def _lattice(nx, ndim):
    g = (np.arange(nx) + 0.5) / nx
    mesh = np.meshgrid(*([g] * ndim), indexing="ij")
    x = np.zeros((nx**ndim, 3))
    for d in range(ndim):
        x[:, d] = mesh[d].ravel()
    return x


@pytest.mark.parametrize(("kernel", "ndim"), CASES)
def test_density_on_a_lattice(kernel, ndim):
    """A uniform periodic lattice of unit density: rho* = 1 to the kernel's lattice-sum error (< 4e-3, measured
    <= 3e-3), the same at every particle, and equal to direct summation at the converged h to round-off."""
    _setup(kernel, ndim)
    nx = {1: 64, 2: 24, 3: 12}[ndim]
    x = _lattice(nx, ndim)
    n = len(x)
    h = np.full(n, 1.4 / nx)
    rho, omega = np.zeros(n), np.zeros(n)
    core.density(x, 1.0 / n, h, rho, omega)
    assert np.abs(rho - 1).max() < 4e-3
    assert np.ptp(rho) < 1e-10 * rho.mean() and np.ptp(h) < 1e-10 * h.mean()
    ref_rho, ref_omega = _brute(x, h, 1.0 / n, ndim, True)
    np.testing.assert_allclose(rho, ref_rho, rtol=1e-12)
    np.testing.assert_allclose(omega, ref_omega, rtol=1e-10)


@pytest.mark.parametrize(("kernel", "ndim"), CASES)
@pytest.mark.parametrize("periodic", [True, False])
def test_h_converged_on_random_sets(kernel, ndim, periodic):
    """Random particles, guesses off by factors of 3: h = hfact (m/rho*)^(1/d) to tolh, rho* and Omega as by direct summation."""
    _, _, hfact = _setup(kernel, ndim, periodic, tolh=1e-10)
    rng = np.random.default_rng(ndim)
    n = {1: 200, 2: 600, 3: 1200}[ndim]
    x = np.zeros((n, 3))
    x[:, :ndim] = rng.random((n, ndim))
    x[: n // 3, :ndim] = 0.3 + 0.02 * rng.random((n // 3, ndim))  # a dense clump
    m = 1.0 / n
    h = n ** (-1.0 / ndim) * rng.choice([0.3, 1.0, 3.0], n)
    rho, omega = np.zeros(n), np.zeros(n)
    core.density(x, m, h, rho, omega)
    # the iteration stops when |dh| < tolh h; the residual in h is then O(tolh) (Newton: quadratically smaller)
    np.testing.assert_allclose(h, hfact * (m / rho) ** (1.0 / ndim), rtol=1e-9)
    ref_rho, ref_omega = _brute(x, h, m, ndim, periodic)
    np.testing.assert_allclose(rho, ref_rho, rtol=1e-12)
    np.testing.assert_allclose(omega, ref_omega, rtol=1e-10, atol=1e-12)
    assert np.all(omega > 0)
