"""Energy through the boundary of the tents: load work, radiated and dissipated energy.

On a vertical boundary facet the spacetime area element is ds dt, so the energy the boundary
flux puts into the body is the facet integral of t* . v* (the flux's traction with the outward
normal, times its velocity), evaluated with the boundary kind's own flux
(:class:`~fenics_rockfrac.forms.boundary.BoundaryKind`), at Gauss points of the facet (degree
2p + 2), and booked as the kind says (:meth:`BoundaryKind.powers`): loads (traction,
pressure, velocity) as work, absorbing and exterior-state ('exact') boundaries as radiated
energy, except the static far traction's power t_far . v* of an absorbing part with a far
stress, which is work (as in DG-RK); free and symmetry boundaries carry no power; kinds that
book it as dissipated add to :attr:`ASDGSolver.dissipated` per part. What the front lost
beyond that is the upwind dissipation.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import basix
import numpy as np

from fenics_rockfrac.asdg.geometry import facet_normal
from fenics_rockfrac.asdg.kernels import tabulate_reference
from fenics_rockfrac.compat import quadrature
from fenics_rockfrac.forms.boundary import BoundaryKind, boundary_kind
from fenics_rockfrac.material import impedances

__all__ = ["BoundaryPower", "load_values"]

_FACET_VERTS = {1: (0, 2, 3), 2: (0, 1, 3)}
_REF = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def load_values(domain: Any, pts: np.ndarray, n: np.ndarray, parts: np.ndarray,
                kind: BoundaryKind) -> np.ndarray:
    """A kind's load (traction or velocity) at points (ne, nq, 3) of facets with normals n.

    The kind's ``load`` evaluated on the parts' time functions at the points' times, the same
    function that builds DG's UFL data.

    Returns:
        (ne, nq, 2).
    """
    assert kind.load is not None
    t = pts[:, :, 2]
    out = np.zeros((*t.shape, 2))
    for part in np.unique(parts):
        sel = parts == part
        P = domain.parts[int(part)]
        g = np.vectorize(P.g)(t[sel])  # (ns, nq)
        gp = np.vectorize(P.gp)(t[sel]) if P.gp is not None else None
        nv = np.moveaxis(np.broadcast_to(n[sel][:, None, :], (*g.shape, 2)), -1, 0)
        val = kind.load(P.spec, g, gp, nv,
                        lambda c: np.asarray(c, dtype=float).reshape(-1, 1, 1))
        out[sel] = np.moveaxis(np.broadcast_to(val, (2, *g.shape)), 0, -1)
    return out


class BoundaryPower:
    """Mixin of :class:`~fenics_rockfrac.asdg.solver.ASDGSolver`: boundary energy booking."""

    exterior: Any  # the solver's exterior state for 'exact' boundaries (set on first use)

    def _book_power(self: Any, X: np.ndarray, sol: np.ndarray, cell: np.ndarray,
                    f: int | np.ndarray, name: str, parts: np.ndarray) -> None:
        """Book the energy through boundary facets of kind ``name`` as the kind says."""
        kind = boundary_kind(name)
        if kind.energy != "dissipated":
            for booked, e in self._boundary_energy(X, sol, cell, f, kind, parts).items():
                setattr(self, booked, getattr(self, booked) + e)
            return
        for part in np.unique(parts):  # per part, as DG books it
            sel = parts == part
            fs = f if np.ndim(f) == 0 else np.asarray(f)[sel]
            for booked, e in self._boundary_energy(X[sel], sol[sel], cell[sel], fs, kind,
                                                   parts[sel]).items():
                if booked == "dissipated":
                    key = f"boundary:{self.domain.parts[int(part)].name}"
                    self.dissipated[key] = self.dissipated.get(key, 0.0) - e
                else:
                    setattr(self, booked, getattr(self, booked) + e)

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
                        weight: np.ndarray | None = None) -> float:
        """The whole power's energy through facets f of kind ``kind`` (every booking)."""
        return float(sum(self._boundary_energy(X, sol, cell, f, boundary_kind(kind), parts,
                                               data, weight).values()))

    def _boundary_energy(self: Any, X: np.ndarray, sol: np.ndarray, cell: np.ndarray,
                         f: int | np.ndarray, kind: BoundaryKind, parts: np.ndarray | None,
                         data: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                         weight: np.ndarray | None = None) -> dict[str, float]:
        """Energy into the body through facets f (kind) of tetrahedra X, by booking.

        ``f``: the vertical facet (1 or 2) of all the tetrahedra, or one per tetrahedron.
        ``data(points (ne, nq, 3), normals (ne, 2)) -> (ne, nq, 2)`` replaces the boundary
        parts' loads (crack-face pressure); ``weight`` (ne,) scales each facet's power (the
        separation weight a_S of an interface facet). A static exterior state of the parts
        (the far state v = 0, sigma_far outside absorbing facets) is the data, and its
        traction's power is booked as work.
        """
        if kind.energy == "none" or X.shape[0] == 0:
            return {}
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
        g: Any = None
        static = None
        if data is not None:
            g = np.moveaxis(data(pts, n), -1, 0)
        elif kind.plane_wave:
            if self.exterior is None:
                from fenics_rockfrac.asdg.geometry import plane_wave_exterior

                self.exterior = plane_wave_exterior(self.domain)
            q = pts.reshape(-1, 3)
            E = self.exterior(q[:, :2].T, q[:, 2]).T.reshape(*pts.shape[:2], 5)
            g = (traction(E), np.moveaxis(E[..., :2], -1, 0))
        elif kind.exterior is not None:
            assert parts is not None
            if self.has_far[parts].any():  # against the far state (v = 0, sigma_far)
                static = traction(np.broadcast_to(self.far[parts][:, None, :], U.shape))
                g = (static, 0.0 * v)
        elif kind.load is not None:
            assert parts is not None
            g = np.moveaxis(load_values(self.domain, pts, n, parts, kind), -1, 0)
        params: tuple[Any, ...] = ()
        if kind.params:
            assert parts is not None
            params = tuple(self.params[parts, i][:, None] for i in range(len(kind.params)))
        F = kind.flux(s, v, Z1, Z2, nv, g, params)
        scale = 2 * area if weight is None else 2 * area * weight
        return {booked: float(np.sum(power * w[None, :] * scale[:, None]))
                for booked, power in kind.powers(F, static).items()}
