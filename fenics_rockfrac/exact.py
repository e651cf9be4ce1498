"""Closed-form solutions used as initial data, boundary data and references.

Plane waves of the first-order system: with travel direction k (unit), polarisation d (d = k
for P, d perpendicular to k for S), speed c and profile g,

    v(x, t) = A d g(xi),   sigma(x, t) = -(A / c) C : sym(d (x) k) g(xi),   xi = k.(x - x0) - c t.

Written once over the op namespace: ``plane_wave`` returns NumPy arrays (component-first) or
UFL expressions depending on its inputs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fenics_rockfrac.ops import ops_for

__all__ = ["interface_coefficients", "plane_wave", "profile", "self_similar_slip_factor"]


def _frame(x: Any, t: Any, wave: str, angle_deg: float, x0: tuple[float, float], rho: Any,
           lam: Any, mu: Any) -> tuple[tuple[float, float], tuple[float, float], Any, Any]:
    """Travel direction k, polarisation d, speed c and phase xi of a plane P or S wave."""
    ops = ops_for(x, t, rho, lam, mu)
    th = math.radians(angle_deg)
    k = (math.cos(th), math.sin(th))
    d = k if wave == "P" else (-math.sin(th), math.cos(th))
    c = ops.sqrt((lam + 2 * mu) / rho) if wave == "P" else ops.sqrt(mu / rho)
    xi = k[0] * (x[0] - x0[0]) + k[1] * (x[1] - x0[1]) - c * t
    return k, d, c, xi


def profile(xi: Any, kind: str, length: float) -> Any:
    """Wave profile g: ``"sine"`` sin(2 pi xi / wavelength) or ``"gaussian"`` exp(-(xi/w)^2)."""
    ops = ops_for(xi)
    if kind == "sine":
        return ops.sin(2.0 * math.pi * xi / length)
    return ops.exp(-((xi / length) ** 2))


def plane_wave(x: Any, t: Any, *, wave: str, angle_deg: float, amplitude: float, kind: str,
               length: float, x0: tuple[float, float], rho: Any, lam: Any, mu: Any,
               ) -> tuple[Any, Any]:
    """Velocity and stress of a plane P or S wave at points x (2D) and time t.

    Args:
        x: Points: NumPy array of shape (2, ...) or a UFL SpatialCoordinate.
        t: Time (float or UFL constant).
        wave: ``"P"`` or ``"S"``.
        angle_deg: Direction of travel, degrees from the x axis.
        amplitude: Particle-velocity amplitude A (m/s).
        kind: Profile, ``"sine"`` or ``"gaussian"``.
        length: Wavelength (sine) or width (gaussian).
        x0: A point on the wave's reference front.
        rho: Density (number or UFL).
        lam: Effective 2D Lame constant.
        mu: Shear modulus.

    Returns:
        ``(v, sigma)``: for NumPy, v of shape (2, ...) and sigma of shape (2, 2, ...); for UFL,
        a vector and a 2x2 tensor expression.
    """
    ops = ops_for(x, t, rho, lam, mu)
    k, d, c, xi = _frame(x, t, wave, angle_deg, x0, rho, lam, mu)
    g = profile(xi, kind, length)
    eps = [[0.5 * (d[i] * k[j] + d[j] * k[i]) for j in range(2)] for i in range(2)]
    tr = eps[0][0] + eps[1][1]
    C_eps = [[lam * tr * (i == j) + 2 * mu * eps[i][j] for j in range(2)] for i in range(2)]
    scale = -amplitude / c * g
    if ops.name == "ufl":
        import ufl

        v = ufl.as_vector([amplitude * d[0] * g, amplitude * d[1] * g])
        sigma = ufl.as_matrix([[scale * C_eps[i][j] for j in range(2)] for i in range(2)])
        return v, sigma
    v = np.array([amplitude * d[0] * g, amplitude * d[1] * g])
    sigma = np.array([[scale * C_eps[i][j] for j in range(2)] for i in range(2)])
    return v, sigma


def interface_coefficients(Z1: float, Z2: float) -> dict[str, float]:
    """Normal-incidence reflection/transmission of a wave from impedance Z1 into Z2.

    Returns:
        Ratios to the incident amplitude of the reflected and transmitted velocity and stress.
    """
    return {
        "v_reflected": (Z1 - Z2) / (Z1 + Z2),
        "v_transmitted": 2 * Z1 / (Z1 + Z2),
        "s_reflected": (Z2 - Z1) / (Z1 + Z2),
        "s_transmitted": 2 * Z2 / (Z1 + Z2),
    }


def plane_wave_displacement(x: Any, t: Any, *, wave: str, angle_deg: float, amplitude: float,
                            kind: str, length: float, x0: tuple[float, float], rho: Any,
                            lam: Any, mu: Any) -> Any:
    """Displacement of the plane wave of :func:`plane_wave`: u = -(A/c) d G(xi), G' = g.

    (So that du/dt = A d g(xi) = v.) UFL or NumPy, like :func:`plane_wave`.
    """
    ops = ops_for(x, t, rho, lam, mu)
    k, d, c, xi = _frame(x, t, wave, angle_deg, x0, rho, lam, mu)
    if kind == "sine":
        G = -length / (2 * math.pi) * ops.cos(2 * math.pi * xi / length)
    else:
        if ops.name == "ufl":
            import ufl

            G = 0.5 * math.sqrt(math.pi) * length * ufl.erf(xi / length)
        else:
            from scipy.special import erf

            G = 0.5 * math.sqrt(math.pi) * length * erf(xi / length)
    s = -amplitude / c * G
    if ops.name == "ufl":
        import ufl

        return ufl.as_vector([s * d[0], s * d[1]])
    return np.array([s * d[0], s * d[1]])


def self_similar_slip_factor(v: float, c_p: float, c_s: float, mode: str = "II") -> float:
    """Amplitude of the self-similar crack: slip = C(v) (dtau / mu) sqrt(v^2 t^2 - x^2).

    A crack that opens at x = 0, t = 0 and expands both ways at constant speed v under a
    uniform stress drop dtau slips in an ellipse (Kostrov 1964 antiplane, mode III; Broberg
    1960 in plane, mode II). C follows from the traction at the crack's centre, which for the
    ellipse is constant in time: with the slip's Fourier-Laplace transform
    D(k, p) = pi A v^2 / (p^2 + k^2 v^2)^(3/2) (A = C dtau / mu) and the whole space's
    traction-slip relation on the plane,

        mode III:  tau(k, p) = -(mu / 2) beta D,
        mode II:   tau(k, p) = -(mu / 2) c_s^2 [(beta^2 + k^2)^2 - 4 k^2 alpha beta] D / (beta p^2),

    alpha, beta = sqrt(k^2 + p^2 / c^2) (c_p, c_s; for mode II the half space y > 0 with
    u_x = D / 2 and sigma_yy = 0 there), the traction at x = 0 is -dtau when, with k = p s,

        4 / C = v^2 int  tau-kernel(s) / (1 + v^2 s^2)^(3/2) ds   over the real line,

    the kernel being sqrt(s^2 + 1/c_s^2) (III) or c_s^2 [(b^2 + s^2)^2 - 4 s^2 a b] / b (II),
    a, b = sqrt(s^2 + 1/c_p^2), sqrt(s^2 + 1/c_s^2). Mode III gives Kostrov's 2 / E(1 - v^2/c_s^2)
    (E the complete elliptic integral of the second kind, parameter m); both tend to the static
    values, 2 (III) and 2 (1 - nu) (II), as v -> 0. The bracket of mode II is evaluated without
    cancellation as a polynomial in s^2 over its conjugate.

    Args:
        v: rupture speed (m/s), 0 < v < c_s (III) or v < c_R (II: the sub-Rayleigh solution).
        c_p: P-wave speed (m/s).
        c_s: S-wave speed (m/s).
        mode: "II" (in-plane slip) or "III" (antiplane slip).

    Returns:
        C(v), dimensionless.
    """
    from scipy.integrate import quad

    if mode not in ("II", "III"):
        raise ValueError(f"mode must be 'II' or 'III', not {mode!r}")
    if not 0 < v < c_s < c_p:
        raise ValueError(f"need 0 < v < c_s < c_p, got v={v}, c_s={c_s}, c_p={c_p}")
    q, r = 1.0 / c_s**2, 1.0 / c_p**2

    def kernel(u: float) -> float:  # u = v s: the integrand times v (scaled for quad)
        S = (u / v) ** 2
        b = math.sqrt(S + q)
        if mode == "III":
            k = b
        else:
            a = math.sqrt(S + r)
            num = 16 * S**3 * (q - r) + S**2 * (24 * q**2 - 16 * q * r) + 8 * S * q**3 + q**4
            k = c_s**2 * num / ((b * b + S) ** 2 + 4 * S * a * b) / b
        return k / (1 + u * u) ** 1.5

    integral = 2 * quad(kernel, 0, math.inf, limit=400, epsabs=0, epsrel=1e-12)[0] / v
    return 4.0 / (v * v * integral)
