"""Self-gravity (gravity/softening.f90, gravity/selfgravity.f90): the kernel softening against
closed forms and quadrature, the tree against direct summation, the force as the exact gradient
of the potential energy (grad-h terms), and the conservation of momentum."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from grsph import core
from grsph.variants import KERNELS


@pytest.fixture(autouse=True)
def flat_space_3d():
    with core.saved_settings():
        core.set_metric("minkowski")
        core.set_boundaries(np.zeros(3, bool), np.full(3, -1e3), np.full(3, 1e3))
        yield


def _cubic_closed_forms(q):
    """Price & Monaghan 2007 (appendix A) for the cubic spline: force M(q)/q^2 and potential."""
    force = np.where(
        q < 1,
        4 / 3 * q - 6 / 5 * q**3 + q**4 / 2,
        np.where(q < 2, 8 / 3 * q - 3 * q**2 + 6 / 5 * q**3 - q**4 / 6 - 1 / (15 * q**2), 1 / q**2),
    )
    potential = np.where(
        q < 1,
        2 / 3 * q**2 - 3 / 10 * q**4 + q**5 / 10 - 7 / 5,
        np.where(
            q < 2, 4 / 3 * q**2 - q**3 + 3 / 10 * q**4 - q**5 / 30 - 8 / 5 + 1 / (15 * q), -1 / q
        ),
    )
    return force, potential


def test_cubic_softening_matches_the_closed_forms():
    """The tabulated softening of the cubic kernel equals PM07's closed forms to 1e-13 (the tables
    are exact quadratures with Hermite interpolation; round-off only)."""
    core.set_kernel("cubic", 3)
    q = np.linspace(1e-3, 3.0, 1201)
    fsoft, psoft, _ = core.softening(q)
    force, potential = _cubic_closed_forms(q)
    np.testing.assert_allclose(fsoft, force, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(psoft, potential, rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("name", list(KERNELS))
def test_softening_of_every_kernel_is_its_enclosed_mass(name):
    """For each kernel, M(q) q^2 (from fsoft) equals 4 pi C int_0^q f q'^2 dq' by adaptive
    quadrature to 1e-10, I(q) likewise; gravity is Newtonian beyond the support radius R, and
    the potential -(M/q + I) is continuous there (-1/R)."""
    core.set_kernel(name, 3)
    _, _, radkern, cnorm, _ = core.kernel_values(np.zeros(1))

    def f(q):
        return core.kernel_values(np.array([q]))[0][0]

    q = np.linspace(0.05, radkern - 0.05, 23)
    fsoft, _, dpdh = core.softening(q)
    mass = np.array(
        [quad(lambda s: 4 * np.pi * cnorm * f(s) * s * s, 0, qi, epsabs=1e-13)[0] for qi in q]
    )
    inner = np.array(
        [quad(lambda s: 4 * np.pi * cnorm * f(s) * s, qi, radkern, epsabs=1e-13)[0] for qi in q]
    )
    np.testing.assert_allclose(fsoft * q * q, mass, atol=1e-10)
    np.testing.assert_allclose(dpdh, inner, atol=1e-10)
    outside = np.array([radkern, 1.3 * radkern, 10.0])
    fo, po, io = core.softening(outside)
    np.testing.assert_allclose(fo, 1 / outside**2, rtol=1e-14)
    np.testing.assert_allclose(po, -1 / outside, rtol=1e-14)
    assert np.all(io == 0)
    _, p_in, _ = core.softening(np.array([radkern * (1 - 1e-9)]))
    assert p_in[0] == pytest.approx(-1 / radkern, rel=1e-8)


def _uniform_sphere(n, rng):
    x = rng.normal(size=(n, 3))
    x /= np.linalg.norm(x, axis=1)[:, None]
    return np.ascontiguousarray(x * rng.random(n)[:, None] ** (1 / 3))


def _plummer(n, rng):
    """A Plummer sphere (scale radius 0.1, cut at 20 scale radii): a strongly clustered set."""
    u = rng.uniform(1e-3, 0.998, n)
    r = 0.1 / np.sqrt(u ** (-2 / 3) - 1)
    x = rng.normal(size=(n, 3))
    return np.ascontiguousarray(x / np.linalg.norm(x, axis=1)[:, None] * r[:, None])


def _polytrope(n, rng):
    """An n = 1.5 polytrope (M = R = 1): a lattice stretched onto the Lane-Emden profile."""
    from grsph.analytic.polytrope import lane_emden
    from grsph.spheres import stretched_shell

    return np.ascontiguousarray(stretched_shell(0.0, 1.0, lane_emden(1.5).density, n))


SETS = {"uniform": _uniform_sphere, "plummer": _plummer, "polytrope": _polytrope}


def _with_density(x, hfact=1.2, kernel="cubic"):
    core.set_kernel(kernel, 3)
    core.set_density_params(hfact, 1e-12)
    n = len(x)
    pmass = 1.0 / n
    h = np.full(n, 0.1)
    rhostar, omega = np.zeros(n), np.zeros(n)
    core.density(x, pmass, h, rhostar, omega)
    return pmass, h, rhostar, omega


#: (set, tree_accuracy) -> bounds on the (median, 99th percentile) relative force error against
#: direct summation, 2000 particles, about twice the measured values: uniform sphere 0.3 round-off
#: (every pair in the near field), 0.5 (1.0e-4, 7.4e-4), 0.7 (6.8e-4, 5.1e-3); Plummer sphere 0.3
#: (1.8e-15, 2.0e-5), 0.5 (1.8e-5, 1.3e-4), 0.7 (1.0e-4, 4.9e-4); n = 1.5 polytrope 0.3 and 0.5
#: (round-off, 8.8e-5), 0.7 (1.3e-4, 4.4e-4), with the far field's Taylor series about each leaf
#: (selfgravity.f90). PHANTOM's own test allows 1e-2 per particle at 0.5.
FORCE_BOUNDS = {
    ("uniform", 0.3): (1e-4, 1e-3),
    ("uniform", 0.5): (2e-4, 1.5e-3),
    ("uniform", 0.7): (1.3e-3, 1e-2),
    ("plummer", 0.3): (1e-4, 1e-3),
    ("plummer", 0.5): (5e-5, 3e-4),
    ("plummer", 0.7): (2e-4, 1e-3),
    ("polytrope", 0.3): (1e-4, 1e-3),
    ("polytrope", 0.5): (1e-4, 2e-4),
    ("polytrope", 0.7): (3e-4, 1e-3),
}


@pytest.mark.parametrize(("kind", "theta"), list(FORCE_BOUNDS))
def test_tree_force_against_direct_summation(kind, theta):
    """Tree forces of 2000 particles (uniform, Plummer, n = 1.5 polytrope) against direct summation at
    tree_accuracy 0.3, 0.5, 0.7: median and 99th-percentile relative errors within FORCE_BOUNDS,
    the potential to 1e-2 of the force bound, and the total force and torque (the rate of change of
    momentum and angular momentum) below 1e-4 of sum m|g| and sum m|x||g| (measured at most 5.1e-5
    and 3.7e-5, uniform at 0.7; 8e-6 at 0.5; the tree's forces are not pairwise symmetric)."""
    rng = np.random.default_rng(7)
    x = SETS[kind](2000, rng)
    pmass, h, rhostar, omega = _with_density(x)
    phi_d, g_d = core.gravity(x, h, pmass, rhostar, omega, direct=True)
    core.set_gravity(tree_accuracy=theta)
    phi_t, g_t = core.gravity(x, h, pmass, rhostar, omega)
    err = np.linalg.norm(g_t - g_d, axis=1) / np.linalg.norm(g_d, axis=1)
    median, p99 = np.median(err), np.percentile(err, 99)
    bound_median, bound_p99 = FORCE_BOUNDS[kind, theta]
    assert median < bound_median and p99 < bound_p99, (median, p99)
    assert np.max(np.abs(phi_t / phi_d - 1)) < bound_p99
    momentum = np.linalg.norm(g_t.sum(axis=0)) / np.abs(g_t).sum()
    assert momentum < 1e-4
    torque = np.linalg.norm(np.cross(x, g_t).sum(axis=0))
    assert torque < 1e-4 * np.sum(np.linalg.norm(x, axis=1) * np.linalg.norm(g_t, axis=1))


def test_tree_accuracy_zero_is_direct_summation():
    """tree_accuracy = 0 opens every node: the tree gives the direct sum to the round-off of its
    single-precision Newtonian pairs, 6e-8 a pair, in blocks of up to 64 added into double
    precision: |dg|/|g| < 1e-6 per particle (terms of either sign; measured 3.3e-7) and phi to 3e-7
    (terms of one sign; measured 3.8e-8, and 1.1e-7 in the debug build, which adds a block's terms
    one by one instead of in four SIMD lanes)."""
    x = _plummer(1500, np.random.default_rng(2))
    pmass, h, rhostar, omega = _with_density(x)
    phi_d, g_d = core.gravity(x, h, pmass, rhostar, omega, direct=True)
    core.set_gravity(tree_accuracy=0.0)
    phi_t, g_t = core.gravity(x, h, pmass, rhostar, omega)
    err = np.linalg.norm(g_t - g_d, axis=1) / np.linalg.norm(g_d, axis=1)
    assert err.max() < 1e-6, err.max()
    np.testing.assert_allclose(phi_t, phi_d, rtol=3e-7)


@pytest.mark.parametrize("kernel", ["cubic", "wendlandc4"])
def test_force_is_the_gradient_of_the_potential_energy(kernel):
    """With h following the density, m g_a = -dE_pot/dx_a (E_pot = sum m phi / 2) to 1e-6: the
    grad-h terms of PM07 are right (without them the error is about 1e-2; centred differences of
    step 1e-5 with h converged to 1e-12 resolve 1e-8)."""
    rng = np.random.default_rng(3)
    x = np.ascontiguousarray(rng.normal(size=(300, 3)) * 0.5)
    hfact = KERNELS[kernel].hfact

    def energy_and_force(pos):
        pmass, h, rhostar, omega = _with_density(pos, hfact, kernel)
        phi, g = core.gravity(pos, h, pmass, rhostar, omega, direct=True)
        return 0.5 * pmass * phi.sum(), g, pmass

    _, g, pmass = energy_and_force(x)
    for k in (0, 11, 123):
        numeric = np.zeros(3)
        for d in range(3):
            plus, minus = x.copy(), x.copy()
            plus[k, d] += 1e-5
            minus[k, d] -= 1e-5
            numeric[d] = -(energy_and_force(plus)[0] - energy_and_force(minus)[0]) / 2e-5 / pmass
        assert np.linalg.norm(g[k] - numeric) < 1e-6 * np.linalg.norm(numeric)


def test_direct_summation_conserves_momentum_and_angular_momentum():
    """The pair forces are antisymmetric: sum m g and sum m x x g vanish to round-off (1e-13)."""
    x = _uniform_sphere(800, np.random.default_rng(5))
    pmass, h, rhostar, omega = _with_density(x)
    _, g = core.gravity(x, h, pmass, rhostar, omega, direct=True)
    scale = np.abs(g).sum()
    assert np.linalg.norm(g.sum(axis=0)) < 1e-13 * scale
    assert np.linalg.norm(np.cross(x, g).sum(axis=0)) < 1e-13 * scale


def test_uniform_sphere_potential_energy():
    """A uniform sphere of 2e4 particles (M = R = 1): E_pot within 1 % of -3/5 G M^2/R (softening
    and the noise of random positions make it a little less bound: measured -0.5996)."""
    x = _uniform_sphere(20000, np.random.default_rng(1))
    pmass, h, rhostar, omega = _with_density(x)
    core.set_gravity(tree_accuracy=0.5)
    phi, _ = core.gravity(x, h, pmass, rhostar, omega)
    assert 0.5 * pmass * phi.sum() == pytest.approx(-0.6, rel=1e-2)


def test_stretched_polytrope_before_relaxation():
    """A lattice of 2000 stretched onto the n = 1.5 Lane-Emden profile (M = R = 1): SPH density
    within 2.5 % RMS of rho_c of the profile (measured 1.2 %; relaxation is to take it below 1 %),
    and E_pot within 1.5 % of -(6/7) G M^2/R (measured -0.8502: the softening of 2000 particles
    makes it less bound)."""
    from grsph.analytic.polytrope import lane_emden

    le = lane_emden(1.5)
    x = _polytrope(2000, None)
    pmass, h, rhostar, omega = _with_density(x)
    rho_lane_emden = le.density(np.linalg.norm(x, axis=1))
    assert np.sqrt(np.mean((rhostar - rho_lane_emden) ** 2)) < 0.025 * le.density(0.0)
    phi, _ = core.gravity(x, h, pmass, rhostar, omega, direct=True)
    assert 0.5 * pmass * phi.sum() == pytest.approx(-6 / 7, rel=1.5e-2)


def test_step_forces_add_the_tree_gravity():
    """In the SPH step the grad-h terms of the gravity are summed in the pressure-force pass (the same pairs): on a
    polytrope at rest, dp/dt with self-gravity minus dp/dt without equals the tree's acceleration (grad-h terms
    included) to 1e-12 of |g|, and the potential in the fluid record is the tree's."""
    from grsph.particles import Particles

    x = _polytrope(2000, None)
    pmass, h, _, _ = _with_density(x)
    n = len(x)
    core.set_eos(2, 5.0 / 3.0)
    p = Particles(x, np.zeros((n, 3)), np.zeros((n, 3)), h, np.ones(n, dtype=np.int8))
    p.massoftype[0] = pmass
    p.add_fluid()
    p.fluid["en"][:] = 0.4
    p.fluid["w"][:] = 1.0
    forces = {}
    for selfgravity in (False, True):
        core.set_gravity(selfgravity, 0.5)
        core.derivs_hydro(p, pmass, "entropy")
        forces[selfgravity] = p.fluid["fxyz"].copy()
    phi, g = core.gravity(p.xyz, p.h, pmass, p.fluid["rhostar"], p.fluid["omega"])
    scale = np.linalg.norm(g, axis=1).max()
    assert np.abs(forces[True] - forces[False] - g).max() < 1e-12 * scale
    np.testing.assert_allclose(p.fluid["phi"], phi, rtol=1e-13)
