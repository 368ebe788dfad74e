"""The metrics against identities and independent constructions, to round-off."""

from __future__ import annotations

import numpy as np
import pytest

from grsph import core
from grsph.analytic import coordinates
from grsph.core import GrsphError
from grsph.variants import METRICS

# every registered metric; the rotating ones at spins of both signs, extremal and zero
CASES = [
    (m.name, a)
    for m in METRICS.values()
    for a in ((0.9, -0.5, 1.0, -0.99, 0.0) if m.rotating else (0.0,))
]
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def points():
    """Random points outside r = 3 (off the axis and the equator), plus points on both."""
    rng = np.random.default_rng(42)
    x = rng.uniform(-12, 12, (400, 3))
    x = x[np.linalg.norm(x, axis=1) > 3.0]
    extra = np.array([[4.0, 0, 0], [0, 5.0, 0], [3.0, 4.0, 0], [0.3, 0.2, 6.0]])
    return np.vstack([x, extra])


@pytest.mark.parametrize(("metric", "spin"), CASES)
def test_inverse_and_determinant(metric, spin, points):
    """g_{mu nu} g^{nu lambda} = delta and det g = -1 (sqrt(-g) = 1) to a few eps times |g|."""
    core.set_metric(metric, 1.0, spin)
    gcov, gcon, sqrtg = core.metric_at(points)
    scale = np.abs(gcov).max(axis=(1, 2)) * np.abs(gcon).max(axis=(1, 2))
    err = np.abs(np.einsum("nab,nbc->nac", gcov, gcon) - np.eye(4)).max(axis=(1, 2))
    assert np.all(err <= 20 * EPS * scale)  # 4-term sums of products: a few eps per entry
    assert np.allclose(np.linalg.det(gcov), -1.0, atol=100 * EPS * scale.max() ** 2, rtol=0)
    assert np.all(sqrtg == 1.0)
    assert np.allclose(gcov, np.swapaxes(gcov, 1, 2), atol=0) and np.allclose(
        gcon, np.swapaxes(gcon, 1, 2), atol=0
    )


@pytest.mark.parametrize(("metric", "spin"), CASES)
def test_derivatives_match_finite_differences(metric, spin, points):
    """Analytic dg/dx^i against 4th-order centred differences (truncation ~ h^4 g^(5) ~ 1e-12, rounding ~ eps/h ~ 1e-13)."""
    core.set_metric(metric, 1.0, spin)
    d = core.metric_derivs_at(points)
    h = 1e-3
    fd = np.zeros_like(d)
    for k in range(3):
        dx = np.zeros(3)
        dx[k] = h
        g = [core.metric_at(points + s * dx)[0] for s in (-2, -1, 1, 2)]
        fd[..., k] = (g[0] - 8 * g[1] + 8 * g[2] - g[3]) / (12 * h)
    assert np.abs(d - fd).max() < 1e-9


def test_kerr_spin_zero_is_schwarzschild(points):
    """Kerr (both forms' BL version) with a = 0 equals the separate Schwarzschild module."""
    core.set_metric("kerr", 1.0, 0.0)
    gk, gik, _ = core.metric_at(points)
    dk = core.metric_derivs_at(points)
    core.set_metric("schwarzschild")
    gs, gis, _ = core.metric_at(points)
    ds = core.metric_derivs_at(points)
    np.testing.assert_allclose(gk, gs, rtol=0, atol=10 * EPS * np.abs(gs).max())
    np.testing.assert_allclose(gik, gis, rtol=0, atol=10 * EPS * np.abs(gis).max())
    np.testing.assert_allclose(dk, ds, rtol=0, atol=100 * EPS * np.abs(ds).max())


BL_POINTS = [
    (5.0, 0.7, 0.3),
    (3.0, 2.0, -1.0),
    (10.0, 1.5, 2.5),
    (2.5, np.pi / 2, 1.0),
    (20.0, 0.1, 4.0),
]


@pytest.mark.parametrize(
    ("metric", "spin"),
    [
        ("schwarzschild", 0.0),
        ("kerr", 0.9),
        ("kerr", -0.7),
        ("kerrschild", 0.9),
        ("kerrschild", -0.5),
        ("kerrschild", 0.0),
    ],
)
def test_metric_is_the_transformed_boyer_lindquist_metric(metric, spin):
    """g_Cart = J^-T g_BL J^-1 with J the Jacobian from BL (t,r,th,ph): fixes coordinates and spin sense."""
    core.set_metric(metric, 1.0, spin)
    for r, th, ph in BL_POINTS:
        if r * r - 2 * r + spin * spin <= 0:
            continue
        jinv = np.linalg.inv(coordinates.jacobian(metric, spin, r, th, ph))
        expected = jinv.T @ coordinates.bl_metric(spin, r, th) @ jinv
        x = coordinates.position(metric, spin, r, th, ph)
        gcov = core.metric_at(x)[0][0]
        np.testing.assert_allclose(gcov, expected, rtol=0, atol=1e-13 * np.abs(expected).max())
        assert core.metric_radius(x)[0][0] == pytest.approx(r, rel=1e-14)


def test_kerr_bl_component_form():
    """Cartesian-BL Kerr matches the component formulas of docs/theory.md (Metrics) (g_xx, g_xy, g_xz, g_zz, g_tx)."""
    a = 0.9
    core.set_metric("kerr", 1.0, a)
    x, y, z = 5.0, 3.0, 2.0
    r = core.metric_radius(np.array([x, y, z]))[0][0]
    rho2 = r * r + a * a * z * z / (r * r)
    delta = r * r - 2 * r + a * a
    s = r * r + a * a
    g = core.metric_at(np.array([x, y, z]))[0][0]
    assert g[1, 1] == pytest.approx(
        1 + 2 * r * (r * r * s * x * x + a * a * delta * y * y) / (delta * s * s * rho2), rel=1e-14
    )
    assert g[1, 2] == pytest.approx(
        2 * r * (r**4 + a * a * (r * r - delta)) * x * y / (delta * s * s * rho2), rel=1e-14
    )
    assert g[1, 3] == pytest.approx(2 * r * x * z / (delta * rho2), rel=1e-14)
    assert g[3, 3] == pytest.approx(1 + 2 * s * z * z / (delta * r * rho2), rel=1e-14)
    assert g[0, 1] == pytest.approx(2 * a * r * y / (rho2 * s), rel=1e-14)


def test_kerr_radius_solves_spheroid_equation():
    """r(x,y,z) satisfies (x^2+y^2)/(r^2+a^2) + z^2/r^2 = 1, including inside R < a (no cancellation)."""
    a = 0.99
    core.set_metric("kerrschild", 1.0, a)
    pts = np.array(
        [[5.0, 3.0, 2.0], [0.5, 0.3, 0.2], [0.1, 0.0, 0.05], [0.0, 0.0, 3.0], [2.0, 1.0, 1e-8]]
    )
    r = core.metric_radius(pts)[0]
    lhs = (pts[:, 0] ** 2 + pts[:, 1] ** 2) / (r * r + a * a) + pts[:, 2] ** 2 / (r * r)
    np.testing.assert_allclose(lhs, 1.0, rtol=1e-13)
    # PHANTOM's misplaced bracket would give 43.67 at (5,3,2), a = 0.9 (docs/theory.md, Metrics)
    core.set_metric("kerrschild", 1.0, 0.9)
    assert core.metric_radius(np.array([5.0, 3.0, 2.0]))[0][0] ** 2 == pytest.approx(
        37.28, abs=0.01
    )


@pytest.mark.parametrize("spin", [0.0, 0.5, 0.9, 1.0])
def test_horizon_radius(spin):
    """The core and Python agree on r_+ = M + sqrt(M^2 - a^2)."""
    core.set_metric("kerr", 1.0, spin)
    assert core.metric_radius(np.zeros((1, 3)) + 5)[1] == pytest.approx(
        METRICS["kerr"].horizon(spin)
    )


@pytest.mark.parametrize(
    ("metric", "mass", "spin", "match"),
    [
        ("kerr", 1.0, 1.01, "spin"),
        ("kerr", 1.0, -1.5, "spin"),
        ("kerr", -1.0, 0.5, "mass"),
        ("schwarzschild", 0.0, 0.0, "mass"),
        ("schwarzschild", 1.0, 0.3, "spin"),
        ("minkowski", 1.0, 0.1, "spin"),
        ("kerr", float("nan"), 0.0, "non-finite"),
    ],
)
def test_bad_spacetime_parameters_raise(metric, mass, spin, match):
    """|a| > M, M <= 0 and spin in a non-rotating metric are clear errors, and leave the metric unchanged."""
    core.set_metric("kerr", 1.0, 0.5)
    with pytest.raises(GrsphError, match=match):
        core.set_metric(metric, mass, spin)
    assert core.metric_radius(np.array([[5.0, 0, 0]]))[1] == pytest.approx(
        METRICS["kerr"].horizon(0.5)
    )


@pytest.mark.parametrize(
    ("metric", "point"),
    [("schwarzschild", [1.5, 0, 0]), ("kerr", [0.0, 1.2, 0.0]), ("kerrschild", [0.0, 0.0, 0.0])],
)
def test_singular_points_are_reported(metric, point):
    """Inside the BL horizon, and at r = 0 in Kerr-Schild, the metric reports the particle instead of returning Inf."""
    core.set_metric(metric, 1.0, 0.9 if metric != "schwarzschild" else 0.0)
    with pytest.raises(GrsphError, match="singular") as info:
        core.metric_at(np.array([[10.0, 0, 0], point]))
    assert info.value.particle == 1


def test_kerrschild_regular_through_horizon():
    """Kerr-Schild components stay finite and the inverse exact across r_+ and r_-."""
    core.set_metric("kerrschild", 1.0, 0.9)
    rs = np.linspace(0.5, 3.0, 50)
    pts = np.column_stack([rs, np.zeros_like(rs), 0.3 * rs])
    gcov, gcon, _ = core.metric_at(pts)
    assert np.all(np.isfinite(gcov)) and np.all(np.isfinite(gcon))
    assert np.abs(np.einsum("nab,nbc->nac", gcov, gcon) - np.eye(4)).max() < 1e-13
