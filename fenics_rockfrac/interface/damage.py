"""Interfacial damage evolution, MODEL.md (11)-(13).

    D_dot = (1/tau) [1 - exp(-a <D_t - D>+)]   (D < 1),   D_t = clip((s_eff - s_lo)/(s_bar - s_lo))

With D_t held over a step, x = D_t - D > 0 obeys dx/dt = -(1/tau)(1 - exp(-a x)), whose exact
solution is exp(a x(t)) = 1 + (exp(a x0) - 1) exp(-a t / tau). :func:`integrate_damage` uses it
(in an overflow-free form): D rises toward D_t and never passes it, so D is non-decreasing and
stays in [0, 1] for every step size, and the result is exact for a constant drive.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["damage_rate", "integrate_damage", "target_damage"]


def target_damage(s_eff: Any, s_lo: Any, s_bar: Any) -> Any:
    """D_t of (13): 0 below s_lo, linear to 1 at s_bar, 1 above."""
    x = (np.asarray(s_eff, dtype=float) - s_lo) / (np.asarray(s_bar, dtype=float) - s_lo)
    return np.clip(x, 0.0, 1.0)


def damage_rate(D: Any, D_t: Any, tau: float, a: float) -> Any:
    """Right-hand side of (11)."""
    D = np.asarray(D, dtype=float)
    x = np.maximum(np.asarray(D_t, dtype=float) - D, 0.0)
    return np.where(D < 1.0, (1.0 - np.exp(-a * x)) / tau, 0.0)


def integrate_damage(D: Any, D_t: Any, dt: float, tau: float, a: float) -> np.ndarray:
    """D after dt under a constant target D_t, exactly (see the module docstring).

    Args:
        D: Current damage (array), in [0, 1].
        D_t: Target damage (array or scalar), in [0, 1].
        dt: Step (>= 0; a scalar, or an array shaped like D: one span per point).
        tau: Relaxation time (> 0): the largest damage rate is 1/tau.
        a: Rate shape (> 0).
    """
    if tau <= 0 or a <= 0 or np.any(np.asarray(dt) < 0):
        raise ValueError(f"damage: need tau > 0, a > 0, dt >= 0 (got {tau}, {a}, {dt})")
    D = np.asarray(D, dtype=float)
    x0 = np.maximum(np.asarray(D_t, dtype=float) - D, 0.0)
    ax0 = a * x0
    r = a * dt / tau
    u = ax0 - r
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # unused branches
        # u > 0: a x = u + log1p(exp(-u) - exp(-a x0)); u <= 0: a x = log1p(exp(u) - exp(-r))
        big = u + np.log1p(np.exp(-np.abs(u)) - np.exp(-ax0))
        small = np.log1p(np.exp(np.minimum(u, 0.0)) - np.exp(-r))
    ax = np.where(u > 0, big, small)
    x = np.where(x0 > 0, np.clip(ax / a, 0.0, x0), 0.0)
    D_new = np.where(x0 > 0, np.asarray(D_t, dtype=float) - x, D)
    return np.clip(np.maximum(D_new, D), 0.0, 1.0)
