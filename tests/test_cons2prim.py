"""Conservative <-> primitive recovery for an ideal gas, in every metric, both energy variables."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from grsph import core, variants
from grsph.analytic.coordinates import position
from grsph.core import GrsphError

EPS = np.finfo(float).eps
GAMMA = 5.0 / 3.0


def _grid(metric: str, spin: float):
    """PHANTOM's test_cons2prim grid (its test_cons2prim): r in {2.1 .. 10}, 5 x 5 angles, v^i in
    {0, .25, .5, .75, .999} (timelike only), u in 1e-3 .. 1e7, rho in 1e-10 .. 1e3."""
    core.set_metric(metric, 1.0, spin)
    rs = [5.0] if metric == "minkowski" else [2.1, 2.5, 3.0, 5.0, 10.0]
    ths = np.linspace(0.1, np.pi - 0.1, 5)
    phs = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    pts = np.array(
        [position(metric, spin, r, th, ph) for r, th, ph in itertools.product(rs, ths, phs)]
    )
    gcov = core.metric_at(pts)[0]
    vs = np.array(list(itertools.product([0, 0.25, 0.5, 0.75, 0.999], repeat=3)))
    rows = []
    for x, g in zip(pts, gcov, strict=True):
        v4 = np.column_stack([np.ones(len(vs)), vs])
        ok = np.einsum("na,ab,nb->n", v4, g, v4) < 0
        for v in vs[ok]:
            for u, rho in itertools.product(
                [1e-3, 1e-1, 1e1, 1e3, 1e5, 1e7], [1e-10, 1e-5, 1.0, 1e3]
            ):
                rows.append((*x, *v, rho, u))
    a = np.array(rows)
    return (
        np.ascontiguousarray(a[:, :3]),
        np.ascontiguousarray(a[:, 3:6]),
        a[:, 6].copy(),
        a[:, 7].copy(),
    )


def _round_trip(xyz, v, rho, u, ien, guess_error=1e-2):
    n = len(rho)
    rs, p, en = np.zeros(n), np.zeros((n, 3)), np.zeros(n)
    core.prim2cons(xyz, v, rho, u, ien, rs, p, en)
    w = (1 + GAMMA * u) * (1 + guess_error)  # a previous-step guess, 1 % off
    v2, d2, u2, pr = np.zeros((n, 3)), np.zeros(n), np.zeros(n), np.zeros(n)
    core.cons2prim(xyz, rs, p, en, ien, w, v2, d2, u2, pr)
    return v2, d2, u2, pr, p


# every registered metric; the rotating ones at a = 0.9 and -0.99
METRICS = [
    (m.name, a) for m in variants.METRICS.values() for a in ((0.9, -0.99) if m.rotating else (0.0,))
]


@pytest.fixture(autouse=True)
def ideal_gas():
    core.set_eos(2, GAMMA)


@pytest.mark.parametrize(("metric", "spin"), METRICS)
def test_round_trip_entropy_form(metric, spin):
    """prim -> cons -> prim with the entropy variable returns rho, u, v to 1e-12 (the solver's tol_c2p) on the whole grid."""
    xyz, v, rho, u = _grid(metric, spin)
    v2, d2, u2, pr, _ = _round_trip(xyz, v, rho, u, "entropy")
    assert np.abs(d2 / rho - 1).max() < 1e-12
    assert np.abs(u2 / u - 1).max() < 1e-12
    assert np.abs(v2 - v).max() < 1e-12
    assert np.all(pr >= 0)


@pytest.mark.parametrize(("metric", "spin"), METRICS)
def test_round_trip_energy_form(metric, spin):
    """With the energy variable u is recovered to 1e-12 or to its condition number: e carries the thermal part
    (P/rho) alpha/Gamma beside a kinetic part ~ alpha w Gamma, so rounding e costs eps (w Gamma^2 + |p.beta| Gamma/alpha)/(P/rho)."""
    xyz, v, rho, u = _grid(metric, spin)
    v2, d2, u2, _pr, p = _round_trip(xyz, v, rho, u, "energy")
    gcov, gcon, _ = core.metric_at(xyz)
    alpha = 1 / np.sqrt(-gcon[:, 0, 0])
    beta = -gcon[:, 1:, 0] / gcon[:, 0, 0][:, None]
    v4 = np.column_stack([np.ones(len(u)), v])
    u0 = 1 / np.sqrt(-np.einsum("na,nab,nb->n", v4, gcov, v4))
    lorentz = alpha * u0
    w = 1 + GAMMA * u
    kappa = (w * lorentz**2 + np.abs(np.einsum("ni,ni->n", p, beta)) * lorentz / alpha) / (
        (GAMMA - 1) * u
    )
    tol = np.maximum(1e-12, 20 * EPS * kappa)
    assert np.all(np.abs(u2 / u - 1) < tol)
    assert np.all(np.abs(d2 / rho - 1) < tol) and np.abs(v2 - v).max() < 1e-12


@pytest.mark.parametrize("ien", ["entropy", "energy"])
def test_ultrarelativistic_minkowski(ien):
    """Lorentz factors up to 10^3 in Minkowski, hot and warm gas, recovered within the same bounds."""
    lorentz = np.array([1.0, 10.0, 100.0, 1000.0])
    speed = np.sqrt(1 - 1 / lorentz**2)
    n = len(speed)
    core.set_metric("minkowski")
    xyz = np.zeros((n, 3))
    v = np.column_stack([speed / np.sqrt(3)] * 3)
    for u in (1.0, 1e3):
        rho, uu = np.ones(n), np.full(n, u)
        v2, d2, u2, _pr, _ = _round_trip(xyz, v, rho, uu, ien)
        kappa = (1 + GAMMA * u) * lorentz**2 / ((GAMMA - 1) * u) if ien == "energy" else 0 * lorentz
        tol = np.maximum(1e-12, 20 * EPS * kappa)
        assert np.all(np.abs(u2 / u - 1) < tol) and np.all(np.abs(d2 - 1) < tol)
        np.testing.assert_allclose(v2, v, rtol=1e-12)


def test_unphysical_state_names_the_particle():
    """An energy too small for the momentum (negative pressure) raises, naming the particle and its state."""
    core.set_metric("minkowski")
    xyz, v = np.zeros((2, 3)), np.array([[0.5, 0, 0], [0.5, 0, 0]])
    rho, u = np.ones(2), np.ones(2)
    rs, p, en = np.zeros(2), np.zeros((2, 3)), np.zeros(2)
    core.prim2cons(xyz, v, rho, u, "energy", rs, p, en)
    en[1] = 0.1 * en[1]
    w, v2, d2, u2, pr = np.ones(2), np.zeros((2, 3)), np.zeros(2), np.zeros(2), np.zeros(2)
    with pytest.raises(GrsphError, match=r"did not converge at particle 1 \(.*energy=") as info:
        core.cons2prim(xyz, rs, p, en, "energy", w, v2, d2, u2, pr)
    assert info.value.particle == 1


@pytest.mark.parametrize("gamma", [4.0 / 3.0, 5.0 / 3.0, 2.0, 3.0])
def test_power_near_matches_pow(gamma):
    """rho^gamma from a nearby density (the sub-steps' cons2prim) equals the pow to a few rounding
    units within 2 % of it (the series' first term left out is < 1e-18), and is the pow beyond."""
    core.set_eos(2, gamma)
    rng = np.random.default_rng(3)
    rho0 = 10.0 ** rng.uniform(-12, 6, 4000)
    d = np.concatenate(
        [rng.uniform(-0.02, 0.02, 3000), [0.0, 1e-14, -1e-14], rng.uniform(0.021, 0.5, 997)]
    )
    rho = rho0 * (1 + d)
    exact = rho**gamma
    pw = core.power_near(rho, rho0)
    # the series' terms and the product with rho0^gamma round independently: <= 8 units of rounding
    assert np.abs(pw[:3003] / exact[:3003] - 1).max() < 8 * EPS
    # beyond, the pow (numpy's own differs from libm's by up to a unit; the series would be ~1e-5 off)
    assert np.abs(pw[3003:] / exact[3003:] - 1).max() < 2 * EPS
