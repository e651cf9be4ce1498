"""Mesh quality repair: edge flips, vertex smoothing, edge-collapse coarsening.

Every edit here is accepted only when it raises the smallest angle of the cells it changes
(flips, smoothing) or keeps it above a floor (coarsening), so the mesh's minimum angle never
falls. Constrained edges (boundary, crack, material boundary) are never flipped, and vertices
on them (or locked) never move or vanish: crack geometry and the domain stay exact.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fenics_rockfrac.remesh.mesh import (
    CRACK,
    FREE,
    Change,
    TriMesh,
    triangle_areas,
    triangle_diameters,
    triangle_min_angles,
)

__all__ = ["EditMemo", "coarsen", "flip_edges", "grow_region", "repair", "smooth"]

MEMO_ENABLED = True  # False: EditMemo skips nothing (the reference the tests compare against)

_NXT = (1, 2, 0)
_PRV = (2, 0, 1)
_GAIN = 1e-6  # degrees: a flip or move must gain at least this (no churn, termination)


def _candidate_cells(mesh: TriMesh, floor: float | None, region: np.ndarray | None) -> np.ndarray:
    """Cells below the floor (all cells without one), restricted to those touching region."""
    cells = np.arange(mesh.nc)
    if region is not None:  # first, as the angles cost more than the lookup
        inreg = np.zeros(mesh.nv, dtype=bool)
        inreg[np.asarray(region, dtype=np.int64)] = True
        cells = np.flatnonzero(inreg[mesh.cells].any(axis=1))
    if floor is not None:
        cells = cells[triangle_min_angles(mesh.triangles(cells)) < floor]
    return cells


def _flip_gain(mesh: TriMesh, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Free interior edges of ``cells`` whose flip raises the pair's smallest angle.

    Returns the edges (k, 2), the pair's smallest angle now, and after the flip (vectorised:
    the screening that keeps the Python flip loop to the few edges worth trying).
    """
    C, nbr = mesh.cells, mesh.nbr
    c = np.repeat(cells, 3)
    j = np.tile(np.arange(3), len(cells))
    n = nbr[c, j]
    keep = (n >= 0) & (mesh.edge_kind[c, j] == FREE)
    c, j, n = c[keep], j[keep], n[keep]
    keep = mesh.mat[c] == mesh.mat[n]
    c, j, n = c[keep], j[keep], n[keep]
    k = np.argmax(nbr[n] == c[:, None], axis=1)
    a, b = C[c, (j + 1) % 3], C[c, (j + 2) % 3]
    o1, o2 = C[c, j], C[n, k]
    x = mesh.x
    T1 = np.stack([x[o1], x[a], x[o2]], axis=1)
    T2 = np.stack([x[o2], x[b], x[o1]], axis=1)
    now = np.minimum(triangle_min_angles(x[C[c]]), triangle_min_angles(x[C[n]]))
    convex = (triangle_areas(T1) > 0) & (triangle_areas(T2) > 0)
    after = np.where(convex, np.minimum(triangle_min_angles(T1), triangle_min_angles(T2)), -1.0)
    good = after > now + _GAIN
    e = np.stack([a, b], axis=1)[good]
    return e, now[good], after[good]


def flip_edges(mesh: TriMesh, min_angle_floor: float | None = None,
               region: np.ndarray | None = None, max_flips: int = 100000) -> Change:
    """Flip free interior edges where that raises the smaller of the two cells' min angles.

    The local max-min-angle criterion (Delaunay for a convex quadrilateral), so it ends.
    With ``min_angle_floor`` only pairs whose smaller angle is below it are flipped (the rest
    of the mesh, and the state on it, is left alone); ``region`` (vertex indices) limits the
    start to cells touching it. Flips cascade to the four edges around each flipped one.
    """
    e, now, _ = _flip_gain(mesh, _candidate_cells(mesh, min_angle_floor, region))
    stack = [tuple(int(v) for v in r) for r in e[np.argsort(-now)]]  # worst popped first
    changes: list[Any] = []
    while stack and len(changes) < max_flips:
        a, b = stack.pop()
        f = mesh.flip_pair(a, b)
        if f is None:
            continue
        c1, c2, o1, o2 = f
        x = mesh.x
        now = min(triangle_min_angles(x[mesh.cells[[c1, c2]]]))
        if min_angle_floor is not None and now >= min_angle_floor:
            continue
        after = triangle_min_angles(np.stack([x[[o1, a, o2]], x[[o2, b, o1]]])).min()
        if after <= now + _GAIN:
            continue
        changes.append(mesh.flip(a, b))
        stack += [(o1, a), (a, o2), (o2, b), (b, o1)]
    return Change.combine(changes)


def _star_quality(xc: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Smallest angle of the closed star around each candidate position (-1 if inverted)."""
    nxt = np.roll(ring, -1, axis=0)
    k = len(ring)
    T = np.empty((len(xc), k, 3, 2))
    T[:, :, 0] = xc[:, None, :]
    T[:, :, 1] = ring[None]
    T[:, :, 2] = nxt[None]
    A = triangle_areas(T)
    scale = np.max(np.sum((ring - ring.mean(axis=0)) ** 2, axis=1))
    q = triangle_min_angles(T).min(axis=1)
    return np.where(np.all(A > 1e-10 * scale, axis=1), q, -1.0)


def _best_position(x0: np.ndarray, ring: np.ndarray) -> tuple[np.ndarray, float]:
    """Max-min-angle position of a free vertex.

    Candidates toward the ring's mean and its centroid, then a compass search around the best
    (each set evaluated at once).
    """
    lap = ring.mean(axis=0)
    nxt = np.roll(ring, -1, axis=0)
    w = ring[:, 0] * nxt[:, 1] - ring[:, 1] * nxt[:, 0]
    cen = ((ring + nxt) * w[:, None]).sum(axis=0) / (3 * w.sum()) if abs(w.sum()) > 0 else lap
    f = np.linspace(0.0, 1.0, 5)[:, None]
    cands = np.concatenate([x0 + f * (lap - x0), x0 + f[1:] * (cen - x0)])
    q = _star_quality(cands, ring)
    best, qbest = cands[np.argmax(q)], float(q.max())
    h = float(np.min(np.linalg.norm(ring - x0, axis=1)))
    ang = np.linspace(0, 2 * math.pi, 8, endpoint=False)
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    steps = (np.array([0.2, 0.1, 0.05, 0.02, 0.01])[:, None, None] * dirs[None]).reshape(-1, 2)
    for _ in range(4):  # all step sizes at once: few calls, each on 40 candidates
        c = best + h * steps
        qc = _star_quality(c, ring)
        if qc.max() <= qbest:
            break
        best, qbest = c[np.argmax(qc)], float(qc.max())
    return best, qbest


def _slide_line(mesh: TriMesh, v: int) -> tuple[int, int] | None:
    """The two crack neighbours of v if v may slide between them, else None.

    v must be interior, unlocked, on exactly two collinear edges of one crack and on no other
    constraint.
    """
    if mesh.locked[v]:
        return None
    on_b, cons = mesh.vertex_constraints(v)
    if on_b or len(cons) != 2 or any(k != CRACK for _, k, _ in cons) or cons[0][2] != cons[1][2]:
        return None
    a, b = cons[0][0], cons[1][0]
    x = mesh.x
    e, r = x[b] - x[a], x[v] - x[a]
    if abs(e[0] * r[1] - e[1] * r[0]) > 1e-10 * float(e @ e) or float(r @ e) <= 0:
        return None
    return a, b


def _best_on_line(xa: np.ndarray, xb: np.ndarray, ring: np.ndarray) -> tuple[np.ndarray, float]:
    """Max-min-angle position on the segment between two crack neighbours.

    Kept off the ends; a sampling, then a finer one around the best.
    """
    t = np.linspace(0.15, 0.85, 29)
    for _ in range(2):
        c = xa + t[:, None] * (xb - xa)
        q = _star_quality(c, ring)
        k = int(np.argmax(q))
        dt = t[1] - t[0]
        best, qbest = c[k], float(q[k])
        t = np.clip(np.linspace(t[k] - dt, t[k] + dt, 21), 0.15, 0.85)
    return best, qbest


def _improve_vertex(mesh: TriMesh, v: int, may_slide: bool) -> Change | None:
    """Move v (free, or sliding along its crack) to raise its star's smallest angle."""
    line = _slide_line(mesh, v) if may_slide else None
    if line is None and not mesh.is_free_vertex(v):
        return None
    ring, _, _ = mesh.ring(v)
    R = mesh.x[ring]
    now = float(_star_quality(mesh.x[v][None], R)[0])
    if line is None:
        p, q = _best_position(mesh.x[v].copy(), R)
    else:
        p, q = _best_on_line(mesh.x[line[0]], mesh.x[line[1]], R)
    if q <= now + _GAIN:
        return None
    return mesh.move_vertex(v, p)


def smooth(mesh: TriMesh, vertices: np.ndarray | None = None,
           min_angle_floor: float | None = None, iterations: int = 3,
           slide: np.ndarray | None = None) -> Change:
    """Move free interior vertices to raise the smallest angle of their stars.

    Args:
        mesh: The mesh (modified in place).
        vertices: Vertex indices to try (default: the vertices of the cells below
            ``min_angle_floor``, or all vertices without a floor). Vertices on the boundary,
            a crack or a material boundary, and locked ones, are skipped.
        min_angle_floor: With ``vertices`` None, which cells need it.
        iterations: Passes over the vertices.
        slide: Crack vertices that may slide along their (straight) crack between their two
            crack neighbours, e.g. the inner vertices of a chain just made by
            :func:`insert_segment`: the crack stays on its line. Only for cracks whose facet
            fields are not set yet (a slide moves the edges under the Gauss points).

    A vertex moves only if its star's smallest angle rises (no cell inverts: the star polygon
    is unchanged, so the cells still tile it).
    """
    if vertices is None:
        vertices = np.unique(mesh.cells[_candidate_cells(mesh, min_angle_floor, None)])
    sliders = set() if slide is None else {int(v) for v in slide}
    changes = []
    for _ in range(iterations):
        moved = 0
        for v in (int(u) for u in vertices):
            ch = _improve_vertex(mesh, v, v in sliders)
            if ch is not None:
                changes.append(ch)
                moved += 1
        if not moved:
            break
    return Change.combine(changes)


def grow_region(mesh: TriMesh, vertices: np.ndarray, rings: int) -> np.ndarray:
    """The vertices within ``rings`` edges of ``vertices`` (vectorised, one pass per ring)."""
    mask = np.zeros(mesh.nv, dtype=bool)
    mask[np.asarray(vertices, dtype=np.int64)] = True
    for _ in range(rings):
        mask[mesh.cells[mask[mesh.cells].any(axis=1)]] = True
    return np.flatnonzero(mask)


def repair(mesh: TriMesh, min_angle_floor: float, region: np.ndarray | None = None,
           rounds: int = 4, slide: np.ndarray | None = None, rings: int = 2) -> Change:
    """Flips then smoothing, repeated, on the cells below ``min_angle_floor``.

    ``region`` (vertex indices, e.g. a new crack chain) limits the work to cells within
    ``rings`` rings of those vertices: a smoothed vertex can pass part of its star's defect to
    a neighbour's cell, which the next round then repairs. ``slide`` as in :func:`smooth`.
    Returns the net change.
    """
    if region is not None:
        region = grow_region(mesh, region, rings)
    changes = []
    for _ in range(rounds):
        ch1 = flip_edges(mesh, min_angle_floor, region)
        cells = _candidate_cells(mesh, min_angle_floor, region)
        ch2 = smooth(mesh, np.unique(mesh.cells[cells]), iterations=2, slide=slide)
        changes += [ch1, ch2]
        if len(ch1.added) == 0 and len(ch2.added) == 0:
            break
    return Change.combine(changes)


def _free_star(mesh: TriMesh, v: int) -> tuple[list[int], list[int]] | None:
    """Ring and star of v if v may be collapsed, else None (one walk around v).

    v must be interior and unlocked, with only free edges and one material around it.
    """
    if mesh.locked[v]:
        return None
    cells, closed = mesh.star(v)
    if not closed:
        return None
    ring = []
    for c in cells:
        i = mesh.local(c, v)
        if mesh.edge_kind[c, (i + 1) % 3] or mesh.edge_kind[c, (i + 2) % 3]:
            return None
        ring.append(int(mesh.cells[c, (i + 1) % 3]))
    if len(set(mesh.mat[cells].tolist())) != 1:
        return None
    return ring, cells


def _collapse_ok(mesh: TriMesh, v: int, w: int, ring: list[int], cells: list[int],
                 floor: float) -> bool:
    """Whether collapsing v onto w keeps every remaining cell valid and >= floor."""
    C = mesh.cells[cells]
    keep = ~np.any(C == w, axis=1)
    if keep.sum() != len(cells) - 2:
        return False
    # the link condition: v and w may share only the two opposite vertices as neighbours
    ring_w, _, _ = mesh.ring(w)
    if len(set(ring) & set(ring_w)) != 2:
        return False
    Q = mesh.x[np.where(C[keep] == v, w, C[keep])]
    return bool(np.all(triangle_areas(Q) > 0) and triangle_min_angles(Q).min() >= floor)


def after_delete(vertices: list[int], v: int, last: int) -> list[int]:
    """The indices of ``vertices`` after vertex v was deleted (the last, ``last``, took v's)."""
    return [v if u == last else u for u in vertices if u != v]


def _collapse(mesh: TriMesh, v: int, w: int, cells: list[int]) -> Change:
    """Collapse edge (v, w) onto w; v is removed (the last vertex takes its index)."""
    C = mesh.cells[cells]
    tris = [tuple(int(w) if u == v else int(u) for u in row) for row in C if w not in row]
    ch = mesh._replace(cells, tris)
    mesh._delete_vertex(v)
    return ch


def _match(old: np.ndarray, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each of ``ids``, its row in ``old`` and whether it is there (ids are unique)."""
    o = np.argsort(old)
    j = o[np.clip(np.searchsorted(old[o], ids), 0, max(len(o) - 1, 0))]
    return j, old[j] == ids


@dataclass
class EditMemo:
    """Tries that found no edit, skipped while nothing they read has changed.

    An edit try of a cell (:func:`~fenics_rockfrac.remesh.remove_slivers`) or of a vertex
    (:func:`coarsen`) reads the stars of its vertices and of their neighbours: the cells,
    coordinates, locks, edge tags, materials and kept flags there. While none of those
    changed, the try would fail again and is skipped. Every edit forgets the failures one
    ring around its new cells (:meth:`edited`); at the next call every difference from the
    mesh the memo last saw (new cells, changed tags or materials, moved, new, lock- or
    kept-changed vertices) forgets those within two rings. A run with a memo makes exactly
    the edits of one without (tests/test_cracks.py builds dense networks both ways).

    Args:
        kind: ``"cell"`` (failures by cid) or ``"vertex"`` (failures by vid).

    Attributes:
        failed: Ids of the tries that found no edit, nothing near them changed since.
        params: The call parameters the failures hold for (others forget them all).
        seen: The mesh at the end of the last call (vids, coordinates, locks and kept flags
            of the vertices; cids, materials and edge tags of the cells).
        skipped: Tries skipped over the memo's life.
    """

    kind: str = "cell"
    failed: set[int] = field(default_factory=set)
    params: tuple[float, ...] | None = None
    seen: dict[str, np.ndarray] | None = None
    skipped: int = 0

    def __post_init__(self) -> None:
        if self.kind not in ("cell", "vertex"):
            raise ValueError(f"EditMemo kind {self.kind!r}: use 'cell' or 'vertex'")

    def skip(self, key: int) -> bool:
        """Whether the try of ``key`` (a cid or vid) would fail again (counted)."""
        if MEMO_ENABLED and key in self.failed:
            self.skipped += 1
            return True
        return False

    def _forget_near(self, mesh: TriMesh, vertices: np.ndarray) -> None:
        """Forget the failures within two rings of ``vertices`` (indices)."""
        if not self.failed or not len(vertices):
            return
        near = np.zeros(mesh.nv, dtype=bool)
        near[grow_region(mesh, vertices, 2)] = True
        ids = (mesh.cid[near[mesh.cells].any(axis=1)] if self.kind == "cell"
               else mesh.vid[near])
        self.failed.difference_update(ids.tolist())

    def start(self, mesh: TriMesh, params: tuple[float, ...], kept: set[int]) -> None:
        """Forget what changed since the last call (everything, for other parameters)."""
        if params != self.params or self.seen is None:
            self.failed.clear()
            self.params = params
            return
        old = self.seen
        vid, cid = mesh.vid, mesh.cid
        dirty = np.zeros(mesh.nv, dtype=bool)
        # vertices: new, moved, lock or kept flag changed
        j, known = _match(old["vid"], vid)
        jk = j[known]
        dirty |= ~known
        dirty[known] |= (np.any(old["x"][jk] != mesh.x[known], axis=1)
                         | (old["locked"][jk] != mesh.locked[known])
                         | (old["kept"][jk] != np.isin(vid[known], list(kept))))
        # cells: new, or their tags or material changed
        j, same = _match(old["cid"], cid)
        js = j[same]
        changed = ~same
        changed[same] |= (np.any(old["ek"][js] != mesh.edge_kind[same], axis=1)
                          | np.any(old["el"][js] != mesh.edge_label[same], axis=1)
                          | (old["mat"][js] != mesh.mat[same]))
        dirty[mesh.cells[changed].ravel()] = True
        self._forget_near(mesh, np.flatnonzero(dirty))

    def edited(self, mesh: TriMesh, vertices: list[int]) -> None:
        """Forget the failures an edit may have changed (``vertices``: its new cells').

        Local, so an edit costs the same on any mesh: a try reads the stars of the try's
        vertices and of their neighbours (module docstring), so a new cell at vertex u
        changes the tries of u's ring: the vertices of u's ring (vertex tries), the cells
        touching it (cell tries).
        """
        if not self.failed:
            return
        near = set(vertices)
        for u in vertices:
            near.update(mesh.ring(u)[0])
        if self.kind == "vertex":
            self.failed.difference_update(int(mesh.vid[u]) for u in near)
            return
        cid = mesh.cid
        for u in near:
            self.failed.difference_update(int(cid[c]) for c in mesh.star(u)[0])

    def finish(self, mesh: TriMesh, kept: set[int]) -> None:
        """Remember the mesh the failures hold for."""
        self.seen = {"vid": mesh.vid.copy(), "x": mesh.x.copy(), "locked": mesh.locked.copy(),
                     "kept": np.isin(mesh.vid, list(kept)), "cid": mesh.cid.copy(),
                     "ek": mesh.edge_kind.copy(), "el": mesh.edge_label.copy(),
                     "mat": mesh.mat.copy()}


def coarsen(mesh: TriMesh, size: Callable[[np.ndarray], np.ndarray],
            min_angle_floor: float = 20.0, max_passes: int = 5,
            tries: int = 3, memo: EditMemo | None = None) -> tuple[Change, np.ndarray]:
    """Collapse short edges of free vertices toward the target size (edge collapse).

    A vertex v of a cell smaller than ``size`` / 2 (the triangles given to ``size``, as in
    :func:`refine_to`) is collapsed onto one of its ``tries`` nearest neighbours w when v is
    free (interior, unlocked, on no crack or material boundary) and every cell left is valid
    with its smallest angle >= ``min_angle_floor``. Crack, boundary and locked vertices stay,
    so cracks keep their geometry (lock the vertices around an active tip to keep its
    refinement). Returns the change and, since vertices are removed, the new index of every
    old vertex (-1 for removed ones). ``memo`` (an :class:`EditMemo` of vertices) skips the
    vertices whose collapse was refused before while nothing near them changed (the same
    collapses with it and without it).
    """
    if memo is not None:
        memo.start(mesh, (float(min_angle_floor), float(tries)), set())
    vmap = np.arange(mesh.nv)  # old index -> current index
    orig = np.arange(mesh.nv)  # current index -> old index
    changes = []
    for _ in range(max_passes):
        T = mesh.triangles()
        cand = np.unique(mesh.cells[triangle_diameters(T) < 0.5 * size(T)])
        done = 0
        for v in (int(u) for u in cand[::-1]):  # descending: a removal renames the last
            if v >= mesh.nv or (memo is not None and memo.skip(int(mesh.vid[v]))):
                continue
            star = _free_star(mesh, v)
            if star is None:
                continue
            ring, cells = star
            d2 = np.sum((mesh.x[ring] - mesh.x[v]) ** 2, axis=1)
            for w in (ring[k] for k in np.argsort(d2)[:tries]):
                if _collapse_ok(mesh, v, w, ring, cells, min_angle_floor):
                    last = mesh.nv - 1
                    changes.append(_collapse(mesh, v, w, cells))
                    vmap[orig[v]] = -1
                    if v != last:  # the last vertex took v's index
                        vmap[orig[last]] = v
                        orig[v] = orig[last]
                    done += 1
                    if memo is not None:  # the new cells' vertices: v's ring, renamed
                        memo.edited(mesh, after_delete(ring, v, last))
                    break
            else:
                if memo is not None:
                    memo.failed.add(int(mesh.vid[v]))
        if not done:
            break
    if memo is not None:
        memo.finish(mesh, set())
    return Change.combine(changes), vmap
