"""Closed forms for line sources in an unbounded plane-strain medium (the 2D Green's function).

An impulsive line force F delta(x) delta(t) in a medium at rest (density rho, Lame constants
lam, mu of the plane problem, speeds alpha = sqrt((lam + 2 mu)/rho), beta = sqrt(mu/rho))
displaces it by G F, with (gamma = x / r, s_c = sqrt(t^2 - r^2/c^2) H(t - r/c))

    2 pi rho G_ij = delta_ij H_b/(beta^2 s_b)
                    + gamma_i gamma_j (H_a/(alpha^2 s_a) - H_b/(beta^2 s_b))
                    + (2 gamma_i gamma_j - delta_ij) (s_a - s_b) / r^2.

It follows from rho G = I g_beta + grad grad (Phi_alpha - Phi_beta), where
g_c = H(t - r/c) / (2 pi c^2 s_c) is the Green's function of the scalar wave equation and
Phi_c = (t acosh(ct/r) - s_c) H(t - r/c) / (2 pi) its twice time-integrated c^2 multiple (the
Fourier symbol k k^T/k^2 of the P part). An isotropic moment M0 delta(x) ... (the explosive,
body force -M0 grad delta) is irrotational: u = grad phi with
phi_tt - alpha^2 lap phi = -(M0/rho) delta(x) g(t).

A source with time function g (g and g' vanishing at t = 0, the medium starting at rest) moves
the medium with velocity v = G * g' (convolution in time). The fronts' singularities
1/sqrt(t'^2 - a^2) (a = r/c) are integrable; the substitution t' = a cosh u removes them:

    int_a^t h(t') / sqrt(t'^2 - a^2) dt' = int_0^U h(a cosh u) du,        U = acosh(t/a),
    int_a^t h(t') sqrt(t'^2 - a^2) dt'   = int_0^U h(a cosh u) a^2 sinh^2 u du,

smooth integrands that Gauss-Legendre integrates spectrally. A Gaussian source
(exp(-|y|^2/R^2)/(pi R^2), as :mod:`fenics_rockfrac.sources` spreads it) is the point
solution averaged over the Gaussian: a tensor Gauss-Hermite rule in y
(:func:`gaussian_average`), accurate where the point is a few R from the source.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["gaussian_average", "line_explosion_velocity", "line_force_velocity"]

Rate = Callable[[np.ndarray], np.ndarray]  # a vectorised derivative of the time function


def _front_rule(a: float, t: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes u (nt, n) and weights of int_0^U du, U = acosh(t/a) (0 before the front)."""
    x, w = np.polynomial.legendre.leggauss(n)
    U = np.arccosh(np.maximum(t / a, 1.0))
    u = 0.5 * U[:, None] * (x[None, :] + 1.0)
    return u, 0.5 * U[:, None] * w[None, :], U


def line_force_velocity(x: np.ndarray, t: np.ndarray, *, force: tuple[float, float],
                        rho: float, lam: float, mu: float, rate: Rate,
                        n: int = 200) -> np.ndarray:
    """Velocity (2, nt) at x (from the source) of the line force F g(t) at the origin.

    Args:
        x: The point, relative to the source (not the source itself).
        t: Times (nt,).
        force: F (force per unit length).
        rho: Density.
        lam: The plane problem's first Lame constant.
        mu: The shear modulus.
        rate: g' (vectorised).
        n: Gauss-Legendre points per front integral.
    """
    r = math.hypot(x[0], x[1])
    gam = np.array(x, dtype=float) / r
    F = np.asarray(force, dtype=float)
    t = np.asarray(t, dtype=float)
    I1, I2 = {}, {}
    for name, c in (("a", math.sqrt((lam + 2 * mu) / rho)), ("b", math.sqrt(mu / rho))):
        a = r / c
        u, w, _ = _front_rule(a, t, n)
        h = rate(t[:, None] - a * np.cosh(u))  # g'(t - t') at t' = a cosh u
        I1[name] = np.sum(w * h, axis=1) / c ** 2
        I2[name] = np.sum(w * h * (a * np.sinh(u)) ** 2, axis=1)
    gF = float(gam @ F)
    out = (F[:, None] * I1["b"][None, :] + gam[:, None] * gF * (I1["a"] - I1["b"])[None, :]
           + (2 * gam[:, None] * gF - F[:, None]) * ((I2["a"] - I2["b"]) / r ** 2)[None, :])
    return out / (2 * math.pi * rho)


def line_explosion_velocity(x: np.ndarray, t: np.ndarray, *, moment: float, rho: float,
                            lam: float, mu: float, rate2: Rate, n: int = 200) -> np.ndarray:
    """Velocity (2, nt) at x (from the source) of the isotropic line moment M0 g(t).

    v = -(M0/rho) grad (g_alpha * g') = M0 gamma / (2 pi rho alpha^3) int_0^U g''(t - a cosh u)
    cosh u du (a = r/alpha; the boundary term g'(0) dU/dr vanishes with g').

    Args:
        x: The point, relative to the source.
        t: Times (nt,).
        moment: M0.
        rho: Density.
        lam: The plane problem's first Lame constant.
        mu: The shear modulus.
        rate2: g'' (vectorised).
        n: Gauss-Legendre points of the front integral.
    """
    r = math.hypot(x[0], x[1])
    gam = np.array(x, dtype=float) / r
    t = np.asarray(t, dtype=float)
    alpha = math.sqrt((lam + 2 * mu) / rho)
    a = r / alpha
    u, w, _ = _front_rule(a, t, n)
    radial = np.sum(w * rate2(t[:, None] - a * np.cosh(u)) * np.cosh(u), axis=1)
    return moment * gam[:, None] * radial[None, :] / (2 * math.pi * rho * alpha ** 3)


def gaussian_average(point: Callable[[np.ndarray], np.ndarray], x: np.ndarray, radius: float,
                     n: int = 10) -> np.ndarray:
    """Int G_R(y) point(x - y) dy, G_R = exp(-|y|^2/R^2)/(pi R^2): tensor Gauss-Hermite in y.

    Args:
        point: The point source's field at a position relative to the source.
        x: The position relative to the Gaussian's centre.
        radius: R.
        n: Gauss-Hermite points per direction.
    """
    xi, w = np.polynomial.hermite.hermgauss(n)
    out = None
    for i in range(n):
        for j in range(n):
            val = w[i] * w[j] * point(np.asarray(x) - radius * np.array([xi[i], xi[j]]))
            out = val if out is None else out + val
    assert out is not None
    return out / math.pi
