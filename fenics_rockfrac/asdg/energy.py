"""Energy through the boundary of the tents: load work and radiated energy.

On a vertical boundary facet the spacetime area element is ds dt, so the energy the boundary
flux puts into the body is the facet integral of t* . v* (the flux's traction with the outward
normal, times its velocity), evaluated with the same functions of
:mod:`fenics_rockfrac.interface.riemann` as the flux itself, at Gauss points of the facet
(degree 2p + 2). As in the other methods, loads (traction, pressure, velocity) count as work
and absorbing and exterior-state ('exact') boundaries as radiated energy, except the static
far traction's power t_far . v* of an absorbing part with a far stress, which is work (as in
DG-RK); free and symmetry boundaries carry no power. What the front lost beyond that is the
upwind dissipation.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import basix
import numpy as np

from fenics_rockfrac.asdg.geometry import facet_normal
from fenics_rockfrac.asdg.kernels import tabulate_reference
from fenics_rockfrac.compat import quadrature
from fenics_rockfrac.interface import riemann
from fenics_rockfrac.material import impedances

__all__ = ["BoundaryPower", "load_values"]

_FACET_VERTS = {1: (0, 2, 3), 2: (0, 1, 3)}
_REF = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def load_values(domain: Any, pts: np.ndarray, n: np.ndarray, parts: np.ndarray,
                kind: str) -> np.ndarray:
    """Prescribed traction (traction, pressure) or velocity at points (ne, nq, 3) of facets.

    Returns:
        (ne, nq, 2).
    """
    t = pts[:, :, 2]
    out = np.zeros((*t.shape, 2))
    for part in np.unique(parts):
        sel = parts == part
        P = domain.parts[int(part)]
        b = P.spec
        g = np.vectorize(P.g)(t[sel])[..., None]  # (ns, nq, 1)
        if kind == "pressure":
            val = -g * float(b.pressure) * n[sel][:, None, :]
        else:
            val = g * np.array(b.value)
            if kind == "traction" and P.gp is not None:
                gp = np.vectorize(P.gp)(t[sel])[..., None]
                val = val - gp * float(b.pressure) * n[sel][:, None, :]
        out[sel] = val
    return out


class BoundaryPower:
    """Mixin of :class:`~fenics_rockfrac.asdg.solver.ASDGSolver`: work and radiated energy."""

    exterior: Any  # the solver's exterior state for 'exact' boundaries (set on first use)

    def _book_power(self: Any, X: np.ndarray, sol: np.ndarray, cell: np.ndarray,
                    f: int | np.ndarray, kind: str, parts: np.ndarray) -> None:
        """Book the energy through boundary facets of ``kind``: work or radiated.

        Loads are work; absorbing and exact boundaries radiate, except that the static far
        traction of an absorbing part with a far stress does work (t_far . v*), as in DG-RK.
        """
        far = self.far[parts] if kind == "absorbing" and self.has_far[parts].any() else None
        e = self._boundary_power(X, sol, cell, f, kind, parts, far=far)
        if kind not in ("absorbing", "exact"):
            self.work += e
            return
        if far is not None:
            w = self._boundary_power(X, sol, cell, f, kind, parts, far=far, static=True)
            self.work += w
            e -= w
        self.radiated += e

    def _facet_rule(self: Any, f: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gauss points (reference triangle), weights and the tet basis at them, facet f."""
        key = ("rule", f)
        if key not in self._cache:
            xi, w = quadrature(basix.CellType.triangle, 2 * self.p + 2)
            V = _REF[list(_FACET_VERTS[f])]
            X = V[0] + xi[:, :1] * (V[1] - V[0]) + xi[:, 1:] * (V[2] - V[0])
            self._cache[key] = (xi, w, tabulate_reference("tetrahedron", self.p, X))
        return self._cache[key]

    def _boundary_power(self: Any, X: np.ndarray, sol: np.ndarray, cell: np.ndarray,
                        f: int | np.ndarray, kind: str, parts: np.ndarray | None,
                        data: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                        weight: np.ndarray | None = None, far: np.ndarray | None = None,
                        static: bool = False) -> float:
        """Energy into the body through facets f (kind) of tetrahedra X with states sol.

        ``f``: the vertical facet (1 or 2) of all the tetrahedra, or one per tetrahedron.
        ``data(points (ne, nq, 3), normals (ne, 2)) -> (ne, nq, 2)`` replaces the boundary
        parts' loads (crack-face pressure); ``weight`` (ne,) scales each facet's power (the
        separation weight a_S of an interface facet); ``far`` (ne, 5): the far state outside
        absorbing facets (v = 0, sigma_far), and with ``static`` the power of the far traction
        alone (its work) instead of the whole flux's.
        """
        if kind in ("free", "symmetry") or X.shape[0] == 0:
            return 0.0
        xi, w, _ = self._facet_rule(1)  # one triangle rule; the facet maps it
        cs = sol.reshape(-1, self.nn, 5)
        if np.ndim(f) == 0:
            Y = X[:, list(_FACET_VERTS[int(f)]), :]  # (ne, 3, 3) facet vertices
            U = np.einsum("qa,eac->eqc", self._facet_rule(int(f))[2], cs)  # (ne, nq, 5)
            n = facet_normal(X, int(f))
        else:  # per tetrahedron: both facets' values, each tetrahedron taking its own
            one = (np.asarray(f) == 1)[:, None]
            verts = np.where(one, list(_FACET_VERTS[1]), list(_FACET_VERTS[2]))
            Y = X[np.arange(X.shape[0])[:, None], verts]
            U = np.where(one[:, :, None], np.einsum("qa,eac->eqc", self._facet_rule(1)[2], cs),
                         np.einsum("qa,eac->eqc", self._facet_rule(2)[2], cs))
            n = np.where(one, facet_normal(X, 1), facet_normal(X, 2))
        e1, e2 = Y[:, 1] - Y[:, 0], Y[:, 2] - Y[:, 0]
        area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
        pts = Y[:, :1] + xi[None, :, :1] * e1[:, None] + xi[None, :, 1:] * e2[:, None]
        nv = np.broadcast_to(n.T[:, :, None], (2, n.shape[0], xi.shape[0]))
        m = self.material[cell]
        Z1, Z2 = impedances(*m.T[:, :, None])

        def traction(V: np.ndarray) -> np.ndarray:
            return np.array([V[..., 2] * nv[0] + V[..., 4] * nv[1],
                             V[..., 4] * nv[0] + V[..., 3] * nv[1]])

        s, v = traction(U), np.moveaxis(U[..., :2], -1, 0)
        if kind == "absorbing" and far is not None:  # against the far state (v = 0, sigma_far)
            sf = traction(np.broadcast_to(far[:, None, :], U.shape))
            F = riemann.exterior_state(s, v, Z1, Z2, sf, 0.0 * v, nv)
            if static:  # the far traction's share: its work
                F = riemann.FacetFlux(sf, F.v_plus, F.v_minus)
        elif kind == "absorbing":
            F = riemann.absorbing(s, v, Z1, Z2, nv)
        elif kind == "exact":
            if self.exterior is None:
                from fenics_rockfrac.asdg.geometry import plane_wave_exterior

                self.exterior = plane_wave_exterior(self.domain)
            q = pts.reshape(-1, 3)
            E = self.exterior(q[:, :2].T, q[:, 2]).T.reshape(*pts.shape[:2], 5)
            F = riemann.exterior_state(s, v, Z1, Z2, traction(E), np.moveaxis(E[..., :2], -1, 0),
                                       nv)
        else:
            if data is not None:
                vals = data(pts, n)
            else:
                assert parts is not None
                vals = load_values(self.domain, pts, n, parts, kind)
            g = np.moveaxis(vals, -1, 0)
            if kind == "velocity":
                F = riemann.velocity(s, v, Z1, Z2, g, nv)
            else:
                F = riemann.traction(s, v, Z1, Z2, g, nv)
        power = F.s[0] * F.v_plus[0] + F.s[1] * F.v_plus[1]  # (ne, nq)
        scale = 2 * area if weight is None else 2 * area * weight
        return float(np.sum(power * w[None, :] * scale[:, None]))
