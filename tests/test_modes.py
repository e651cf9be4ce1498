"""Riemann modes of the interface model and their mixing (MODEL.md §2-§4), in NumPy."""

import numpy as np
import pytest

from fenics_rockfrac.interface import riemann as R
from fenics_rockfrac.interface.modes import (
    contact_fraction_step,
    is_separating,
    mode_weights,
    stick_indicator,
    target_values,
)

rng = np.random.default_rng(11)
N = 40


def _random_state():
    th = rng.uniform(0, 2 * np.pi, N)
    n = np.array([np.cos(th), np.sin(th)])
    s_p, s_m, v_p, v_m = rng.normal(size=(4, 2, N))
    Z = rng.uniform(0.5, 4.0, size=(4, N))
    return s_p, s_m, v_p, v_m, Z, n


def _dot(a, b):
    return np.sum(a * b, axis=0)


def test_separation_traction_and_characteristics():
    s_p, s_m, v_p, v_m, (Z1p, Z2p, Z1m, Z2m), n = _random_state()
    S = rng.normal(size=(2, N))
    F = R.separation(R.Side(s_p, v_p, Z1p, Z2p), R.Side(s_m, v_m, Z1m, Z2m), S, n)
    np.testing.assert_allclose(F.s, S)
    t = np.array([-n[1], n[0]])
    # each side keeps its outgoing characteristic with the traction S
    for e, Zp, Zm in ((n, Z1p, Z1m), (t, Z2p, Z2m)):
        np.testing.assert_allclose(_dot(S, e) - Zp * _dot(F.v_plus, e),
                                   _dot(s_p, e) - Zp * _dot(v_p, e), atol=1e-12)
        np.testing.assert_allclose(_dot(S, e) + Zm * _dot(F.v_minus, e),
                                   _dot(s_m, e) + Zm * _dot(v_m, e), atol=1e-12)


def test_pulled_apart_bars_separate_freely():
    # equal bars at rest pulled apart at v0 each: free faces keep their velocity, zero traction
    n = np.array([[1.0], [0.0]])
    v0, Z = 2.0, 3.0
    zero = np.zeros((2, 1))
    F = R.separation(R.Side(zero, -v0 * n, Z, Z), R.Side(zero, v0 * n, Z, Z), zero, n)
    np.testing.assert_allclose(F.v_plus, -v0 * n)
    np.testing.assert_allclose(F.v_minus, v0 * n)
    # a bar under tension s0 with a free face: face velocity jumps by s0/Z toward the pull
    s0 = 1.5
    F = R.separation(R.Side(s0 * n, 0 * n, Z, Z), R.Side(s0 * n, 0 * n, Z, Z), 0 * n, n)
    assert F.v_plus[0, 0] == pytest.approx(-s0 / Z)  # '+' face pulled back (along -n)
    assert F.v_minus[0, 0] == pytest.approx(s0 / Z)


def test_impact_of_different_bars_closed_form():
    # bar '+' (Z1) at +v0 along n hits bar '-' (Z2) at rest: 1D contact/bonded solution
    n = np.array([[1.0], [0.0]])
    Z1, Z2, v0 = 3.0, 1.0, 1.0
    F = R.bonded(R.Side(0 * n, v0 * n, Z1, 0.5 * Z1), R.Side(0 * n, 0 * n, Z2, 0.5 * Z2), n)
    v_star = Z1 * v0 / (Z1 + Z2)
    assert F.v_plus[0, 0] == pytest.approx(v_star)
    assert F.s[0, 0] == pytest.approx(-Z1 * Z2 * v0 / (Z1 + Z2))  # compressive


def test_slip_mode():
    s_p, s_m, v_p, v_m, (Z1p, Z2p, Z1m, Z2m), n = _random_state()
    k = 0.4
    P, M = R.Side(s_p, v_p, Z1p, Z2p), R.Side(s_m, v_m, Z1m, Z2m)
    B = R.bonded(P, M, n)
    F = R.slip(P, M, k, n)
    t = np.array([-n[1], n[0]])
    # normal traction and normal velocity as bonded, and continuous
    np.testing.assert_allclose(_dot(F.s, n), _dot(B.s, n), atol=1e-12)
    np.testing.assert_allclose(_dot(F.v_plus, n), _dot(F.v_minus, n), atol=1e-12)
    np.testing.assert_allclose(_dot(F.v_plus, n), _dot(B.v_plus, n), atol=1e-12)
    # tangential traction: magnitude k <-s_B1>+, along the bonded tangential traction
    sBt = _dot(B.s, t)
    np.testing.assert_allclose(_dot(F.s, t), k * np.maximum(-_dot(B.s, n), 0) * np.sign(sBt),
                               atol=1e-12)
    # tangential velocities from each side's characteristic with that traction
    np.testing.assert_allclose(_dot(F.s, t) - Z2p * _dot(F.v_plus, t),
                               _dot(s_p, t) - Z2p * _dot(v_p, t), atol=1e-12)
    np.testing.assert_allclose(_dot(F.s, t) + Z2m * _dot(F.v_minus, t),
                               _dot(s_m, t) + Z2m * _dot(v_m, t), atol=1e-12)
    # where (6) says slip, friction dissipates: the power into the two bodies, s.(v+ - v-),
    # is <= 0, i.e. the friction traction opposes the relative slip velocity
    slipping = stick_indicator(_dot(B.s, n), np.abs(sBt), k) == 0.0
    assert slipping.sum() > 5
    power = _dot(F.s, F.v_plus - F.v_minus)
    assert np.all(power[slipping] <= 1e-12)


def test_slip_with_zero_tangential_traction_sticks():
    n = np.array([[0.0], [1.0]])
    s = np.array([[0.0], [-2.0]])  # pure normal compression, no shear: direction undefined
    v = np.zeros((2, 1))
    P = R.Side(s, v, 2.0, 1.0)
    F = R.slip(P, P, 0.3, n)
    B = R.bonded(P, P, n)
    np.testing.assert_allclose(F.s, B.s)
    np.testing.assert_allclose(F.v_plus, B.v_plus)
    assert stick_indicator(np.array([-2.0]), np.array([0.0]), 0.3)[0] == 1.0


def test_weights_sum_to_one_and_undamaged_targets_are_bonded():
    D, eta = rng.uniform(0, 1, size=(2, 100))
    gamma = rng.integers(0, 2, 100).astype(float)
    np.testing.assert_allclose(sum(mode_weights(D, eta, gamma)), 1.0, atol=1e-15)
    s_p, s_m, v_p, v_m, (Z1p, Z2p, Z1m, Z2m), n = _random_state()
    P, M = R.Side(s_p, v_p, Z1p, Z2p), R.Side(s_m, v_m, Z1m, Z2m)
    B = R.bonded(P, M, n)
    zero = np.zeros(N)
    T = target_values(P, M, n, zero, rng.uniform(0, 1, N),
                      rng.integers(0, 2, N).astype(float), 0.3, rng.normal(size=(2, N)))
    for a, b in ((T.s, B.s), (T.v_plus, B.v_plus), (T.v_minus, B.v_minus)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-14 * np.abs(b).max())
    one = np.ones(N)
    T = target_values(P, M, n, one, zero, one, 0.3, 0 * n)
    np.testing.assert_allclose(T.s, 0.0, atol=1e-15)  # fully damaged, separated: free faces


def test_contact_state_and_eta():
    assert is_separating(np.array([0.1]), np.array([-1.0]))[0] == 1.0  # tensile bonded traction
    assert is_separating(np.array([-0.1]), np.array([1e-6]))[0] == 1.0  # open gap
    assert is_separating(np.array([-0.1]), np.array([-1e-9]))[0] == 0.0
    eta = np.array([0.0, 0.5, 1.0])
    np.testing.assert_allclose(contact_fraction_step(eta, np.ones(3), 1.0, 2.0), 0.0)
    e1 = contact_fraction_step(eta, np.zeros(3), 1.0, 2.0)
    e2 = contact_fraction_step(contact_fraction_step(eta, np.zeros(3), 0.5, 2.0), np.zeros(3),
                               0.5, 2.0)
    np.testing.assert_allclose(e1, e2)  # exact relaxation: independent of the step
    np.testing.assert_allclose(e1, 1 - (1 - eta) * np.exp(-0.5))
    np.testing.assert_allclose(contact_fraction_step(eta, np.zeros(3), 1.0, 0.0), 1.0)
