"""Mesh modification between solves, with a conservative transfer of the DG solution.

The first primitive is moving one vertex (how a crack ray gets an element edge along it): the
topology is unchanged, the cells of the vertex's patch change shape, and the DG state on them
is replaced by its projection, in the energy inner product of each new cell, integrated exactly
over the intersections of old and new cells (convex polygons, Sutherland-Hodgman clipping,
Gauss quadrature on a fan of triangles). Cells off the patch are copied. The projection
reproduces any polynomial of degree p (so a uniform state exactly) and, weighted by rho, keeps
the momentum int rho v exactly; the energy change is reported.

Serial for now: a patch that touches ghost cells is refused.
"""

from __future__ import annotations

import math
import weakref
from typing import Any

import basix
import numpy as np

from fenics_rockfrac.compat import quadrature

__all__ = ["align_edge", "clip", "facet_nodes", "min_angles", "move_vertex", "polygon_area",
           "polygon_quadrature"]


def polygon_area(P: np.ndarray) -> float:
    """Signed area of a polygon (n, 2), counter-clockwise positive."""
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(x[:-1] @ y[1:] - y[:-1] @ x[1:] + x[-1] * y[0] - y[-1] * x[0])


def _ccw(T: np.ndarray) -> np.ndarray:
    return T if polygon_area(T) > 0 else T[::-1]


def clip(subject: np.ndarray, clipper: np.ndarray) -> np.ndarray:
    """Intersection of a convex polygon with a convex polygon (Sutherland-Hodgman)."""
    out: Any = _ccw(np.asarray(subject, dtype=float))
    C = _ccw(np.asarray(clipper, dtype=float))
    for k in range(len(C)):
        a, b = C[k], C[(k + 1) % len(C)]
        if len(out) == 0:
            break
        inp, out = out, []
        e = b - a

        def side(p: np.ndarray, a: np.ndarray = a, e: np.ndarray = e) -> float:
            return e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0])

        for i in range(len(inp)):
            p, q = inp[i], inp[(i + 1) % len(inp)]
            sp, sq = side(p), side(q)
            if sq >= 0:
                if sp < 0:
                    out.append(p + (q - p) * (sp / (sp - sq)))
                out.append(q)
            elif sp >= 0:
                out.append(p + (q - p) * (sp / (sp - sq)))
        out = np.array(out) if out else np.zeros((0, 2))
    return out


def polygon_quadrature(P: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Points and weights exact to ``degree`` on a convex polygon (fan triangulation)."""
    if len(P) < 3:
        return np.zeros((0, 2)), np.zeros(0)
    pts, wts = quadrature(basix.CellType.triangle, degree)
    X, W = [], []
    for k in range(1, len(P) - 1):
        a, b, c = P[0], P[k], P[k + 1]
        J = np.column_stack([b - a, c - a])
        det = abs(np.linalg.det(J))
        if det == 0:
            continue
        X.append(a + pts @ J.T)
        W.append(wts * det)
    if not X:
        return np.zeros((0, 2)), np.zeros(0)
    return np.concatenate(X), np.concatenate(W)


def min_angles(x: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Smallest interior angle (degrees) of each triangle."""
    P = x[cells][:, :, :2]
    out = np.full(len(cells), 180.0)
    for i in range(3):
        a, b, c = P[:, i], P[:, (i + 1) % 3], P[:, (i + 2) % 3]
        u, v = b - a, c - a
        cosang = np.sum(u * v, axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
        out = np.minimum(out, np.degrees(np.arccos(np.clip(cosang, -1, 1))))
    return out


def _basis_at(el: Any, Xref: np.ndarray) -> np.ndarray:
    return el.tabulate(0, Xref)[0, :, :, 0]


def _to_ref(T: np.ndarray, X: np.ndarray) -> np.ndarray:
    J = np.column_stack([T[1] - T[0], T[2] - T[0]])
    return np.linalg.solve(J, (X - T[0]).T).T


def move_vertex(space: Any, y: np.ndarray, vertex: int, new_xy: tuple[float, float],
                min_angle_floor: float = 10.0) -> dict[str, Any]:
    """Move geometry node ``vertex`` of the mesh to ``new_xy`` and transfer y on its patch.

    ``space`` is the :class:`~fenics_rockfrac.dgspace.DGSpace` of y. y is changed in place;
    the space's mass and the domain's cell sizes are rebuilt (the method's own kernels are
    refreshed by the caller after the whole check). Raises ValueError (nothing changed) if a
    patch cell would invert or fall below the minimum-angle floor, or if the patch touches
    ghost cells.

    Returns:
        energy before/after on the patch, momentum before/after, the patch's min angle.
    """
    msh = space.msh
    x = msh.geometry.x
    g = msh.geometry.dofmaps[0]
    nc_owned = msh.topology.index_map(2).size_local
    nc_all = nc_owned + msh.topology.index_map(2).num_ghosts
    patch = np.flatnonzero(np.any(g[:nc_all] == vertex, axis=1))
    if np.any(patch >= nc_owned) or space.comm.size > 1:
        raise ValueError("move_vertex: the patch touches ghost cells (serial only for now)")
    old = x[g[patch]][:, :, :2].copy()
    new = old.copy()
    for k, c in enumerate(patch):
        new[k][g[c] == vertex] = new_xy
    areas = np.array([polygon_area(T) for T in new])
    if np.any(areas * np.array([polygon_area(T) for T in old]) <= 0):
        raise ValueError("move_vertex: a patch cell would invert")
    xt = x.copy()
    xt[vertex, :2] = new_xy
    qmin = float(min_angles(xt, g[patch]).min())
    if qmin < min_angle_floor:
        raise ValueError(f"move_vertex: minimum angle {qmin:.2f} deg would fall below the floor "
                         f"{min_angle_floor} deg")
    p = space.degree
    el = basix.ufl.element("DG", "triangle", p).basix_element
    nb = el.dim
    dofs = space.W.dofmap.list
    from dolfinx import mesh as dmesh

    bf = dmesh.exterior_facet_indices(msh.topology)
    if bf.size and np.any(facet_nodes(msh)[bf] == vertex):
        raise ValueError("move_vertex: the vertex lies on the boundary")
    if space.domain.interfaces is not None:
        on = bool(np.any(facet_nodes(msh)[space.domain.interfaces.all_facets] == vertex))
        if on:
            raise ValueError("move_vertex: the vertex lies on an interface")
    e_before = sum(space.energies(y))
    mom_before = space.momentum(y)
    old_coef = y[dofs[patch]].copy()
    newvals = np.zeros_like(old_coef)
    for j, Tn in enumerate(new):
        M = np.zeros((nb, nb))
        rhs_v = np.zeros((nb, 2))
        rhs_s = np.zeros((nb, 3))
        for i, To in enumerate(old):
            P = clip(To, Tn)
            if len(P) < 3 or abs(polygon_area(P)) < 1e-14 * abs(areas[j]):
                continue
            X, w = polygon_quadrature(P, 2 * p)
            phin = _basis_at(el, _to_ref(Tn, X))  # (nq, nb) new basis
            phio = _basis_at(el, _to_ref(To, X))
            co = old_coef[i]
            vo = phio @ co[: 2 * nb].reshape(nb, 2)
            so = phio @ co[2 * nb:].reshape(nb, 3)
            M += phin.T @ (w[:, None] * phin)
            rhs_v += phin.T @ (w[:, None] * vo)
            rhs_s += phin.T @ (w[:, None] * so)
        # the energy inner product weights v by rho and sigma by the compliance, both constant
        # on the new cell: the weights cancel and the projection is L2, component by component
        cv = np.linalg.solve(M, rhs_v)
        cs = np.linalg.solve(M, rhs_s)
        newvals[j] = np.concatenate([cv.ravel(), cs.ravel()])
    x[vertex, :2] = new_xy
    y[dofs[patch]] = newvals
    space.refresh()
    return {"patch": patch, "energy_before": e_before, "energy_after": sum(space.energies(y)),
            "momentum_before": mom_before, "momentum_after": space.momentum(y),
            "min_angle": qmin}


_FACET_NODES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def facet_nodes(msh: Any) -> np.ndarray:
    """Geometry nodes of every local facet; vertex moves keep the topology, so cached."""
    if msh not in _FACET_NODES:
        from dolfinx import mesh as dmesh

        nf = msh.topology.index_map(1).size_local + msh.topology.index_map(1).num_ghosts
        _FACET_NODES[msh] = dmesh.entities_to_geometry(msh, 1, np.arange(nf, dtype=np.int32))
    return _FACET_NODES[msh]


def align_edge(space: Any, y: np.ndarray, node: int, theta: float,
               min_angle_floor: float = 10.0, frozen: set[int] | None = None,
               snap_deg: float = 0.0, max_length: float = math.inf) -> dict[str, Any]:
    """Make an edge from geometry node ``node`` point along direction theta (a ray).

    The neighbours are tried in order of how little they must move: the chosen one is rotated
    about ``node`` onto the ray (its distance kept) with :func:`move_vertex` (quality floor,
    conservative transfer). Nodes in ``frozen`` (e.g. on cracks) are never moved; one within
    ``snap_deg`` of the ray is taken as it is (a crack reaching another). Edges longer than
    ``max_length`` are not candidates. Returns the facet, its achieved direction and the
    move's report.
    """
    msh = space.msh
    fg = facet_nodes(msh)
    mine = np.flatnonzero(np.any(fg == node, axis=1))
    x = msh.geometry.x
    cands = []
    for f in mine:
        other = int(fg[f][fg[f] != node][0])
        d = x[other, :2] - x[node, :2]
        ang = math.atan2(d[1], d[0])
        diff = (ang - theta + math.pi) % (2 * math.pi) - math.pi
        if abs(diff) < math.pi / 2:  # only edges on the ray's side
            cands.append((abs(diff), f, other, theta))
    cands.sort()
    last: Exception | None = None
    for diff, f, other, target in cands:
        r = float(np.linalg.norm(x[other, :2] - x[node, :2]))
        if r > max_length:
            continue
        new = (x[node, 0] + r * math.cos(target), x[node, 1] + r * math.sin(target))
        if diff < 1e-12:
            return {"facet": int(f), "direction": target % (2 * math.pi), "moved": None}
        if frozen is not None and other in frozen:
            if diff <= math.radians(snap_deg):
                d = x[other, :2] - x[node, :2]
                return {"facet": int(f), "direction": math.atan2(d[1], d[0]) % (2 * math.pi),
                        "moved": None}
            continue
        try:
            info = move_vertex(space, y, other, new, min_angle_floor)
        except ValueError as e:
            last = e
            continue
        d = x[other, :2] - x[node, :2]
        return {"facet": int(f), "direction": math.atan2(d[1], d[0]) % (2 * math.pi),
                "moved": info}
    raise ValueError(f"align_edge: no neighbour of node {node} can be moved onto the ray "
                     f"({last})")
