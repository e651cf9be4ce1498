"""Macroscopic target values: bonded, slip and separation mixed by D, eta, gamma (MODEL.md §4).

    a_B = 1 - D + D eta gamma,  a_SL = D eta (1 - gamma),  a_S = D (1 - eta)          (10)
    s* = a_B s_B + a_SL s_SL + a_S s_S,  v*+- = a_B v_B + a_SL v_SL+- + a_S v_S+-      (9)

Contact or separation comes from the bonded normal traction and the normal gap; stick or slip
from the Coulomb condition (6): :func:`is_separating` and :func:`stick_indicator` are the only
places these decisions are written, and :func:`interface_modes` the only place they are
combined into the weights (10); every method (DG-RK's UFL forms and point diagnostics, aSDG's
mode iteration, the point update) calls them. All functions are plain arithmetic over the op
namespace, so they build UFL expressions and evaluate NumPy arrays alike.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from fenics_rockfrac.interface.riemann import FacetFlux, Side, bonded, separation, slip
from fenics_rockfrac.ops import ops_for

__all__ = [
    "InterfaceModes",
    "bonded_parts",
    "contact_fraction_step",
    "interface_modes",
    "is_separating",
    "mode_weights",
    "stick_indicator",
    "target_values",
]


def mode_weights(D: Any, eta: Any, gamma: Any) -> tuple[Any, Any, Any]:
    """(a_B, a_SL, a_S) of (10); they sum to 1 for any D, eta, gamma."""
    a_B = 1 - D + D * eta * gamma
    a_SL = D * eta * (1 - gamma)
    a_S = D * (1 - eta)
    return a_B, a_SL, a_S


def target_values(p: Side, m: Side, n: Any, D: Any, eta: Any, gamma: Any, k: Any,
                  S: Any) -> FacetFlux:
    """Target values (9) on an interface facet; S is the crack-face traction of separation.

    Args:
        p: The '+' side's trace (n is its outward normal).
        m: The '-' side's trace.
        n: Unit normal.
        D: Damage.
        eta: Effective contact fraction (0 where separating, see :func:`interface_modes`).
        gamma: Stick indicator (1 stick, 0 slip).
        k: Friction coefficient.
        S: Crack-face traction (with n) of the separated part.
    """
    B = bonded(p, m, n)
    SL = slip(p, m, k, n)
    SE = separation(p, m, S, n)
    a_B, a_SL, a_S = mode_weights(D, eta, gamma)
    return FacetFlux(a_B * B.s + a_SL * SL.s + a_S * SE.s,
                     a_B * B.v_plus + a_SL * SL.v_plus + a_S * SE.v_plus,
                     a_B * B.v_minus + a_SL * SL.v_minus + a_S * SE.v_minus)


def is_separating(sB_n: Any, gap: Any) -> Any:
    """1 where separation holds (bonded normal traction > 0 or positive gap), else 0."""
    ops = ops_for(sB_n, gap)
    return ops.conditional(ops.gt(ops.max(sB_n, gap), 0.0), 1.0, 0.0)


def stick_indicator(sB_n: Any, tau_B: Any, k: Any) -> Any:
    """Stick indicator gamma of (6): 0 (slip) where tau_B > k <-s_B,1>+, else 1 (stick).

    tau_B = 0 gives 1: where the slip direction is undefined the interface sticks.
    """
    ops = ops_for(sB_n, tau_B)
    return ops.conditional(ops.gt(tau_B, k * ops.max(-sB_n, 0.0)), 0.0, 1.0)


def bonded_parts(s: Any, n: Any) -> tuple[Any, Any]:
    """(s_B,1, tau_B) of a bonded traction ``s``: its normal part and tangential magnitude (5)."""
    ops = ops_for(s, n)
    s_n = ops.dot(s, n)
    s_t = s - s_n * n
    return s_n, ops.sqrt(ops.dot(s_t, s_t))


class InterfaceModes(NamedTuple):
    """The mode state at interface points: the decisions and the weights (10) they give.

    Attributes:
        separating: 1 where separating, else 0.
        gamma: 1 where sticking, 0 where slipping (6).
        eta: Effective contact fraction, eta (1 - separating).
        a_B: Bonded weight of (10).
        a_SL: Slip weight.
        a_S: Separation weight.
    """

    separating: Any
    gamma: Any
    eta: Any
    a_B: Any
    a_SL: Any
    a_S: Any


def interface_modes(sB_n: Any, tau_B: Any, opening: Any, D: Any, eta: Any,
                    k: Any) -> InterfaceModes:
    """Contact or separation, stick or slip, and the weights (10) at interface points.

    The one composition of the model's decisions (MODEL.md section 4): separation where
    s_B,1 > 0 or the opening is positive (then eta acts as 0), slip where (6) holds. Elementwise
    on NumPy arrays or UFL expressions.

    Args:
        sB_n: Bonded normal traction s_B,1.
        tau_B: Bonded tangential traction magnitude (>= 0).
        opening: Normal gap minus its round-off tolerance (> 0: open).
        D: Damage.
        eta: Contact fraction (state variable).
        k: Friction coefficient.
    """
    sep = is_separating(sB_n, opening)
    gamma = stick_indicator(sB_n, tau_B, k)
    eta_eff = eta * (1 - sep)
    return InterfaceModes(sep, gamma, eta_eff, *mode_weights(D, eta_eff, gamma))


def contact_fraction_step(eta: Any, separating: Any, dt: Any, t_contact: Any) -> Any:
    """Advance the contact fraction eta over dt (scalars or arrays, elementwise).

    Separation drops eta to 0 at once; in contact eta relaxes toward 1 as
    1 - (1 - eta) exp(-dt/t_c), the exact solution of d eta/dt = (1 - eta)/t_c (t_c = 0 closes
    at once).
    """
    tc = np.asarray(t_contact, dtype=float)
    decay = np.where(tc > 0, np.exp(-np.asarray(dt) / np.where(tc > 0, tc, 1.0)), 0.0)
    return (1 - np.asarray(separating, dtype=float)) * (1 - (1 - eta) * decay)
