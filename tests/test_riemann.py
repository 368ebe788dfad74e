"""The exact Riemann solvers of grsph.analytic.riemann against published intermediate states."""

from __future__ import annotations

import numpy as np
import pytest

from grsph.analytic.riemann import State, solve_newtonian, solve_sr, wave_speeds

# an independent exact solver (r3d2), 12 digits (docs/theory.md, reference values)
MM = {
    "mm1": (
        State(10.0, 0.0, 40.0 / 3.0),
        State(1.0, 0.0, 1e-6),
        dict(
            pstar=1.447945155994,
            vstar=0.714020700933,
            rl=2.639295549546,
            rr=5.070775964248,
            shock=0.828398034191,
            head=-0.716114874039,
            tail=0.167236293932,
        ),
    ),
    "mm2": (
        State(1.0, 0.0, 1000.0),
        State(1.0, 0.0, 0.01),
        dict(
            pstar=18.597078678567,
            vstar=0.960409611244,
            rl=0.091551789392,
            rr=10.415581582731,
            shock=0.986804253649,
            head=-0.816333330585,
            tail=0.668125119704,
        ),
    ),
}


@pytest.mark.parametrize("name", list(MM))
def test_marti_mueller_intermediate_states(name):
    """p*, v*, both star densities and all wave speeds of MM problems 1 and 2 to 1e-11 (the reference's digits)."""
    left, right, ref = MM[name]
    sol = solve_sr(left, right, 5.0 / 3.0)
    w = wave_speeds(sol)
    got = dict(
        pstar=sol.pstar,
        vstar=sol.vstar,
        rl=sol.rho_left_star,
        rr=sol.rho_right_star,
        shock=w["right_head"],
        head=w["left_head"],
        tail=w["left_tail"],
    )
    for key, value in ref.items():
        assert got[key] == pytest.approx(value, rel=1e-11), key


def test_sr_sod_and_sampling():
    """Relativistic Sod (p* = 0.3089100, V_s = 0.8185914) and the sampled profile's plateaus and fan."""
    sol = solve_sr(State(1.0, 0.0, 1.0), State(0.125, 0.0, 0.1), 5.0 / 3.0)
    assert sol.pstar == pytest.approx(0.3089100, abs=1e-7)
    assert wave_speeds(sol)["right_head"] == pytest.approx(0.8185914, abs=1e-7)
    w = wave_speeds(sol)
    t = 0.4
    x = (
        np.array(
            [
                w["left_head"] - 0.01,
                0.5 * (w["left_tail"] + w["contact"]),
                0.5 * (w["contact"] + w["right_head"]),
                w["right_head"] + 0.01,
            ]
        )
        * t
    )
    prof = sol.sample(x, t)
    np.testing.assert_allclose(
        prof["rho"], [1.0, sol.rho_left_star, sol.rho_right_star, 0.125], rtol=1e-12
    )
    np.testing.assert_allclose(prof["p"][1:3], sol.pstar, rtol=1e-12)
    # inside the fan the state is continuous and isentropic: p/rho^gamma = p_L/rho_L^gamma
    xi = np.linspace(w["left_head"], w["left_tail"], 7)[1:-1]
    fan = sol.sample(xi * t, t)
    np.testing.assert_allclose(fan["p"] / fan["rho"] ** (5 / 3), 1.0, rtol=1e-10)
    assert np.all(np.diff(fan["rho"]) < 0)


def test_newtonian_sod():
    """Toro's solver: standard Sod (gamma = 1.4) p* = 0.30313, u* = 0.92745 (Toro 2009, Table 4.2)."""
    sol = solve_newtonian(State(1.0, 0.0, 1.0), State(0.125, 0.0, 0.1), 1.4)
    assert sol.pstar == pytest.approx(0.30313, abs=1e-5)
    assert sol.vstar == pytest.approx(0.92745, abs=1e-5)


def test_sr_tends_to_newtonian_for_slow_cold_gas():
    """With p/rho ~ 1e-6 (c_s ~ 1e-3) the SR and Newtonian solutions agree to O(c_s^2)."""
    eps = 1e-6
    left, right = State(1.0, 0.0, eps), State(0.125, 0.0, 0.1 * eps)
    sr, nw = solve_sr(left, right, 1.4), solve_newtonian(left, right, 1.4)
    assert sr.pstar == pytest.approx(nw.pstar, rel=1e-5)
    assert sr.vstar == pytest.approx(nw.vstar, rel=1e-5)
