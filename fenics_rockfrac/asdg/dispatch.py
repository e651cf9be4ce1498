"""The one boundary dispatch of the tent solver, shared by its NumPy and compiled paths.

Read off each boundary part's :class:`~fenics_rockfrac.forms.boundary.BoundaryKind`: the
self form of the kind's trace part, with the kind's parameters in the constants' neighbour
entries (:meth:`BoundaryDispatch.self_constants`), and the data part of its flux
(:meth:`BoundaryDispatch.data`: the scene's plane wave, a static exterior state or a load).
The energy booking (:mod:`~fenics_rockfrac.asdg.energy`) reads the same tables.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from fenics_rockfrac.asdg.exterior import Exterior, facet_normal, plane_wave_exterior
from fenics_rockfrac.forms.boundary import MAX_PARAMS, BoundaryKind, Load, boundary_kind

if TYPE_CHECKING:
    from fenics_rockfrac.asdg.tentmesh import TentMesh
    from fenics_rockfrac.domain import Domain

__all__ = ["BoundaryDispatch", "DataValues", "load_values"]

# values(points (n, nq, 3), normals (n, 2)) -> (n, nq, 2): data at a data form's nodes
DataValues = Callable[[np.ndarray, np.ndarray], np.ndarray]


class BoundaryDispatch:
    """Per boundary part: its kind, its static exterior state and its parameters.

    Args:
        mesh: The solver's shared state.
        exterior: Exterior state for 'exact' boundaries (None: the scene's plane wave, built
            on first use).

    Attributes:
        kinds: The kind of each boundary part.
        far: (parts, 5) the static exterior state of each part (zero: none).
        has_far: (parts,) whether a part has a nonzero static exterior state.
        params: (parts, MAX_PARAMS) each part's kind parameters.
    """

    def __init__(self, mesh: TentMesh, exterior: Exterior | None = None) -> None:
        domain = mesh.domain
        self.mesh = mesh
        self.kinds = [boundary_kind(part.kind) for part in domain.parts]
        self._exterior = exterior
        # the static exterior state (the in-situ state v = 0, sigma_far outside an absorbing
        # part; zero: at rest) of each boundary part, whether it has one, and its parameters
        ext = [(kd.exterior(prt.spec) if kd.exterior is not None else None)
               for prt, kd in zip(domain.parts, self.kinds, strict=True)]
        self.far = np.array([e if e is not None else [0.0] * 5 for e in ext]).reshape(-1, 5)
        self.has_far = np.any(self.far != 0.0, axis=1)
        self.params = np.zeros((len(self.kinds), MAX_PARAMS))
        for i, (prt, kd) in enumerate(zip(domain.parts, self.kinds, strict=True)):
            vals = kd.param_values(prt.spec)
            self.params[i, : len(vals)] = vals

    def exterior(self) -> Exterior:
        """The exterior state of 'exact' boundaries (the scene's plane wave unless given)."""
        if self._exterior is None:
            self._exterior = plane_wave_exterior(self.mesh.domain)
        return self._exterior

    def self_constants(self, const: np.ndarray, kind: BoundaryKind,
                       parts: np.ndarray) -> np.ndarray:
        """The constants of a kind's self form: its parameters in the neighbour entries."""
        n = len(boundary_kind(kind.self_kind).params)
        if n == 0:
            return const
        out = const.copy()
        out[:, 3: 3 + n] = self.params[parts, :n]
        return out

    def data(self, X: np.ndarray, const: np.ndarray, f: int, kind: BoundaryKind,
             parts: np.ndarray) -> np.ndarray | None:
        """The data part of a boundary kind's flux on facets f of X (None: no data).

        The scene's plane wave, a static exterior state (the far stress outside an absorbing
        part; None where no part has one) or a load (a traction or velocity from the parts'
        time functions, the kind's ``load``); both the NumPy and the compiled paths call it.
        """
        if kind.data is None:
            return None
        fa = np.full(X.shape[0], f)
        if kind.plane_wave:
            return self.data_term(X, const, fa)
        if kind.exterior is not None:
            if not self.has_far[parts].any():
                return None
            return self.data_term(X, const, fa, self.far[parts])
        load = kind.load
        assert load is not None  # a kind with data is a plane wave, an exterior or a load
        return self.data_load(X, const, f, kind.data_form,
                              lambda pts, n: load_values(self.mesh.domain, pts, n, parts, load))

    def data_term(self, X: np.ndarray, const: np.ndarray, facet: np.ndarray,
                  g: np.ndarray | None = None) -> np.ndarray:
        """Data[exact] g: the exterior state's part of the flux at 'exact' boundary facets.

        ``g`` (n, 5): a constant exterior state per facet instead of the scene's plane wave.
        """
        mesh = self.mesh
        D = mesh.kern.tabulate("vertical:data", X, const, facet)
        nq = mesh.X_data.shape[0]
        if g is not None:
            data = np.broadcast_to(g[:, None, :], (X.shape[0], nq, 5)).reshape(X.shape[0], -1)
            return (D @ data[:, :, None])[:, :, 0]
        exterior = self.exterior()
        J = np.transpose(X[:, 1:] - X[:, :1], (0, 2, 1))
        phys = X[:, :1, :] + np.einsum("nij,aj->nai", J, mesh.X_data)  # (n, nq, 3)
        pts = phys.reshape(-1, 3)
        ext = exterior(pts[:, :2].T, pts[:, 2])  # (5, n nq)
        ext = ext.T.reshape(X.shape[0], -1)
        return (D @ ext[:, :, None])[:, :, 0]

    def data_load(self, X: np.ndarray, const: np.ndarray, f: int, form: str,
                  values: DataValues) -> np.ndarray:
        """A data form (``vertical:*-data``) on facets f of X applied to given data.

        ``values(points (n, nq, 3), normals (n, 2)) -> (n, nq, 2)`` at the data nodes.
        """
        mesh = self.mesh
        n = facet_normal(X, f)
        J = np.transpose(X[:, 1:] - X[:, :1], (0, 2, 1))
        phys = X[:, :1, :] + np.einsum("nij,aj->nai", J, mesh.X_data)  # (n, nq, 3)
        data = np.zeros((X.shape[0], mesh.X_data.shape[0], 5))
        data[:, :, :2] = values(phys, n)
        D = mesh.kern.tabulate(form, X, const, np.full(X.shape[0], f))
        return (D @ data.reshape(X.shape[0], -1)[:, :, None])[:, :, 0]


def load_values(domain: Domain, pts: np.ndarray, n: np.ndarray, parts: np.ndarray,
                load: Load) -> np.ndarray:
    """A kind's load (traction or velocity) at points (ne, nq, 3) of facets with normals n.

    The kind's ``load`` (:attr:`BoundaryKind.load`, of a kind that has one) evaluated on the
    parts' time functions at the points' times, the same function that builds DG's UFL data.

    Returns:
        (ne, nq, 2).
    """
    t = pts[:, :, 2]
    out = np.zeros((*t.shape, 2))
    for part in np.unique(parts):
        sel = parts == part
        P = domain.parts[int(part)]
        if P.g is None:  # a part of a kind with a load reads its time function
            raise RuntimeError(f"aSDG: boundary part {P.name!r} has a load but no time function")
        g = np.vectorize(P.g)(t[sel])  # (ns, nq)
        gp = np.vectorize(P.gp)(t[sel]) if P.gp is not None else None
        nv = np.moveaxis(np.broadcast_to(n[sel][:, None, :], (*g.shape, 2)), -1, 0)
        val = load(P.spec, g, gp, nv,
                        lambda c: np.asarray(c, dtype=float).reshape(-1, 1, 1))
        out[sel] = np.moveaxis(np.broadcast_to(val, (2, *g.shape)), 0, -1)
    return out
