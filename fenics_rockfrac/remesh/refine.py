"""Conforming local refinement by longest-edge bisection, vectorised, and size fields.

One round: the marked cells get their longest edge marked; any cell with a marked edge gets
its longest edge marked too, until that closes (the longest-edge propagation of Rivara); then
every cell with marked edges is bisected on its longest edge and its halves on the other marked
edges (2, 3 or 4 children). A marked edge is split in both of its cells, so the mesh stays
conforming; constrained edges may be split, their halves inherit the tag. Each child lies inside
its one parent, so the transfer onto it is exact. Longest-edge bisection keeps every angle
above half the smallest angle of the initial mesh (Rosenberg-Stenger for bisection, Rivara for
this 4-T partition; the tests check it); :func:`refine_to` repeats rounds until every cell is
below the size field, which is what grades the mesh (a Lipschitz field: neighbours then differ
by at most one bisection level, a diameter ratio of 2 in the tests).

Everything is array work: the geometry is computed for the marked cells and their closure
front only (the size field sees the whole mesh once, then only the children), the whole mesh
only in cheap boolean passes; the Python loop runs only over the split crack edges.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fenics_rockfrac.remesh.mesh import CRACK, Change, TriMesh, _grow, triangle_diameters

__all__ = ["refine_near", "refine_to", "segment_size", "tip_size"]

Size = Callable[[np.ndarray], np.ndarray]

# children of a cell (c, a, b) with longest edge (a, b), in symbols 0..5 = c, a, b, m, m1, m2
# (m on ab, m1 on bc, m2 on ca); per child also which parent edge (0: ab, 1: bc, 2: ca, -1:
# inside) each of its edges (opposite its local vertex 0, 1, 2) lies on
_PATTERNS = {
    (False, False): [((0, 1, 3), (0, -1, 2)), ((0, 3, 2), (0, 1, -1))],
    (True, False): [((0, 1, 3), (0, -1, 2)), ((3, 2, 4), (1, -1, 0)), ((3, 4, 0), (1, -1, -1))],
    (False, True): [((0, 5, 3), (-1, -1, 2)), ((5, 1, 3), (0, -1, 2)), ((0, 3, 2), (0, 1, -1))],
    (True, True): [((0, 5, 3), (-1, -1, 2)), ((5, 1, 3), (0, -1, 2)), ((3, 2, 4), (1, -1, 0)),
                   ((3, 4, 0), (1, -1, -1))],
}


def _longest(mesh: TriMesh, cells: np.ndarray) -> np.ndarray:
    """Local index of the longest edge (opposite local vertex j) of ``cells``."""
    P = mesh.x[mesh.cells[cells]]
    e2 = np.stack([np.sum((P[:, (j + 2) % 3] - P[:, (j + 1) % 3]) ** 2, axis=1)
                   for j in range(3)], axis=1)
    return np.argmax(e2, axis=1)


def _twin(mesh: TriMesh, c: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The neighbour cell and its local edge index across half-edges (c, j) (interior)."""
    n = mesh.nbr[c, j]
    return n, np.argmax(mesh.nbr[n] == c[:, None], axis=1)


def _close_marks(mesh: TriMesh, marked: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half-edge marks (nc, 3): longest edges of marked cells, closed under propagation.

    Works on the front of newly marked half-edges only (a few array operations per step, not
    a pass over the mesh). Returns the marks and the longest edge of every cell (-1 where
    not needed).
    """
    E = np.zeros((mesh.nc, 3), dtype=bool)
    L = np.full(mesh.nc, -1)
    L[marked] = _longest(mesh, marked)
    c, j = marked, L[marked]
    E[c, j] = True
    while len(c):
        inner = mesh.nbr[c, j] >= 0
        n, k = _twin(mesh, c[inner], j[inner])
        fresh = ~E[n, k]
        n, k = n[fresh], k[fresh]
        E[n, k] = True
        n = np.unique(n)
        todo = n[L[n] < 0]
        L[todo] = _longest(mesh, todo)
        c = n[~E[n, L[n]]]
        j = L[c]
        E[c, j] = True
    return E, L


def _midpoints(mesh: TriMesh, E: np.ndarray) -> np.ndarray:
    """New vertex index on every marked half-edge (-1 elsewhere); the vertices are added."""
    c, j = np.nonzero(E)  # one pass over the marks (cheap next to the geometry)
    n = mesh.nbr[c, j]
    own = (n < 0) | (c < n)
    co, jo = c[own], j[own]
    C = mesh.cells
    a, b = C[co, (jo + 1) % 3], C[co, (jo + 2) % 3]
    nv, k = mesh.nv, len(co)
    for name in ("_x", "_vid", "_locked", "_v2c"):
        setattr(mesh, name, _grow(getattr(mesh, name), nv + k))
    mesh._x[nv: nv + k] = 0.5 * (mesh.x[a] + mesh.x[b])
    mesh._vid[nv: nv + k] = mesh._next_vid + np.arange(k)
    mesh._locked[nv: nv + k] = False
    mesh._next_vid += k
    mesh.nv += k
    M = np.full((mesh.nc, 3), -1, dtype=np.int64)
    M[co, jo] = nv + np.arange(k)
    inner = n[own] >= 0
    tn, tk = _twin(mesh, co[inner], jo[inner])
    M[tn, tk] = M[co[inner], jo[inner]]
    _log_crack_splits(mesh, co, jo, a, b, M[co, jo])
    return M


def _log_crack_splits(mesh: TriMesh, c: np.ndarray, j: np.ndarray, a: np.ndarray,
                      b: np.ndarray, m: np.ndarray) -> None:
    """Record the halves of split crack edges (by vid) for the facet-field transfer."""
    crack = mesh.edge_kind[c, j] == CRACK
    for u, w, mid in zip(a[crack], b[crack], m[crack], strict=True):
        parent = mesh._vkey(int(u), int(w))
        mesh.edge_parent[mesh._vkey(int(u), int(mid))] = parent
        mesh.edge_parent[mesh._vkey(int(mid), int(w))] = parent


def _children(mesh: TriMesh, cells: np.ndarray, L: np.ndarray, M: np.ndarray,
              E: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Children of the refined cells (vectorised per pattern).

    Returns their vertex triples, their parent cell and, for each child edge, the parent edge
    it lies on (the parent's local index; -1 inside the parent).
    """
    tris, par, pedge = [], [], []
    C = mesh.cells
    for (m1, m2), children in _PATTERNS.items():
        r = (L[cells, None] + np.arange(3)) % 3  # rotated local indices: c, a, b
        rows = cells[:, None]
        sel = (E[rows, r][:, 1] == m1) & (E[rows, r][:, 2] == m2)
        cs, rs = cells[sel], r[sel]
        if not len(cs):
            continue
        sym = np.stack([C[cs, rs[:, 0]], C[cs, rs[:, 1]], C[cs, rs[:, 2]], M[cs, rs[:, 0]],
                        M[cs, rs[:, 1]], M[cs, rs[:, 2]]], axis=1)
        for verts, on in children:
            tris.append(sym[:, list(verts)])
            par.append(cs)
            pedge.append(np.stack([rs[:, e] if e >= 0 else np.full(len(cs), -1)
                                   for e in on], axis=1))
    return np.concatenate(tris), np.concatenate(par), np.concatenate(pedge)


def _child_neighbours(mesh: TriMesh, tris: np.ndarray, slots: np.ndarray, par: np.ndarray,
                      pedge: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Neighbours of the children, and the back-pointers of the outer cells to set.

    A child edge pairs with another child's, else it borders the parent's (unrefined)
    neighbour or the boundary. Back-pointers are rows (outer cell, its local edge, child slot).
    """
    n = len(tris)
    a = tris[:, [1, 2, 0]].ravel()
    b = tris[:, [2, 0, 1]].ravel()
    key = np.minimum(a, b) * mesh.nv + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    same = np.flatnonzero(key[order][1:] == key[order][:-1])
    nb = np.full(3 * n, -1, dtype=np.int64)
    h1, h2 = order[same], order[same + 1]
    nb[h1], nb[h2] = slots[h2 // 3], slots[h1 // 3]
    lone = np.ones(3 * n, dtype=bool)
    lone[h1] = lone[h2] = False
    hc, hj = np.divmod(np.flatnonzero(lone), 3)
    e = pedge[hc, hj]
    if np.any(e < 0):
        raise RuntimeError("refine: a child edge inside its parent has no partner")
    outer = mesh.nbr[par[hc], e]
    nb[3 * hc + hj] = outer
    inner = outer >= 0
    on, ok = _twin(mesh, par[hc][inner], e[inner])
    return nb.reshape(n, 3), np.stack([on, ok, slots[hc[inner]]], axis=1), outer


def _install(mesh: TriMesh, cells: np.ndarray, tris: np.ndarray, par: np.ndarray,
             pedge: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Write the children: the first of each parent in its slot, the others appended.

    Returns the removed and the added cids, and the children's slots.
    """
    n = len(tris)
    order = np.argsort(par, kind="stable")
    first = np.ones(n, dtype=bool)
    first[order[1:]] = par[order[1:]] != par[order[:-1]]
    slots = np.empty(n, dtype=np.int64)
    slots[first] = par[first]
    extra = int((~first).sum())
    slots[~first] = mesh.nc + np.arange(extra)
    nb, back, _ = _child_neighbours(mesh, tris, slots, par, pedge)
    e = np.where(pedge >= 0, pedge, 0)
    rows = par[:, None]
    ek = np.where(pedge >= 0, mesh.edge_kind[rows, e], 0)
    el = np.where(pedge >= 0, mesh.edge_label[rows, e], 0)
    old_cids = mesh.cid[cells].copy()
    pcid, pmat = mesh.cid[par].copy(), mesh.mat[par].copy()
    mesh._reserve_cells(mesh.nc + extra)
    mesh.nc += extra
    mesh._cells[slots] = tris
    mesh._nbr[slots] = nb
    mesh._nbr[back[:, 0], back[:, 1]] = back[:, 2]
    mesh._ek[slots], mesh._el[slots] = ek, el
    new_cids = mesh._next_cid + np.arange(n, dtype=np.int64)
    mesh._next_cid += n
    mesh._cid[slots], mesh._mat[slots] = new_cids, pmat
    mesh._log_parents(new_cids, np.ones(n, dtype=np.int64), pcid)
    mesh._log_boxes(new_cids, mesh._x[tris])
    mesh._v2c[tris.ravel()] = np.repeat(slots, 3)
    return np.sort(old_cids), new_cids, slots


def _refine(mesh: TriMesh, marked: np.ndarray) -> tuple[Change, np.ndarray]:
    """One round on cell indices ``marked``; also returns the slots of the children."""
    if not len(marked):
        return Change(), np.zeros(0, dtype=np.int64)
    E, L = _close_marks(mesh, marked)
    cells = np.flatnonzero(E.any(axis=1))
    nv0 = mesh.nv
    M = _midpoints(mesh, E)
    tris, par, pedge = _children(mesh, cells, L, M, E)
    removed, added, slots = _install(mesh, cells, tris, par, pedge)
    ch = Change(removed=removed, added=added, new_vertices=mesh._vid[nv0: mesh.nv].copy())
    return ch, slots


def refine_to(mesh: TriMesh, size: Size, max_rounds: int = 40) -> Change:
    """Refine until every cell's diameter is <= ``size(triangles)`` (per cell, (n, 3, 2)).

    The size is evaluated on each cell as a whole (e.g. its smallest value over the cell, as
    :func:`tip_size` does), so a cell touching a refinement zone is refined.
    """
    changes = []
    cand = np.arange(mesh.nc)  # then only the children: other cells do not change
    for _ in range(max_rounds):
        T = mesh.triangles(cand)
        marked = cand[triangle_diameters(T) > size(T) * (1 + 1e-12)]
        if not len(marked):
            break
        ch, cand = _refine(mesh, marked)
        changes.append(ch)
    return Change.combine(changes)


def _point_triangle_distance(p: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Distance from point p (2,) to triangles T (n, 3, 2) (0 inside)."""
    d = np.full(len(T), np.inf)
    inside = np.ones(len(T), dtype=bool)
    for i in range(3):
        a, b = T[:, i], T[:, (i + 1) % 3]
        e, r = b - a, p - a
        inside &= e[:, 0] * r[:, 1] - e[:, 1] * r[:, 0] >= 0
        t = np.clip(np.sum(r * e, axis=1) / np.sum(e * e, axis=1), 0, 1)
        d = np.minimum(d, np.linalg.norm(r - t[:, None] * e, axis=1))
    return np.where(inside, 0.0, d)


def _point_segment_distance(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    e = b - a
    t = np.clip((P - a) @ e / max(float(e @ e), 1e-300), 0, 1)
    return np.linalg.norm(P - a - t[..., None] * e, axis=-1)


def _segment_triangle_distance(a: np.ndarray, b: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Distance from segment ab to triangles T (n, 3, 2) (0 where they meet)."""
    d = np.minimum(_point_triangle_distance(a, T), _point_triangle_distance(b, T))
    d = np.minimum(d, _point_segment_distance(T, a, b).min(axis=1))
    e = b - a
    for i in range(3):  # a proper crossing of the segment with an edge of the triangle
        p, q = T[:, i], T[:, (i + 1) % 3]
        s1 = e[0] * (p[:, 1] - a[1]) - e[1] * (p[:, 0] - a[0])
        s2 = e[0] * (q[:, 1] - a[1]) - e[1] * (q[:, 0] - a[0])
        f = q - p
        s3 = f[:, 0] * (a[1] - p[:, 1]) - f[:, 1] * (a[0] - p[:, 0])
        s4 = f[:, 0] * (b[1] - p[:, 1]) - f[:, 1] * (b[0] - p[:, 0])
        d = np.where((s1 * s2 < 0) & (s3 * s4 < 0), 0.0, d)
    return d


def tip_size(tips: np.ndarray, h_tip: float, radius: float, grading: float = 0.5,
             h_max: float = np.inf) -> Size:
    """A size field: h_tip within ``radius`` of any tip, growing by ``grading`` beyond.

    The size grows by ``grading`` per unit distance (a Lipschitz field, which is what keeps
    neighbouring cells similar), capped at ``h_max``; a cell gets the value at its point
    closest to a tip.
    """
    tips = np.atleast_2d(np.asarray(tips, dtype=float))

    def size(T: np.ndarray) -> np.ndarray:
        d = np.min([_point_triangle_distance(p, T) for p in tips], axis=0)
        return np.minimum(h_max, h_tip + grading * np.maximum(d - radius, 0.0))

    return size


def segment_size(segments: np.ndarray, h: float, radius: float, grading: float = 0.5,
                 h_max: float = np.inf) -> Size:
    """As :func:`tip_size`, around segments (k, 2, 2) (e.g. the crack edges)."""
    segments = np.asarray(segments, dtype=float).reshape(-1, 2, 2)

    def size(T: np.ndarray) -> np.ndarray:
        d = np.full(len(T), np.inf)
        for a, b in segments:
            d = np.minimum(d, _segment_triangle_distance(a, b, T))
        return np.minimum(h_max, h + grading * np.maximum(d - radius, 0.0))

    return size


def refine_near(mesh: TriMesh, tips: np.ndarray | None = None, h_tip: float = 0.0,
                radius: float = 0.0, grading: float = 0.5, segments: np.ndarray | None = None,
                h_max: float = np.inf) -> Change:
    """Refine to ``h_tip`` within ``radius`` of the tips (and of the segments), graded."""
    fields = []
    if tips is not None and len(tips):
        fields.append(tip_size(tips, h_tip, radius, grading, h_max))
    if segments is not None and len(segments):
        fields.append(segment_size(segments, h_tip, radius, grading, h_max))
    if not fields:
        return Change()
    return refine_to(mesh, lambda T: np.min([f(T) for f in fields], axis=0))
