"""The triangle mesh of the remeshing core: arrays, adjacency, constraint tags, local edits.

A :class:`TriMesh` holds vertex coordinates and counter-clockwise cells in growable arrays, the
neighbour of every cell across each of its edges (edge ``j`` of a cell is the one opposite its
local vertex ``j``, oriented counter-clockwise), and a tag per half-edge: free, boundary (with a
side id) or crack (with a crack id; both half-edges carry it). Material boundaries need no tag:
an edge between cells of different ``mat`` is treated as constrained.

Identity is separate from storage: every vertex has a stable ``vid`` and every cell a ``cid``.
A cid names one immutable triangle; any edit that changes a cell's vertices or their positions
gives it a new cid and records, for it, the cids of the removed cells it may intersect (its
parents). Every edit replaces a cavity of cells by new cells covering the same region, so a
new cell lies inside the union of its parents, and by induction inside the union of its
ancestors present in any earlier snapshot (:meth:`TriMesh.copy`); that is what the transfer
uses to find the old cells a new cell intersects.

Storage slots are reused (a cell's index is not its identity): callers map cell data by cid
and vertex data by vid. Views returned by the properties are invalidated by the next edit.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from fenics_rockfrac.remesh.triangles import (
    BOUNDARY,
    CRACK,
    FREE,
    Change,
    _grow,
    _neighbours,
    rectangle_sides,
    triangle_areas,
    triangle_diameters,
    triangle_inscribed_diameters,
    triangle_min_angles,
    triangles_overlap,
)

__all__ = ["BOUNDARY", "CRACK", "FREE", "Change", "TriMesh", "rectangle_sides", "triangle_areas",
           "triangle_diameters", "triangle_inscribed_diameters", "triangle_min_angles",
           "triangles_overlap"]

_NXT = (1, 2, 0)
_PRV = (2, 0, 1)


def _require(ok: Any, what: str) -> None:
    """An AssertionError that ``python -O`` does not strip (the checks are the tests' oracle)."""
    if not ok:
        raise AssertionError(what)


class TriMesh:
    """A conforming triangle mesh with constraint tags, stable ids and a parent log.

    Args:
        x: Vertex coordinates (nv, 2).
        cells: Vertex indices (nc, 3); clockwise cells are reoriented.
        crack_edges: Vertex pairs (k, 2) of interior edges that are cracks (interfaces).
        crack_labels: Crack id of each (default 0).
        boundary_label: Side id of each boundary edge, from its two end points (m, 2, 2);
            default 0 everywhere. See :func:`rectangle_sides`.
        mat: Material tag per cell (default 0).
        vid: Stable vertex ids (default 0..nv-1); new vertices count on from their maximum.

    Cells given clockwise are stored reversed (``input_flipped``); DG coefficients are
    relative to the stored vertex order, see :func:`~fenics_rockfrac.remesh.reorient`.
    """

    def __init__(self, x: np.ndarray, cells: np.ndarray, *,
                 crack_edges: np.ndarray | None = None, crack_labels: Any = 0,
                 boundary_label: Callable[[np.ndarray], np.ndarray] | None = None,
                 mat: np.ndarray | None = None, vid: np.ndarray | None = None) -> None:
        x = np.asarray(x, dtype=float)[:, :2].copy()
        cells = np.asarray(cells, dtype=np.int64).copy()
        neg = triangle_areas(x[cells]) < 0
        cells[neg] = cells[neg][:, ::-1]
        self.input_flipped = neg  # input cells stored reversed (see transfer.reorient)
        nv, nc = len(x), len(cells)
        self.nv, self.nc = nv, nc
        self._x = x
        self._vid = (np.arange(nv, dtype=np.int64) if vid is None
                     else np.asarray(vid, dtype=np.int64).copy())
        self._locked = np.zeros(nv, dtype=bool)
        self._cells = cells
        self._nbr = _neighbours(cells, nv)
        self._ek = np.zeros((nc, 3), dtype=np.int8)
        self._el = np.zeros((nc, 3), dtype=np.int64)
        self._cid = np.arange(nc, dtype=np.int64)
        self._mat = (np.zeros(nc, dtype=np.int64) if mat is None
                     else np.asarray(mat, dtype=np.int64).copy())
        self._v2c = np.full(nv, -1, dtype=np.int64)
        self._v2c[cells.ravel()] = np.repeat(np.arange(nc), 3)
        self._next_vid = int(self._vid.max()) + 1 if nv else 0
        self._next_cid = nc
        # parent log, indexed by cid: parents of cid k are _pflat[_pstart[k]:_pstart[k]+_plen[k]]
        self._pstart = np.zeros(nc, dtype=np.int64)
        self._plen = np.zeros(nc, dtype=np.int64)
        self._pflat = np.zeros(0, dtype=np.int64)
        self._npflat = 0
        self._cbox = np.zeros((nc, 4))  # bounding box per cid (xmin, ymin, xmax, ymax)
        self._log_boxes(self._cid, x[cells])
        self.edge_parent: dict[tuple[int, int], tuple[int, int]] = {}  # split crack edges (vids)
        # merged crack edges (vids): the two edges a collapse along a straight run joined
        self.edge_merged: dict[tuple[int, int], tuple[tuple[int, int], tuple[int, int]]] = {}
        self._tag_boundary(boundary_label)
        self._reserve_cells(nc + nc // 4 + 64)  # headroom: the first edits copy nothing
        for name in ("_x", "_vid", "_locked", "_v2c"):
            setattr(self, name, _grow(getattr(self, name), nv + nv // 4 + 64))
        if crack_edges is not None and len(crack_edges):
            ce = np.asarray(crack_edges, dtype=np.int64).reshape(-1, 2)
            labels = np.broadcast_to(np.asarray(crack_labels, dtype=np.int64), len(ce))
            for (a, b), lab in zip(ce, labels, strict=True):
                self.set_edge_tag(int(a), int(b), CRACK, int(lab))

    def _tag_boundary(self, boundary_label: Callable[[np.ndarray], np.ndarray] | None) -> None:
        c, j = np.nonzero(self._nbr[: self.nc] < 0)
        self._ek[c, j] = BOUNDARY
        if boundary_label is not None and len(c):
            ends = np.stack([self._cells[c, (j + 1) % 3], self._cells[c, (j + 2) % 3]], axis=1)
            self._el[c, j] = np.asarray(boundary_label(self._x[ends]), dtype=np.int64)

    # ---- views ---------------------------------------------------------------------------
    @property
    def x(self) -> np.ndarray:
        """Vertex coordinates (nv, 2) (a view; do not keep across edits)."""
        return self._x[: self.nv]

    @property
    def cells(self) -> np.ndarray:
        """Cells (nc, 3), counter-clockwise (a view)."""
        return self._cells[: self.nc]

    @property
    def vid(self) -> np.ndarray:
        """Stable vertex ids (nv,)."""
        return self._vid[: self.nv]

    @property
    def next_vid(self) -> int:
        """The id the next new vertex gets (ids are never reused, even after a collapse)."""
        return self._next_vid

    @next_vid.setter
    def next_vid(self, value: int) -> None:
        self._next_vid = max(int(value), int(self._vid[: self.nv].max()) + 1 if self.nv else 0)

    @property
    def cid(self) -> np.ndarray:
        """Stable cell ids (nc,); a cid names one immutable triangle."""
        return self._cid[: self.nc]

    @property
    def mat(self) -> np.ndarray:
        """Material tag per cell (nc,)."""
        return self._mat[: self.nc]

    @property
    def nbr(self) -> np.ndarray:
        """Neighbour across edge j (opposite local vertex j), -1 on the boundary (nc, 3)."""
        return self._nbr[: self.nc]

    @property
    def edge_kind(self) -> np.ndarray:
        """Tag kind of each half-edge (nc, 3): FREE, BOUNDARY or CRACK."""
        return self._ek[: self.nc]

    @property
    def edge_label(self) -> np.ndarray:
        """Side id (boundary) or crack id (crack) of each half-edge (nc, 3)."""
        return self._el[: self.nc]

    @property
    def locked(self) -> np.ndarray:
        """Vertices that smoothing and coarsening must not move or remove (nv,), writable."""
        return self._locked[: self.nv]

    def copy(self) -> TriMesh:
        """An independent snapshot (same ids), e.g. the old mesh of a transfer."""
        out = object.__new__(TriMesh)
        for k, v in self.__dict__.items():
            out.__dict__[k] = v.copy() if isinstance(v, np.ndarray | dict) else v
        return out

    def slot_of_cid(self, cids: np.ndarray) -> np.ndarray:
        """Cell slots of the given cids (-1 where a cid is not in this mesh)."""
        cid = self.cid
        order = np.argsort(cid)
        cids = np.asarray(cids, dtype=np.int64)
        pos = np.clip(np.searchsorted(cid[order], cids), 0, max(len(cid) - 1, 0))
        found = cid[order][pos] == cids if len(cid) else np.zeros(len(cids), dtype=bool)
        return np.where(found, order[pos], -1)

    def forget_history(self) -> None:
        """Drop the parent log and the crack-edge split records (memory for long runs).

        The current cells become originals: transfers from snapshots taken before this call
        are no longer possible (they raise), later ones work as before.
        """
        self._plen[:] = 0
        self._npflat = 0
        self.edge_parent.clear()
        self.edge_merged.clear()

    def parents(self, cid: int) -> np.ndarray:
        """The cids of the removed cells that cell ``cid`` may intersect (none: an original)."""
        s = self._pstart[cid]
        return self._pflat[s: s + self._plen[cid]].copy()

    # ---- geometry -------------------------------------------------------------------------
    def triangles(self, slots: Any = None) -> np.ndarray:
        """Vertex coordinates of cells (n, 3, 2)."""
        c = self.cells if slots is None else self._cells[np.asarray(slots, dtype=np.int64)]
        return self._x[c]

    def areas(self) -> np.ndarray:
        """Signed cell areas (positive in a valid mesh)."""
        return triangle_areas(self.triangles())

    def min_angles(self) -> np.ndarray:
        """Smallest interior angle of each cell (degrees)."""
        return triangle_min_angles(self.triangles())

    def diameters(self) -> np.ndarray:
        """Longest edge of each cell."""
        return triangle_diameters(self.triangles())

    def inscribed_diameters(self) -> np.ndarray:
        """Inscribed-circle diameter of each cell (what the explicit time step follows)."""
        return triangle_inscribed_diameters(self.triangles())

    # ---- topology queries -----------------------------------------------------------------
    def local(self, c: int, v: int) -> int:
        """Local index of vertex ``v`` in cell ``c``."""
        try:
            return self._cells[c].tolist().index(v)  # plain ints: faster than numpy scalars
        except ValueError:
            raise KeyError(f"vertex {v} is not in cell {c}") from None

    def star(self, v: int) -> tuple[list[int], bool]:
        """Cells around vertex ``v`` in counter-clockwise order, and whether the ring closes.

        For a boundary vertex the list starts at the cell on the clockwise-most boundary edge.
        """
        c0 = int(self._v2c[v])
        out, c = [c0], c0
        while True:  # counter-clockwise: across the edge (v, w), w the vertex before v
            n = int(self._nbr[c, _NXT[self.local(c, v)]])
            if n == c0:
                return out, True
            if n < 0:
                break
            out.append(n)
            c = n
        back, c = [], c0
        while True:  # clockwise from the start until the other boundary edge
            n = int(self._nbr[c, _PRV[self.local(c, v)]])
            if n < 0:
                break
            back.append(n)
            c = n
        return back[::-1] + out, False

    def ring(self, v: int) -> tuple[list[int], list[int], bool]:
        """Neighbour vertices of ``v`` counter-clockwise (with the star and whether closed)."""
        cells, closed = self.star(v)
        ring = [int(self._cells[c, _NXT[self.local(c, v)]]) for c in cells]
        if not closed:
            c = cells[-1]
            ring.append(int(self._cells[c, _PRV[self.local(c, v)]]))
        return ring, cells, closed

    def edge_cells(self, a: int, b: int) -> tuple[int, int, int, int] | None:
        """(c1, j1, c2, j2) of edge {a, b}: c1 has a -> b counter-clockwise, c2 has b -> a.

        On the boundary one of c1, c2 is -1 (and its j). Returns None when there is no such
        edge. j is the local index of the edge in the cell.
        """
        cells, _ = self.star(a)
        for c in cells:
            i = self.local(c, a)
            if self._cells[c, _NXT[i]] == b:  # a -> b in c: edge opposite the third vertex
                j = _PRV[i]
                n = int(self._nbr[c, j])
                return c, j, n, (self._edge_slot(n, a, b) if n >= 0 else -1)
            if self._cells[c, _PRV[i]] == b:  # b -> a in c: c is the second cell
                j = _NXT[i]
                n = int(self._nbr[c, j])
                return n, (self._edge_slot(n, a, b) if n >= 0 else -1), c, j
        return None

    def _edge_slot(self, c: int, a: int, b: int) -> int:
        row = self._cells[c]
        for j in range(3):
            if row[j] != a and row[j] != b:
                return j
        raise KeyError("degenerate cell")

    def edge_tag(self, a: int, b: int) -> tuple[int, int]:
        """(kind, label) of edge {a, b}."""
        e = self.edge_cells(a, b)
        if e is None:
            raise KeyError(f"no edge ({a}, {b})")
        c, j = (e[0], e[1]) if e[0] >= 0 else (e[2], e[3])
        return int(self._ek[c, j]), int(self._el[c, j])

    def set_edge_tag(self, a: int, b: int, kind: int, label: int = 0) -> None:
        """Tag edge {a, b} on both of its cells (a crack on a boundary edge is refused)."""
        e = self.edge_cells(a, b)
        if e is None:
            raise KeyError(f"no edge ({a}, {b})")
        c1, j1, c2, j2 = e
        if kind == CRACK and (c1 < 0 or c2 < 0):
            raise ValueError("a crack edge must be interior")
        for c, j in ((c1, j1), (c2, j2)):
            if c >= 0:
                self._ek[c, j], self._el[c, j] = kind, label

    def vertex_constraints(self, v: int) -> tuple[bool, list[tuple[int, int, int]]]:
        """Whether ``v`` is on the boundary, and its constrained edges (w, kind, label).

        Edges between cells of different material count as constrained (kind -1).
        """
        ring, cells, closed = self.ring(v)
        out = []
        for c in cells:
            i = self.local(c, v)
            for j in (_NXT[i], _PRV[i]):  # the two edges of c at v
                w = int(self._cells[c, 3 - i - j])  # the edge's other vertex
                n = int(self._nbr[c, j])
                if self._ek[c, j] != FREE:
                    out.append((w, int(self._ek[c, j]), int(self._el[c, j])))
                elif n >= 0 and self._mat[n] != self._mat[c]:
                    out.append((w, -1, 0))
        uniq = {(w, k, lab) for (w, k, lab) in out}
        return not closed, sorted(uniq)

    def is_free_vertex(self, v: int) -> bool:
        """Interior, unlocked, on no crack or material boundary: smoothing may move it."""
        if self._locked[v]:
            return False
        on_b, cons = self.vertex_constraints(v)
        return not on_b and not cons

    def crack_edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Crack edges (k, 2) as vertex indices ordered by vid (a, b: vid[a] < vid[b]), labels.

        Rows are sorted by (vid[a], vid[b]); facet fields are stored in this order, with the
        Gauss points of each edge ordered from a to b.
        """
        c, j = np.nonzero(self.edge_kind == CRACK)
        a = self._cells[c, (j + 1) % 3]
        b = self._cells[c, (j + 2) % 3]
        keep = self._vid[a] < self._vid[b]  # each interior edge once
        a, b, lab = a[keep], b[keep], self._el[c[keep], j[keep]]
        order = np.lexsort((self._vid[b], self._vid[a]))
        return np.stack([a[order], b[order]], axis=1), lab[order]

    def boundary_edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Boundary edges (k, 2) counter-clockwise around the domain, and their side ids."""
        c, j = np.nonzero(self.nbr < 0)
        e = np.stack([self._cells[c, (j + 1) % 3], self._cells[c, (j + 2) % 3]], axis=1)
        return e, self._el[c, j]

    # ---- the one edit primitive ------------------------------------------------------------
    def _add_vertex(self, p: np.ndarray) -> int:
        self._x = _grow(self._x, self.nv + 1)
        self._vid = _grow(self._vid, self.nv + 1)
        self._locked = _grow(self._locked, self.nv + 1)
        self._v2c = _grow(self._v2c, self.nv + 1)
        v = self.nv
        self._x[v] = p
        self._vid[v] = self._next_vid
        self._locked[v] = False
        self._next_vid += 1
        self.nv += 1
        return v

    def _cavity_edges(self, old: list[int]) -> tuple[dict, dict]:
        """Outer half-edges of a cavity (oriented as in it) and its constrained inner edges."""
        oldset = set(old)
        outer: dict[tuple[int, int], tuple[int, int, int]] = {}
        inner: dict[tuple[int, int], tuple[int, int]] = {}
        for c in old:
            row = self._cells[c]
            for j in range(3):
                u, w = int(row[_NXT[j]]), int(row[_PRV[j]])
                n = int(self._nbr[c, j])
                kl = (int(self._ek[c, j]), int(self._el[c, j]))
                if n in oldset:
                    if kl[0] != FREE:
                        inner[(min(u, w), max(u, w))] = kl
                else:
                    outer[(u, w)] = (n, *kl)
        return outer, inner

    def _replace(self, old: list[int], tris: Sequence[tuple[int, ...]],
                 parents: list[list[int]] | None = None,
                 tags: dict[tuple[int, int], tuple[int, int]] | None = None) -> Change:
        """Replace cells ``old`` (slots) by ``tris`` covering the same region.

        Outer edges keep their neighbours and tags; edges between new cells get ``tags`` (by
        sorted vertex pair), else the tag of the same inner edge of the cavity, else free. A
        new edge on neither (a piece of a split boundary edge) must be in ``tags``.
        ``parents[k]`` are the cids new cell k may intersect (default: the removed cells it
        overlaps); its material is that of its first parent. The callers check the geometry
        first: a non-conforming replacement raises with the mesh already changed.
        """
        tags = tags or {}
        outer, inner = self._cavity_edges(old)
        old_cids = self._cid[old].copy()
        old_mat = {int(c): int(m) for c, m in zip(old_cids, self._mat[old], strict=True)}
        if parents is None:  # the removed cells each new cell overlaps (geometry as it is now)
            ov = triangles_overlap(self._x[np.asarray(tris, dtype=np.int64)],
                                   self._x[self._cells[old]])
            parents = [[int(c) for c in old_cids[row]] or [int(c) for c in old_cids]
                       for row in ov]  # (all of them if round-off hid every overlap)
        extra = max(0, len(tris) - len(old))
        slots = list(old[: len(tris)]) + list(range(self.nc, self.nc + extra))
        self._reserve_cells(self.nc + extra)
        self.nc += extra
        half: dict[tuple[int, int], tuple[int, int]] = {}
        for s, t in zip(slots, tris, strict=True):
            self._cells[s] = t
            for j in range(3):
                half[(t[_NXT[j]], t[_PRV[j]])] = (s, j)
        consumed = set()
        for (u, w), (s, j) in half.items():
            key = (min(u, w), max(u, w))
            if (w, u) in half:
                n, kl = half[(w, u)][0], tags.get(key, inner.get(key, (FREE, 0)))
            elif (u, w) in outer:
                n, k, lab = outer[(u, w)]
                kl = (k, lab)
                consumed.add((u, w))
                if n >= 0:
                    self._nbr[n, self._edge_slot(n, u, w)] = s
            elif key in tags:
                n, kl = -1, tags[key]
            else:
                raise ValueError(f"TriMesh edit: edge ({u}, {w}) does not conform")
            self._nbr[s, j] = n
            self._ek[s, j], self._el[s, j] = kl
        if any(outer[e][0] >= 0 for e in outer.keys() - consumed):  # only split boundary
            raise ValueError("TriMesh edit: the new cells do not cover the cavity")
        new_cids = self._new_cids(len(tris), parents)
        self._log_boxes(np.asarray(new_cids, dtype=np.int64),
                        self._x[np.asarray(tris, dtype=np.int64)])
        for s, cid, par in zip(slots, new_cids, parents, strict=True):
            self._cid[s] = cid
            self._mat[s] = old_mat[int(par[0])] if par else 0
            self._v2c[self._cells[s]] = s
        if len(tris) < len(old):
            self._delete_cells(sorted(old[len(tris):], reverse=True))
        return Change(removed=np.sort(old_cids), added=np.asarray(new_cids, dtype=np.int64))

    def _reserve_cells(self, n: int) -> None:
        for name in ("_cells", "_nbr", "_ek", "_el", "_cid", "_mat"):
            setattr(self, name, _grow(getattr(self, name), n))

    def _new_cids(self, n: int, parents: list[list[int]]) -> list[int]:
        cids = list(range(self._next_cid, self._next_cid + n))
        self._next_cid += n
        flat = np.fromiter((p for par in parents for p in par), dtype=np.int64)
        lens = np.array([len(p) for p in parents], dtype=np.int64)
        self._log_parents(np.asarray(cids, dtype=np.int64), lens, flat)
        return cids

    def _log_parents(self, cids: np.ndarray, lens: np.ndarray, flat: np.ndarray) -> None:
        """Append parent records (vectorised; cids are the newest ones, in order)."""
        top = int(cids.max()) + 1 if len(cids) else 0
        self._pstart = _grow(self._pstart, top)
        self._plen = _grow(self._plen, top)
        self._pflat = _grow(self._pflat, self._npflat + len(flat))
        self._pstart[cids] = self._npflat + np.concatenate([[0], np.cumsum(lens)[:-1]])
        self._plen[cids] = lens
        self._pflat[self._npflat: self._npflat + len(flat)] = flat
        self._npflat += len(flat)

    def _log_boxes(self, cids: np.ndarray, P: np.ndarray) -> None:
        """Record the bounding boxes of new cells (the ancestry walk prunes with them)."""
        top = int(cids.max()) + 1 if len(cids) else 0
        self._cbox = _grow(self._cbox, top)
        self._cbox[cids] = np.concatenate([P.min(axis=1), P.max(axis=1)], axis=1)

    def _delete_cells(self, holes: Iterable[int]) -> None:
        """Remove cell slots (descending) by moving the last cell into each hole."""
        for h in holes:
            last = self.nc - 1
            if h != last:
                for name in ("_cells", "_nbr", "_ek", "_el", "_cid", "_mat"):
                    arr = getattr(self, name)
                    arr[h] = arr[last]
                for j in range(3):
                    n = self._nbr[h, j]
                    if n >= 0:
                        self._nbr[n][self._nbr[n] == last] = h
                self._v2c[self._cells[h]] = h
            self.nc -= 1

    # ---- local edits ------------------------------------------------------------------------
    def split_edge(self, a: int, b: int, point: Any, tol: float = 1e-9) -> tuple[int, Change]:
        """Split edge {a, b} at ``point``: two cells become four, the pieces keep the tag.

        The point must be strictly inside the edge and within ``tol`` * |ab| of its line.
        A boundary edge's new vertex is put on the edge line (the domain stays exact); an
        interior edge's vertex is put at ``point`` as given (so a point computed on a crack ray
        stays on the ray). Returns the new vertex and the change.
        """
        e = self.edge_cells(a, b)
        if e is None:
            raise KeyError(f"no edge ({a}, {b})")
        c1, j1, c2, j2 = e
        if c1 < 0:  # orient so that the one cell has a -> b
            a, b = b, a
            c1, j1, c2, j2 = c2, j2, -1, -1
        xa, xb, p = self._x[a], self._x[b], np.asarray(point, dtype=float)
        d = xb - xa
        L2 = float(d @ d)
        t = float((p - xa) @ d) / L2
        off = abs(d[0] * (p[1] - xa[1]) - d[1] * (p[0] - xa[0])) / L2
        if not (tol < t < 1 - tol) or off > tol:
            raise ValueError(f"split_edge: the point is not inside the edge (t={t}, off={off})")
        kind, lab = int(self._ek[c1, j1]), int(self._el[c1, j1])
        if kind == BOUNDARY:
            p = xa + t * d
        m = self._add_vertex(p)
        o1 = int(self._cells[c1, j1])
        tris, par = [(o1, a, m), (o1, m, b)], [[int(self._cid[c1])]] * 2
        old = [c1]
        if c2 >= 0:
            o2 = int(self._cells[c2, j2])
            tris += [(o2, b, m), (o2, m, a)]
            par += [[int(self._cid[c2])]] * 2
            old.append(c2)
        tags = {}
        if kind != FREE:
            tags = {(min(a, m), max(a, m)): (kind, lab), (min(m, b), max(m, b)): (kind, lab)}
        if kind == CRACK:
            parent = self._vkey(a, b)
            self.edge_parent[self._vkey(a, m)] = parent
            self.edge_parent[self._vkey(m, b)] = parent
        ch = self._replace(old, tris, par, tags)
        ch.new_vertices = np.array([self._vid[m]])
        return m, ch

    def _delete_vertex(self, v: int) -> None:
        """Remove vertex v (in no cell any more): the last vertex takes its index."""
        last = self.nv - 1
        if v != last:
            cells, _ = self.star(last)
            for c in cells:
                self._cells[c][self._cells[c] == last] = v
            for a in (self._x, self._vid, self._locked, self._v2c):
                a[v] = a[last]
        self.nv -= 1

    def _vkey(self, a: int, b: int) -> tuple[int, int]:
        va, vb = int(self._vid[a]), int(self._vid[b])
        return (va, vb) if va < vb else (vb, va)

    def split_cell(self, c: int, point: Any, tol: float = 1e-9) -> tuple[int, Change]:
        """Insert ``point`` (strictly inside cell ``c``) as a vertex: one cell becomes three."""
        P = self._x[self._cells[c]]
        A = triangle_areas(P)
        p = np.asarray(point, dtype=float)
        lam = [triangle_areas(np.array([p, P[_NXT[i]], P[_PRV[i]]])) / A for i in range(3)]
        if min(lam) <= tol:
            raise ValueError(f"split_cell: the point is not inside the cell ({lam})")
        m = self._add_vertex(p)
        r = [int(v) for v in self._cells[c]]
        tris = [(r[0], r[1], m), (r[1], r[2], m), (r[2], r[0], m)]
        ch = self._replace([c], tris, [[int(self._cid[c])]] * 3)
        ch.new_vertices = np.array([self._vid[m]])
        return m, ch

    def flip_pair(self, a: int, b: int) -> tuple[int, int, int, int] | None:
        """(c1, c2, o1, o2) of a flippable edge {a, b} (free, interior, one material, convex)."""
        e = self.edge_cells(a, b)
        if e is None or e[0] < 0 or e[2] < 0:
            return None
        c1, j1, c2, j2 = e
        if self._ek[c1, j1] != FREE or self._mat[c1] != self._mat[c2]:
            return None
        o1, o2 = int(self._cells[c1, j1]), int(self._cells[c2, j2])
        P = self._x[[o1, a, o2, b]]
        if (triangle_areas(P[[0, 1, 2]]) <= 0) or (triangle_areas(P[[2, 3, 0]]) <= 0):
            return None
        return c1, c2, o1, o2

    def flip(self, a: int, b: int) -> Change:
        """Flip edge {a, b} to the other diagonal of its quadrilateral."""
        f = self.flip_pair(a, b)
        if f is None:
            raise ValueError(f"flip: edge ({a}, {b}) cannot be flipped")
        c1, c2, o1, o2 = f
        return self._replace([c1, c2], [(o1, a, o2), (o2, b, o1)])

    def move_vertex(self, v: int, p: Any, min_angle: float | None = None) -> Change | None:
        """Move vertex ``v`` to ``p`` unless a cell of its star would invert.

        With ``min_angle``, also unless the star's smallest angle would fall below
        min(min_angle, its smallest angle now).
        Topology is kept; the star's cells get new cids. Returns None (nothing changed) when
        the move is refused. Constraints are the caller's business (see
        :meth:`is_free_vertex`).
        """
        cells, _ = self.star(v)
        P = self._x[self._cells[cells]]
        Q = P.copy()
        Q[self._cells[cells] == v] = p
        if np.any(triangle_areas(Q) <= 1e-12 * np.abs(triangle_areas(P))):
            return None
        if min_angle is not None:
            now = float(triangle_min_angles(P).min())
            if float(triangle_min_angles(Q).min()) < min(min_angle, now):
                return None
        ov = triangles_overlap(Q, P)
        cids = [int(c) for c in self._cid[cells]]
        par = [[c for c, o in zip(cids, row, strict=True) if o] or cids for row in ov]
        self._x[v] = p
        ch = self._replace(cells, [tuple(int(u) for u in self._cells[c]) for c in cells], par)
        ch.moved_vertices = np.array([self._vid[v]])
        return ch

    # ---- checks -----------------------------------------------------------------------------
    def check(self) -> None:
        """Raise AssertionError unless the mesh is valid and conforming.

        Checks positive areas, every edge in one (boundary) or two cells, neighbour and tag
        symmetry, boundary tags exactly on boundary edges, vertex-to-cell pointers, unique ids.
        """
        nc, c = self.nc, self.cells
        _require(np.all(self.areas() > 0), "a cell is inverted or degenerate")
        nbr = _neighbours(c, self.nv)
        _require(np.array_equal(nbr, self.nbr), "neighbour arrays are stale")
        cc, j = np.nonzero(nbr >= 0)
        n = nbr[cc, j]
        k = np.argmax(self.nbr[n] == cc[:, None], axis=1)
        _require(np.array_equal(self.edge_kind[n, k], self.edge_kind[cc, j]), "tags not mirrored")
        _require(np.array_equal(self.edge_label[n, k], self.edge_label[cc, j]), "labels differ")
        _require(np.all((self.edge_kind == BOUNDARY) == (nbr < 0)), "boundary tags misplaced")
        v2c = self._v2c[: self.nv]
        _require(np.all((v2c >= 0) & (v2c < nc)), "a vertex has no cell")
        _require(np.all(np.any(c[v2c] == np.arange(self.nv)[:, None], axis=1)), "stale v2c")
        _require(len(np.unique(self.cid)) == nc and len(np.unique(self.vid)) == self.nv,
                 "ids are not unique")
        used = np.zeros(self.nv, dtype=bool)
        used[c.ravel()] = True
        _require(used.all(), "an orphan vertex")
