"""The standard FEniCS elastodynamics baseline: continuous Galerkin displacement forms.

    M a + C v + K u = F:  m(a, w) = rho a.w,  k(u, w) = sigma(u):eps(w),
                          c(v, w) = absorbing dashpot Z1 (v.n)(w.n) + Z2 (v_t . w_t) on ds,
                          F = tractions, pressures and body forces.

The time scheme (Newmark / generalised-alpha) is in :mod:`fenics_rockfrac.methods.cg_newmark`.
"""

from __future__ import annotations

from typing import Any

import ufl

__all__ = ["dashpot_form", "mass_form", "strain", "stress", "stiffness_form"]


def strain(u: Any) -> Any:
    """Small strain sym(grad u)."""
    return ufl.sym(ufl.grad(u))


def stress(u: Any, lam: Any, mu: Any) -> Any:
    """Isotropic stress lam tr(eps) I + 2 mu eps."""
    eps = strain(u)
    return lam * ufl.tr(eps) * ufl.Identity(len(u)) + 2 * mu * eps


def mass_form(a: Any, w: Any, rho: Any, dx: Any) -> Any:
    """m(a, w) = int rho a . w."""
    return rho * ufl.inner(a, w) * dx


def stiffness_form(u: Any, w: Any, lam: Any, mu: Any, dx: Any) -> Any:
    """k(u, w) = int sigma(u) : eps(w)."""
    return ufl.inner(stress(u, lam, mu), strain(w)) * dx


def dashpot_form(v: Any, w: Any, Z1: Any, Z2: Any, n: Any, ds: Any) -> Any:
    """First-order absorbing boundary: traction -Z1 (v.n) n - Z2 v_t."""
    vn = ufl.dot(v, n)
    wn = ufl.dot(w, n)
    return (Z1 * vn * wn + Z2 * ufl.inner(v - vn * n, w - wn * n)) * ds
