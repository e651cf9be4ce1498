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
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import basix
import numpy as np

from fenics_rockfrac.asdg.dispatch import BoundaryDispatch, load_values
from fenics_rockfrac.asdg.exterior import facet_normal
from fenics_rockfrac.asdg.kernels import tabulate_reference
from fenics_rockfrac.compat import quadrature
from fenics_rockfrac.forms.boundary import BoundaryKind, boundary_kind
from fenics_rockfrac.material import impedances

if TYPE_CHECKING:
    from fenics_rockfrac.asdg.tentmesh import TentMesh

__all__ = ["BoundaryEnergy", "Ledger"]

_FACET_VERTS = {1: (0, 2, 3), 2: (0, 1, 3)}
_REF = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


@dataclass
class Ledger:
    """The energy the boundary, the sources and the crack faces put into the body.

    Attributes:
        work: Energy put in by loads (and by a static far state's traction).
        radiated: Energy through exact and absorbing boundaries.
        dissipated: Energy taken out by dissipative boundary parts, per ``boundary:<part>``.
        crack_work: The crack-face pressures' share of ``work``.
    """

    work: float = 0.0
    radiated: float = 0.0
    dissipated: dict[str, float] = field(default_factory=dict)
    crack_work: float = 0.0

    def add(self, booked: str, e: float) -> None:
        """Add ``e`` to the account ``booked`` ("work" or "radiated")."""
        if booked == "work":
            self.work += e
        elif booked == "radiated":
            self.radiated += e
        else:
            raise ValueError(f"aSDG energy: no account {booked!r} (work or radiated)")


class BoundaryEnergy:
    """The boundary energy of the tents: owns the :class:`Ledger` it books into.

    Args:
        mesh: The solver's shared state.
        dispatch: The boundary dispatch (static exterior states, parameters, exterior).
    """

    def __init__(self, mesh: TentMesh, dispatch: BoundaryDispatch) -> None:
        self.mesh, self.dispatch = mesh, dispatch
        self.ledger = Ledger()
        self._rules: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def book(self, X: np.ndarray, sol: np.ndarray, cell: np.ndarray,
                    f: int | np.ndarray, name: str, parts: np.ndarray) -> None:
        """Book the energy through boundary facets of kind ``name`` as the kind says."""
        kind = boundary_kind(name)
        if kind.energy != "dissipated":
            for booked, e in self.energy(X, sol, cell, f, kind, parts).items():
                self.ledger.add(booked, e)
            return
        for part in np.unique(parts):  # per part, as DG books it
            sel = parts == part
            fs = f if np.ndim(f) == 0 else np.asarray(f)[sel]
            for booked, e in self.energy(X[sel], sol[sel], cell[sel], fs, kind,
                                         parts[sel]).items():
                if booked == "dissipated":
                    key = f"boundary:{self.mesh.domain.parts[int(part)].name}"
                    dis = self.ledger.dissipated
                    dis[key] = dis.get(key, 0.0) - e
                else:
                    self.ledger.add(booked, e)

    def _facet_rule(self, f: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gauss points (reference triangle), weights and the tet basis at them, facet f."""
        if f not in self._rules:
            p = self.mesh.p
            xi, w = quadrature(basix.CellType.triangle, 2 * p + 2)
            V = _REF[list(_FACET_VERTS[f])]
            X = V[0] + xi[:, :1] * (V[1] - V[0]) + xi[:, 1:] * (V[2] - V[0])
            self._rules[f] = (xi, w, tabulate_reference("tetrahedron", p, X))
        return self._rules[f]

    def power(self, X: np.ndarray, sol: np.ndarray, cell: np.ndarray,
                        f: int | np.ndarray, kind: str, parts: np.ndarray | None,
                        data: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                        weight: np.ndarray | None = None) -> float:
        """The whole power's energy through facets f of kind ``kind`` (every booking)."""
        return float(sum(self.energy(X, sol, cell, f, boundary_kind(kind), parts,
                                     data, weight).values()))

    def energy(self, X: np.ndarray, sol: np.ndarray, cell: np.ndarray,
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
        mesh, dispatch = self.mesh, self.dispatch
        cs = sol.reshape(-1, mesh.nn, 5)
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
        m = mesh.material[cell]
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
            q = pts.reshape(-1, 3)
            E = dispatch.exterior()(q[:, :2].T, q[:, 2]).T.reshape(*pts.shape[:2], 5)
            g = (traction(E), np.moveaxis(E[..., :2], -1, 0))
        elif kind.exterior is not None:
            assert parts is not None
            if dispatch.has_far[parts].any():  # against the far state (v = 0, sigma_far)
                static = traction(np.broadcast_to(dispatch.far[parts][:, None, :], U.shape))
                g = (static, 0.0 * v)
        elif kind.load is not None:
            assert parts is not None
            g = np.moveaxis(load_values(mesh.domain, pts, n, parts, kind.load), -1, 0)
        params: tuple[Any, ...] = ()
        if kind.params:
            assert parts is not None
            params = tuple(dispatch.params[parts, i][:, None] for i in range(len(kind.params)))
        F = kind.flux(s, v, Z1, Z2, nv, g, params)
        scale = 2 * area if weight is None else 2 * area * weight
        return {booked: float(np.sum(power * w[None, :] * scale[:, None]))
                for booked, power in kind.powers(F, static).items()}
