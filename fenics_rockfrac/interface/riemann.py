"""Exact elastodynamic Riemann solutions at a facet (MODEL.md section 2).

Convention: ``n`` is the outward unit normal of the '+' side; both tractions use it,
``s+ = sigma+ n`` and ``s- = sigma- n``. On an exterior facet the body is the '+' side and ``n``
is the outward normal. The characteristics along ``n`` give, per component ``i`` (normal with
impedance Z_1, tangential with Z_2),

    s* - Z+ v* = s+ - Z+ v+      (wave leaving the '+' side)
    s* + Z- v* = s- + Z- v-      (wave leaving the '-' side)

from which every mode below follows. ``*_scalar`` functions act on one component (any mix of
floats, NumPy arrays, UFL scalars or, for the tangential part in 3D, vectors). The vector
functions split traction and velocity into normal and tangential parts with ``n`` and return a
:class:`FacetFlux` ``(s, v_plus, v_minus)``: the traction the flux imposes (with ``n``) and the
velocity each side sees. NumPy vectors are component-first (see :mod:`fenics_rockfrac.ops`).
Two-sided solutions (bonded, separation, slip) take each side's trace as one :class:`Side`;
the one-sided boundary solutions take the body's trace and impedances as separate arguments.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

from fenics_rockfrac.ops import ops_for

__all__ = [
    "FacetFlux",
    "Side",
    "absorbing",
    "bonded",
    "separation",
    "slip",
    "bonded_scalar",
    "exterior_state",
    "symmetry",
    "traction",
    "traction_scalar",
    "velocity",
    "velocity_scalar",
]


class FacetFlux(NamedTuple):
    """Target values on a facet: traction ``s`` (with n) and the velocity of each side."""

    s: Any
    v_plus: Any
    v_minus: Any


@dataclass(frozen=True)
class Side:
    """The trace of one side of a facet, as the two-sided Riemann solutions take it.

    Attributes:
        s: Traction sigma n (with the facet's normal n, the '+' side's outward normal).
        v: Velocity.
        Z1: Normal impedance (:func:`~fenics_rockfrac.material.impedances`).
        Z2: Tangential impedance.
    """

    s: Any
    v: Any
    Z1: Any
    Z2: Any


# --- one component -------------------------------------------------------------------------


def bonded_scalar(s_p: Any, s_m: Any, v_p: Any, v_m: Any, Z_p: Any, Z_m: Any) -> tuple[Any, Any]:
    """Bonded / contact-stick solution of one component, MODEL.md (3a)-(3b).

    Returns:
        ``(s, v)``: the common traction and velocity.
    """
    Zs = Z_p + Z_m
    s = (Z_m * s_p + Z_p * s_m) / Zs + Z_p * Z_m * (v_m - v_p) / Zs
    v = (s_m - s_p) / Zs + (Z_p * v_p + Z_m * v_m) / Zs
    return s, v


def traction_scalar(s: Any, v: Any, Z: Any, S: Any) -> tuple[Any, Any]:
    """Prescribed traction S on the '+' side, MODEL.md (4a)-(4b): returns ``(S, v*)``."""
    return S, v + (S - s) / Z


def velocity_scalar(s: Any, v: Any, Z: Any, V: Any) -> tuple[Any, Any]:
    """Prescribed velocity V on the '+' side: returns ``(s*, V)`` from the outgoing wave."""
    return s + Z * (V - v), V


# --- vectors: normal/tangential split ------------------------------------------------------


def _split(a: Any, n: Any) -> tuple[Any, Any]:
    ops = ops_for(a, n)
    a_n = ops.dot(a, n)
    return a_n, a - a_n * n


def bonded(p: Side, m: Side, n: Any) -> FacetFlux:
    """Bonded Riemann solution across a facet between two (possibly different) materials.

    Args:
        p: The '+' side (n is its outward normal).
        m: The '-' side.
        n: Unit normal.
    """
    sp_n, sp_t = _split(p.s, n)
    sm_n, sm_t = _split(m.s, n)
    vp_n, vp_t = _split(p.v, n)
    vm_n, vm_t = _split(m.v, n)
    s_n, v_n = bonded_scalar(sp_n, sm_n, vp_n, vm_n, p.Z1, m.Z1)
    s_t, v_t = bonded_scalar(sp_t, sm_t, vp_t, vm_t, p.Z2, m.Z2)
    v = v_n * n + v_t
    return FacetFlux(s_n * n + s_t, v, v)


def traction(s: Any, v: Any, Z1: Any, Z2: Any, S: Any, n: Any) -> FacetFlux:
    """Prescribed traction vector S (free surface: S = 0; pressure p: S = -p n)."""
    s_n, s_t = _split(s, n)
    v_n, v_t = _split(v, n)
    S_n, S_t = _split(S, n)
    _, w_n = traction_scalar(s_n, v_n, Z1, S_n)
    _, w_t = traction_scalar(s_t, v_t, Z2, S_t)
    w = w_n * n + w_t
    return FacetFlux(S, w, w)


def velocity(s: Any, v: Any, Z1: Any, Z2: Any, V: Any, n: Any) -> FacetFlux:
    """Prescribed velocity vector V."""
    s_n, s_t = _split(s, n)
    v_n, v_t = _split(v, n)
    V_n, V_t = _split(V, n)
    r_n, _ = velocity_scalar(s_n, v_n, Z1, V_n)
    r_t, _ = velocity_scalar(s_t, v_t, Z2, V_t)
    return FacetFlux(r_n * n + r_t, V, V)


def symmetry(s: Any, v: Any, Z1: Any, Z2: Any, n: Any) -> FacetFlux:
    """Symmetry plane: zero normal velocity and zero tangential traction."""
    s_n, s_t = _split(s, n)
    v_n, v_t = _split(v, n)
    r_n, _ = velocity_scalar(s_n, v_n, Z1, 0.0 * v_n)
    _, w_t = traction_scalar(s_t, v_t, Z2, 0.0 * s_t)
    return FacetFlux(r_n * n, w_t, w_t)


def exterior_state(s: Any, v: Any, Z1: Any, Z2: Any, s_ext: Any, v_ext: Any, n: Any) -> FacetFlux:
    """Bonded to an exterior state of the same material (exact or far-field data)."""
    return bonded(Side(s, v, Z1, Z2), Side(s_ext, v_ext, Z1, Z2), n)


def absorbing(s: Any, v: Any, Z1: Any, Z2: Any, n: Any) -> FacetFlux:
    """First-order absorbing boundary: bonded to an exterior at rest (no incoming wave)."""
    return exterior_state(s, v, Z1, Z2, 0.0 * s, 0.0 * v, n)


# --- debonded modes (MODEL.md (4), (7)) -----------------------------------------------------


def separation(p: Side, m: Side, S: Any, n: Any) -> FacetFlux:
    """Separation: both crack faces carry the traction S (with n), MODEL.md (4a)-(4b).

    Each side keeps its outgoing characteristic: v+* = v+ + (S - s+)/Z+, v-* = v- - (S - s-)/Z-.
    """
    S_n, S_t = _split(S, n)
    out = []
    for side, sign in ((p, 1.0), (m, -1.0)):
        s_n, s_t = _split(side.s, n)
        v_n, v_t = _split(side.v, n)
        w_n = v_n + sign * (S_n - s_n) / side.Z1
        w_t = v_t + sign * (S_t - s_t) / side.Z2
        out.append(w_n * n + w_t)
    return FacetFlux(S, out[0], out[1])


def slip(p: Side, m: Side, k: Any, n: Any) -> FacetFlux:
    """Contact-slip with Coulomb friction k, MODEL.md (7).

    Normal traction and velocity as bonded; tangential traction of magnitude k <-s_B,1>+ along
    the bonded tangential traction e_tau; tangential velocities from each side's characteristic
    with that traction, as in (4b). Where tau_B = 0 the direction is undefined and the interface
    sticks (the bonded solution is returned there).
    """
    ops = ops_for(p.s, m.s, p.v, m.v, n)
    B = bonded(p, m, n)
    sB_n, sB_t = _split(B.s, n)
    vB_n, _ = _split(B.v_plus, n)
    tau_B = ops.sqrt(ops.dot(sB_t, sB_t))
    moving = ops.conditional(ops.gt(tau_B, 0.0), 1.0, 0.0)
    e_tau = sB_t / ops.max(tau_B, 1e-300)
    S_t = k * ops.max(-sB_n, 0.0) * e_tau
    out = []
    for side, sign in ((p, 1.0), (m, -1.0)):
        _, s_t = _split(side.s, n)
        _, v_t = _split(side.v, n)
        out.append(vB_n * n + v_t + sign * (S_t - s_t) / side.Z2)
    S = sB_n * n + S_t
    return FacetFlux(moving * S + (1 - moving) * B.s,
                     moving * out[0] + (1 - moving) * B.v_plus,
                     moving * out[1] + (1 - moving) * B.v_minus)
