"""Facet normals of the tents' vertical facets and the plane-wave exterior state."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fenics_rockfrac.domain import Domain

__all__ = ["Exterior", "facet_normal", "plane_wave_exterior"]

Exterior = Callable[[np.ndarray, np.ndarray], np.ndarray]


def facet_normal(X: np.ndarray, f: int) -> np.ndarray:
    """Outward unit spatial normal of vertical facet f (1: over edge v-b, 2: v-a) of tets X."""
    v = X[:, 0, :2]
    w, opp = (X[:, 2, :2], X[:, 1, :2]) if f == 1 else (X[:, 1, :2], X[:, 2, :2])
    e = w - v
    n = np.column_stack([e[:, 1], -e[:, 0]]) / np.linalg.norm(e, axis=1)[:, None]
    n[np.einsum("ij,ij->i", n, opp - v) > 0] *= -1
    return n


def plane_wave_exterior(domain: Domain) -> Exterior:
    """The scene's plane wave as exterior data: (x (2, n), t (n,)) -> (5, n)."""
    from fenics_rockfrac.dgspace import plane_wave_state
    from fenics_rockfrac.forms import MaterialFields

    m = domain.materials[0]
    mat = MaterialFields(rho=m.rho, lam=m.lam2d, mu=m.mu)

    def ext(x: np.ndarray, t: np.ndarray) -> np.ndarray:
        v, s = plane_wave_state(domain.scene, x, t, mat)
        return np.array([v[0], v[1], s[0, 0], s[1, 1], s[0, 1]])

    return ext
