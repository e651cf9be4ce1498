"""Stochastic strengths (MODEL.md §7, eq. 22): Weibull with a size effect.

    P(s_bar) = 1 - exp(-(A/A0) ((s_bar - s_min)/s0)^m),   s_bar >= s_min
    mean     = s_min + s0 (A0/A)^(1/m) Gamma(1 + 1/m)

Draws come from a counter-based hash of (seed, stream, id), not from a per-process stream, so
a field keyed by global ids is the same for any number of ranks and any partition.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["uniform_hash", "weibull_cdf", "weibull_mean", "weibull_quantile", "weibull_sample"]

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLD = np.uint64(0x9E3779B97F4A7C15)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        z = x + _GOLD
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
        return z ^ (z >> np.uint64(31))


def uniform_hash(seed: int, ids: np.ndarray, stream: int = 0) -> np.ndarray:
    """Uniform numbers in (0, 1), one per id, a pure function of (seed, stream, id)."""
    ids = np.asarray(ids, dtype=np.uint64)
    key = _splitmix64(np.array([seed], dtype=np.uint64) ^ (np.uint64(stream) << np.uint64(40)))
    z = _splitmix64(ids ^ key[0])
    return ((z >> np.uint64(11)).astype(np.float64) + 0.5) / float(1 << 53)


def weibull_cdf(s: Any, A: Any, m: float, s0: float, s_min: float, A0: float) -> Any:
    """P(s_bar <= s) of (22)."""
    x = np.maximum((np.asarray(s, dtype=float) - s_min) / s0, 0.0)
    return 1.0 - np.exp(-(np.asarray(A, dtype=float) / A0) * x**m)


def weibull_quantile(p: Any, A: Any, m: float, s0: float, s_min: float, A0: float) -> Any:
    """The strength with P(s_bar) = p."""
    p = np.asarray(p, dtype=float)
    return s_min + s0 * ((A0 / np.asarray(A, dtype=float)) * -np.log1p(-p)) ** (1.0 / m)


def weibull_mean(A: Any, m: float, s0: float, s_min: float, A0: float) -> Any:
    """Mean strength s_min + s0 (A0/A)^(1/m) Gamma(1 + 1/m)."""
    return s_min + s0 * (A0 / np.asarray(A, dtype=float)) ** (1.0 / m) * math.gamma(1 + 1 / m)


def weibull_sample(u: Any, A: Any, m: float, s0: float, s_min: float, A0: float) -> Any:
    """Strengths from uniforms u in (0, 1) by inversion."""
    return weibull_quantile(u, A, m, s0, s_min, A0)
