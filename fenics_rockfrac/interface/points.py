"""The one update of an interface point between flux solves: contact fraction eta, damage D.

Every method that carries interface points (DG-RK at the facet Gauss points after each step,
aSDG at the edge Gauss points after each tent) advances them with :func:`advance_points`,
explicitly staggered after the flux solve that produced the bonded traction (s_B,1, tau_B):

1. separation where s_B,1 > 0 or the gap is open (gap > tolerance), MODEL.md section 4:
   eta drops to 0; in contact eta relaxes toward 1 over t_contact
   (:func:`~fenics_rockfrac.interface.modes.contact_fraction_step`);
2. D follows (11)-(13) under the target D_t(s_eff) of the point's law, integrated exactly over
   the span (:func:`~fenics_rockfrac.interface.damage.integrate_damage`): D never decreases and
   stays in [0, 1] for any span.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fenics_rockfrac.interface.damage import integrate_damage, target_damage
from fenics_rockfrac.interface.modes import contact_fraction_step, is_separating

__all__ = ["DamageLaw", "advance_points", "damage_targets"]


@dataclass(frozen=True)
class DamageLaw:
    """The damage law of a group of points (one effective stress with its parameters).

    Attributes:
        f: ``s_eff(s1, tau, **params)``.
        params: Its parameters (:func:`~fenics_rockfrac.interface.strength.model_parameters`).
        tau: Relaxation time (s).
        a: Rate shape.
    """

    f: Callable[..., Any]
    params: dict[str, float] = field(default_factory=dict)
    tau: float = 1e-6
    a: float = 10.0

    def key(self) -> tuple[Any, ...]:
        """Points with equal keys share one law (advanced in one vectorised call)."""
        return (self.f, tuple(sorted(self.params.items())), self.tau, self.a)


def advance_points(D: np.ndarray, eta: np.ndarray, s1: np.ndarray, tb: np.ndarray,
                   gap: np.ndarray, dt: Any, *, gap_tol: float, t_contact: Any, s_bar: Any,
                   c0: Any, laws: list[tuple[np.ndarray, DamageLaw]]) -> tuple[np.ndarray,
                                                                               np.ndarray]:
    """(D, eta) after a span dt at points with bonded tractions (s1, tau_B) and gaps.

    Arrays share their first axis (the points, or rows of points); ``dt``, ``t_contact``,
    ``s_bar`` and ``c0`` broadcast against them. ``laws`` pairs a boolean mask over the first
    axis with the law of those points; points in no mask (e.g. D = 1 from the start) keep D.
    """
    sep = is_separating(np.asarray(s1, dtype=float), np.asarray(gap, dtype=float) - gap_tol)
    eta_new = contact_fraction_step(eta, sep, dt, t_contact)
    D_new = np.array(D, dtype=float, copy=True)
    dt_a = np.broadcast_to(np.asarray(dt, dtype=float), D_new.shape)
    Dt = damage_targets(s1, tb, s_bar=s_bar, c0=c0, laws=laws)
    for m, law in laws:
        D_new[m] = integrate_damage(D_new[m], Dt[m], dt_a[m], law.tau, law.a)
    return D_new, eta_new


def damage_targets(s1: np.ndarray, tb: np.ndarray, *, s_bar: Any, c0: Any,
                   laws: list[tuple[np.ndarray, DamageLaw]]) -> np.ndarray:
    """The target D_t (13) of every point under its law's s_eff (0 at points in no law)."""
    s1 = np.asarray(s1, dtype=float)
    sb, c0_a = (np.broadcast_to(np.asarray(v, dtype=float), s1.shape) for v in (s_bar, c0))
    out = np.zeros(s1.shape)
    for m, law in laws:
        s_eff = np.asarray(law.f(s1[m], tb[m], **law.params), dtype=float)
        out[m] = target_damage(s_eff, c0_a[m] * sb[m], sb[m])
    return out
