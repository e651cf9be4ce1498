"""Scalar time functions g(t) that scale boundary loads and sources.

Each is a small callable built from a scene table ``{kind = ..., ...}``; see ``from_spec``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["TimeFunction", "constant", "from_spec", "ramp", "ricker", "ricker_rate", "smooth_ramp",
           "tabulated"]

TimeFunction = Callable[[float], float]


def constant() -> TimeFunction:
    """g(t) = 1."""
    return lambda t: 1.0


def ramp(t_ramp: float) -> TimeFunction:
    """Ramp-and-hold: g rises linearly from 0 at t = 0 to 1 at t_ramp, then stays 1."""
    if t_ramp <= 0:
        return lambda t: 1.0 if t >= 0 else 0.0
    return lambda t: min(max(t / t_ramp, 0.0), 1.0)


def smooth_ramp(t_ramp: float, t0: float = 0.0) -> TimeFunction:
    """C1 ramp: 0 before t0, (1 - cos(pi (t - t0) / t_ramp)) / 2 up to t0 + t_ramp, then 1.

    Its rate has no jumps, so a slow smooth ramp loads a body quasi-statically (a linear ramp
    rings with an amplitude proportional to its rate).
    """
    if t_ramp <= 0:
        return lambda t: 1.0 if t >= t0 else 0.0

    def g(t: float) -> float:
        s = min(max((t - t0) / t_ramp, 0.0), 1.0)
        return 0.5 * (1.0 - math.cos(math.pi * s))

    return g


def ricker(f0: float, t0: float) -> TimeFunction:
    """Ricker wavelet of peak frequency f0 centred at t0 (peak value 1 at t0)."""

    def g(t: float) -> float:
        a = (math.pi * f0 * (t - t0)) ** 2
        return (1.0 - 2.0 * a) * math.exp(-a)

    return g


def ricker_rate(f0: float, t0: float, order: int) -> Callable[[np.ndarray], np.ndarray]:
    """The first (order 1) or second (order 2) derivative of :func:`ricker`, vectorised.

    With a = (pi f0 (t - t0))^2 and b = 2 pi^2 f0^2: g' = b (t - t0) (2a - 3) e^-a,
    g'' = b (-4a^2 + 12a - 3) e^-a (the closed forms of sources need the rates).
    """
    b = 2.0 * (math.pi * f0) ** 2
    if order not in (1, 2):
        raise ValueError(f"order = {order}: use 1 or 2")

    def rate(t: np.ndarray) -> np.ndarray:
        s = np.asarray(t, dtype=float) - t0
        a = (math.pi * f0 * s) ** 2
        if order == 1:
            return b * s * (2.0 * a - 3.0) * np.exp(-a)
        return b * (-4.0 * a * a + 12.0 * a - 3.0) * np.exp(-a)

    return rate


def tabulated(times: list[float], values: list[float]) -> TimeFunction:
    """Piecewise-linear interpolation of (times, values), held constant outside."""
    tt = np.asarray(times, dtype=float)
    vv = np.asarray(values, dtype=float)
    return lambda t: float(np.interp(t, tt, vv))


def from_spec(spec: Any) -> TimeFunction:
    """Build a time function from a validated scene table (a TimeFunction)."""
    kind = spec.kind
    if kind == "constant":
        return constant()
    if kind == "ramp":
        return ramp(float(spec.t_ramp))
    if kind == "ricker":
        return ricker(float(spec.f0), float(spec.t0))
    if kind == "smooth":
        return smooth_ramp(float(spec.t_ramp), float(spec.t0))
    if kind == "table":
        return tabulated(list(spec.t), list(spec.value))
    raise ValueError(f"time.kind = {kind!r}; allowed: constant, ramp, smooth, ricker, table")
