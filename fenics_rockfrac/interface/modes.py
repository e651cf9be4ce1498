"""Macroscopic target values: bonded, slip and separation mixed by D, eta, gamma (MODEL.md §4).

    a_B = 1 - D + D eta gamma,  a_SL = D eta (1 - gamma),  a_S = D (1 - eta)          (10)
    s* = a_B s_B + a_SL s_SL + a_S s_S,  v*+- = a_B v_B + a_SL v_SL+- + a_S v_S+-      (9)

Contact or separation comes from the bonded normal traction and the normal gap; stick or slip
from the Coulomb condition (6). All functions are plain arithmetic over the op namespace, so
they build UFL expressions and evaluate NumPy arrays alike.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fenics_rockfrac.interface.riemann import FacetFlux, bonded, separation, slip
from fenics_rockfrac.ops import ops_for

__all__ = [
    "contact_fraction_step",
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


def target_values(s_p: Any, s_m: Any, v_p: Any, v_m: Any, Z1_p: Any, Z2_p: Any, Z1_m: Any,
                  Z2_m: Any, n: Any, D: Any, eta: Any, gamma: Any, k: Any,
                  S: Any) -> FacetFlux:
    """Target values (9) on an interface facet; S is the crack-face traction of separation."""
    B = bonded(s_p, s_m, v_p, v_m, Z1_p, Z2_p, Z1_m, Z2_m, n)
    SL = slip(s_p, s_m, v_p, v_m, Z1_p, Z2_p, Z1_m, Z2_m, k, n)
    SE = separation(s_p, s_m, v_p, v_m, Z1_p, Z2_p, Z1_m, Z2_m, S, n)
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


def contact_fraction_step(eta: Any, separating: Any, dt: Any, t_contact: Any) -> Any:
    """Advance the contact fraction eta over dt (scalars or arrays, elementwise).

    Separation drops eta to 0 at once; in contact eta relaxes toward 1 as
    1 - (1 - eta) exp(-dt/t_c), the exact solution of d eta/dt = (1 - eta)/t_c (t_c = 0 closes
    at once).
    """
    tc = np.asarray(t_contact, dtype=float)
    decay = np.where(tc > 0, np.exp(-np.asarray(dt) / np.where(tc > 0, tc, 1.0)), 0.0)
    return (1 - np.asarray(separating, dtype=float)) * (1 - (1 - eta) * decay)
