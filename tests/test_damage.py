"""Damage ODE (11)-(13): the exact integrator against the closed form and a fine reference."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fenics_rockfrac.interface.damage import damage_rate, integrate_damage, target_damage

TAU, A = 2.0e-6, 5.0


def closed_form(t, D0, Dt):
    x0 = np.maximum(Dt - D0, 0.0)
    return Dt - np.log1p(np.expm1(A * x0) * np.exp(-A * t / TAU)) / A


@pytest.mark.parametrize("ratio", [0.01, 0.1, 1.0, 10.0, 100.0])
@pytest.mark.parametrize("Dt", [0.3, 1.0])
def test_constant_drive_matches_closed_form_for_any_step(ratio, Dt):
    dt = ratio * TAU
    n = 50
    D = np.array([0.0])
    for i in range(1, n + 1):
        D_new = integrate_damage(D, Dt, dt, TAU, A)
        assert D_new[0] >= D[0] and 0.0 <= D_new[0] <= 1.0
        D = D_new
        assert D[0] == pytest.approx(float(closed_form(i * dt, 0.0, Dt)), abs=1e-6)


def test_closed_form_solves_the_ode():
    sol = solve_ivp(lambda t, d: damage_rate(d, 0.8, TAU, A), (0, 5 * TAU), [0.1],
                    rtol=1e-11, atol=1e-13, dense_output=True)
    t = np.linspace(0, 5 * TAU, 11)
    np.testing.assert_allclose(sol.sol(t)[0], closed_form(t, 0.1, 0.8), atol=1e-8)
    np.testing.assert_allclose(integrate_damage(np.array([0.1]), 0.8, 5 * TAU, TAU, A),
                               sol.sol(5 * TAU), atol=1e-8)


def test_damage_never_decreases_and_stays_in_range():
    rng = np.random.default_rng(5)
    D = np.zeros(1000)
    for _ in range(30):
        Dt = rng.uniform(-0.5, 1.5, D.size).clip(0, 1)  # a target that also falls
        dt = 10 ** rng.uniform(-3, 3) * TAU
        D_new = integrate_damage(D, Dt, dt, TAU, A)
        assert np.all(D_new >= D) and np.all(D_new <= 1.0)
        D = D_new
    # huge drive and step: no overflow, D reaches its target
    assert integrate_damage(np.array([0.0]), 1.0, 1e6 * TAU, TAU, 500.0)[0] == pytest.approx(1.0)


def test_target_damage():
    s_bar, c0 = 10.0, 0.4
    np.testing.assert_allclose(target_damage([0.0, 4.0, 7.0, 10.0, 20.0], c0 * s_bar, s_bar),
                               [0.0, 0.0, 0.5, 1.0, 1.0])
    with pytest.raises(ValueError, match="tau > 0"):
        integrate_damage(np.zeros(1), 1.0, 1.0, 0.0, A)
