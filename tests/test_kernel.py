"""The SPH kernels (normalisation, gradient, compact support) in 1, 2 and 3 dimensions."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from grsph import core
from grsph.variants import KERNELS

CASES = [(k, d) for k in KERNELS for d in (1, 2, 3)]
# the usual hfact of each kernel (Price 2012; Dehnen & Aly 2012), checked against the core's
HFACT = {"cubic": 1.2, "quintic": 1.0, "wendlandc4": 1.5}
SURFACE = {1: 2.0, 2: 2 * np.pi, 3: 4 * np.pi}  # measure of the unit sphere in d dimensions


def _gauss(kernel, fn, pieces):
    """Integral of fn(q) over [0, R], Gauss-Legendre on each polynomial piece (exact for degree < 40)."""
    x, wts = np.polynomial.legendre.leggauss(20)
    total = 0.0
    for a, b in itertools.pairwise(pieces):
        q = 0.5 * (b - a) * x + 0.5 * (b + a)
        total += 0.5 * (b - a) * np.sum(wts * fn(q))
    return total


@pytest.mark.parametrize(("kernel", "ndim"), CASES)
def test_kernel_normalised(kernel, ndim):
    """S_d int_0^R C_d f(q) q^(d-1) dq = 1; the quadrature is exact on each polynomial piece."""
    core.set_kernel(kernel, ndim)
    _, _, radkern, cnorm, hfact = core.kernel_values(np.zeros(1))
    assert hfact == KERNELS[kernel].hfact == HFACT.get(kernel, hfact)
    pieces = np.arange(0, radkern + 0.5)

    def integrand(q):
        return core.kernel_values(q)[0] * q ** (ndim - 1)

    assert SURFACE[ndim] * cnorm * _gauss(kernel, integrand, pieces) == pytest.approx(
        1.0, rel=1e-13
    )


@pytest.mark.parametrize(("kernel", "ndim"), CASES)
def test_kernel_gradient_and_support(kernel, ndim):
    """df/dq equals the centred difference of f (error ~ h^2 f''' ~ 1e-10), f' <= 0, and f = f' = 0 for q >= R."""
    core.set_kernel(kernel, ndim)
    _, _, radkern, _, _ = core.kernel_values(np.zeros(1))
    q = np.linspace(0.01, radkern - 0.01, 400)
    f, df, *_ = core.kernel_values(q)
    h = 1e-5
    fd = (core.kernel_values(q + h)[0] - core.kernel_values(q - h)[0]) / (2 * h)
    assert np.abs(df - fd).max() < 1e-8 * np.abs(f).max()
    assert np.all(df <= 0) and np.all(f > 0)
    out = np.array([radkern, radkern + 1e-12, radkern + 1.0, 10.0])
    f_out, df_out, *_ = core.kernel_values(out)
    assert np.all(f_out == 0) and np.all(df_out == 0)
    # smooth at the origin: f'(0) = 0
    assert core.kernel_values(np.zeros(1))[1][0] == pytest.approx(0.0, abs=1e-12)


def test_bad_kernel_choice():
    """An unknown kernel name or dimension is a clear error."""
    with pytest.raises(ValueError, match="unknown kernel"):
        core.set_kernel("gaussian", 3)
    with pytest.raises(core.GrsphError):
        core.set_kernel("cubic", 4)
