"""A straight crack segment made a chain of mesh edges: vertices exactly on the ray.

From a vertex, the ray is walked through the triangles it crosses. At each crossing with an
edge a vertex is put on the ray: a nearby free vertex is moved onto it (its projection), a
nearby boundary vertex slides along its straight boundary onto it, or the edge is split at
the crossing itself. The chain ends at the requested length (a vertex inside a triangle, or on
an edge), at the boundary, or on another crack (a coalescence: the crossing crack edge is split
there). Every new crack edge joins two vertices that lie on the ray to round-off (vertices
already on it within ``join_tol`` are used as they are), except a join of a crack vertex within
``join_angle`` or ``join_dist``, or one of the acute rules (all off by default), which the
result reports.

The acute rules. A ray crossing a crack edge at an angle below ``acute_deg`` ends at the
crossed edge's end nearest the crossing that lies ahead, rather than splitting the edge: the
split would make a junction next to an existing crack vertex (a tiny crack edge, and cells as
small beside it) with a wedge of that angle at it. A ray passing a crack or fixed boundary
vertex ahead of the chain within ``acute_gap`` (distance from the ray) is joined there: every
cell between the ray and that vertex, which cannot move, would be about the gap thin. Either
join is a coalescence (or, at the boundary, the chain's end) bending the chain's last edge by
the vertex's offset, which ``max_offset`` reports. A segment that would end within
``acute_gap`` short of a crack or boundary edge (or ending at a crossing that close to one)
goes on to it, and one ending that close to
a crack or fixed boundary vertex ends there (a tip left that close would be as thin a gap).
A chain ending
on a crack or boundary edge within ``end_join`` of a vertex of that edge that no sliver pass can
remove (a crack end, bend or junction, a corner) ends at that vertex: the edge between the
crossing and it would be that short, and bound every cell at it to that inscribed diameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fenics_rockfrac.remesh.mesh import BOUNDARY, CRACK, FREE, Change, TriMesh

__all__ = ["SegmentResult", "insert_segment"]

_NXT = (1, 2, 0)
_PRV = (2, 0, 1)


@dataclass
class SegmentResult:
    """The chain of crack edges made by :func:`insert_segment`.

    Attributes:
        vertices: Vertex indices along the chain, the start first.
        edges: The new crack edges (pairs of vertex indices), in order from the start.
        length: Distance along the ray of the last vertex.
        stop: "length", "boundary" or "coalescence" (or "blocked": the ray leaves the
            domain at the start vertex).
        joined: Crack id met at a coalescence (None otherwise).
        moved: vids of existing vertices moved onto the ray.
        max_offset: Largest distance of a chain vertex from the ray (round-off unless a
            ``join_angle`` join happened).
        change: The net change of the cells and vertices.
    """

    vertices: list[int]
    edges: list[tuple[int, int]] = field(default_factory=list)
    length: float = 0.0
    stop: str = "length"
    joined: int | None = None
    moved: list[int] = field(default_factory=list)
    max_offset: float = 0.0
    change: Change = field(default_factory=Change)


@dataclass
class _Ray:
    P0: np.ndarray
    d: np.ndarray

    def side(self, p: np.ndarray) -> float:
        """Signed distance of p from the ray's line (positive on the left)."""
        r = p - self.P0
        return float(self.d[0] * r[1] - self.d[1] * r[0])

    def along(self, p: np.ndarray) -> float:
        return float((p - self.P0) @ self.d)

    def at(self, s: float) -> np.ndarray:
        return self.P0 + s * self.d


@dataclass
class _Opts:
    length: float
    crack_id: int
    snap: float
    end_snap: float
    join_tol: float
    join_angle: float
    floor: float
    min_edge: float = 0.0
    join_dist: float = 0.0
    acute_deg: float = 0.0
    acute_gap: float = 0.0
    end_join: float = 0.0

    def end_tol(self, h: float) -> float:
        """How far short of the requested end a chain vertex may end it (local edge h)."""
        return max(self.end_snap * h, self.min_edge, 1e-9 * h)


def _direction(direction: Any) -> np.ndarray:
    d = (np.array([math.cos(direction), math.sin(direction)]) if np.ndim(direction) == 0
         else np.asarray(direction, dtype=float))
    return d / np.linalg.norm(d)


def _leave(mesh: TriMesh, v: int, ray: _Ray, join_tol: float) -> tuple[str, int, int] | None:
    """How the ray leaves vertex v.

    ("edge", w, -1) along edge (v, w), ("cell", c, i) into cell c (v at local index i), or
    None (the ray leaves the domain).
    """
    cells, _ = mesh.star(v)
    x, C = mesh.x, mesh.cells
    xv = x[v]
    for c in cells:
        i = mesh.local(c, v)
        u, w = int(C[c, _NXT[i]]), int(C[c, _PRV[i]])
        for q in (u, w):
            dq = x[q] - xv
            if ray.along(x[q]) > ray.along(xv) and abs(ray.side(x[q])) <= join_tol * np.hypot(*dq):
                return "edge", q, -1
    for c in cells:
        i = mesh.local(c, v)
        u, w = int(C[c, _NXT[i]]), int(C[c, _PRV[i]])
        if ray.side(x[u]) < 0 < ray.side(x[w]):
            return "cell", c, i
    return None


def _arrival(mesh: TriMesh, q: int, prev: int) -> tuple[str | None, int | None]:
    """Whether reaching vertex q ends the chain: on the boundary or on another crack."""
    on_b, cons = mesh.vertex_constraints(q)
    if on_b:
        return "boundary", None
    for w, kind, lab in cons:
        if w != prev and kind == CRACK:
            return "coalescence", lab
    return None, None


def _slide_target(mesh: TriMesh, q: int, ray: _Ray) -> np.ndarray | None:
    """Where a boundary vertex q sliding along its boundary meets the ray, or None.

    Only on a straight stretch (two collinear edges of one side id), and only if the point
    lies well between q's boundary neighbours.
    """
    ring, _, closed = mesh.ring(q)
    if closed or mesh.locked[q]:
        return None
    on_b, cons = mesh.vertex_constraints(q)
    bnd = [(w, lab) for w, k, lab in cons if k == BOUNDARY]
    if len(cons) != 2 or len(bnd) != 2 or bnd[0][1] != bnd[1][1]:
        return None
    x = mesh.x
    a, b = x[bnd[0][0]], x[bnd[1][0]]
    e = b - a
    if abs(e[0] * (x[q][1] - a[1]) - e[1] * (x[q][0] - a[0])) > 1e-12 * float(e @ e):
        return None  # a corner
    den = float(ray.d[0] * e[1] - ray.d[1] * e[0])
    if abs(den) < 1e-3:
        return None  # the ray runs along the boundary
    r = a - ray.P0
    t = -float(ray.d[0] * r[1] - ray.d[1] * r[0]) / den
    if not 0.05 < t < 0.95:
        return None
    return a + t * e


def _near_vertex(mesh: TriMesh, q: int, v: int, ray: _Ray, o: _Opts, res: SegmentResult,
                 gap: float) -> bool:
    """Try to make vertex q (``gap`` from the crossing) the next chain vertex; True on success."""
    x = mesh.x
    h = float(np.hypot(*(x[q] - x[v])))
    if abs(ray.side(x[q])) <= o.join_tol * h:
        return True
    if mesh.is_free_vertex(q):
        if ray.along(x[q]) <= ray.along(x[v]) + 0.1 * h:
            return False  # its projection is not ahead of the chain
        if ray.along(x[q]) > o.length + o.end_snap * h:
            return False  # it would overshoot the end
        target: np.ndarray | None = ray.at(ray.along(x[q]))
    else:
        target = _slide_target(mesh, q, ray)
        if target is None:
            return _join_fixed(mesh, q, v, ray, o, gap)
        if ray.along(target) > o.length + o.end_snap * h:
            return False
    ch = mesh.move_vertex(q, target, o.floor)
    if ch is None:
        return False
    res.change = res.change.merge(ch)
    res.moved.append(int(mesh.vid[q]))
    return True


def _join_fixed(mesh: TriMesh, q: int, v: int, ray: _Ray, o: _Opts, gap: float) -> bool:
    """Whether crack or boundary vertex q, ``gap`` from the crossing, is joined as it is.

    Within ``join_angle`` seen from the start, or ahead of v with the crossing within
    ``join_dist`` of it: a crossing that close to a vertex that cannot move would leave a
    sliver beside it, and the ray, passing q that closely, would cut q's next fan edges as
    close to it (edges and cells of the size of the gap, however small, which later checks
    cut again). A q whose crack edge leads back to v (the far end of a crack edge at v, the
    ray a little off it) is a join too: along (v, q), a coalescence at v.
    """
    if (_arrival(mesh, q, v)[0] not in ("coalescence", "boundary")
            and mesh.edge_tag(v, q)[0] != CRACK):  # (v, q) on a crack: a join at v
        return False
    if _within_join_angle(mesh, q, ray, o):
        return True
    return gap <= o.join_dist and ray.along(mesh.x[q]) > ray.along(mesh.x[v])


def _within_join_angle(mesh: TriMesh, q: int, ray: _Ray, o: _Opts) -> bool:
    """Whether vertex q lies within ``join_angle`` of the ray, seen from its start.

    Seen from the start, so that what is bounded is the deviation of the whole segment.
    """
    if o.join_angle <= 0:
        return False
    dq = mesh.x[q] - ray.P0
    ang = math.degrees(math.atan2(abs(float(ray.d[0] * dq[1] - ray.d[1] * dq[0])),
                                  float(ray.d @ dq)))
    return ang <= o.join_angle


def _removable(mesh: TriMesh, q: int) -> bool:
    """Whether q lies on a straight run of one crack or boundary side (a sliver pass may remove it).

    Such a vertex is collapsed along its run by
    :func:`~fenics_rockfrac.remesh.remove_slivers` without any change of geometry; every other
    constrained vertex (a crack end, bend or junction, a corner, a vertex of the bore polygon)
    stays where it is for good.
    """
    from fenics_rockfrac.remesh.slivers import run_neighbours

    return run_neighbours(mesh, q) is not None


def _acute_join(mesh: TriMesh, v: int, u: int, w: int, t: float, kind: int, ray: _Ray,
                o: _Opts) -> int | None:
    """A vertex of the crossed edge (u, w) the chain joins by the acute rules, or None.

    (Module docstring.) Only vertices ahead of v; the one nearer the crossing first.
    """
    x = mesh.x
    ahead = [q for q in ((u, w) if t < 0.5 else (w, u)) if ray.along(x[q]) > ray.along(x[v])]
    if kind == CRACK and o.acute_deg > 0 and ahead:
        e = x[w] - x[u]
        sin = abs(float(ray.d[0] * e[1] - ray.d[1] * e[0])) / float(np.hypot(*e))
        if sin < math.sin(math.radians(o.acute_deg)):
            return ahead[0]
    if o.end_join > 0 and kind in (CRACK, BOUNDARY) and ahead:
        L = float(np.hypot(*(x[w] - x[u])))
        q = ahead[0]
        gap = (t if q == u else 1.0 - t) * L
        if (gap <= o.end_join and not mesh.is_free_vertex(q)
                and _arrival(mesh, q, v)[0] in ("coalescence", "boundary")
                and not _removable(mesh, q)):
            return q
    if o.acute_gap > 0:
        for q in ahead:
            if (abs(ray.side(x[q])) <= o.acute_gap and not mesh.is_free_vertex(q)
                    and _arrival(mesh, q, v)[0] in ("coalescence", "boundary")
                    and _slide_target(mesh, q, ray) is None):
                return q
    return None


def _cross(mesh: TriMesh, v: int, c: int, i: int, ray: _Ray, o: _Opts,
           res: SegmentResult) -> int:
    """The next chain vertex where the ray leaves cell c = (v, u, w) through edge (u, w)."""
    x = mesh.x
    u, w = int(mesh.cells[c, _NXT[i]]), int(mesh.cells[c, _PRV[i]])
    fu, fw = ray.side(x[u]), ray.side(x[w])
    t = fu / (fu - fw)
    L = float(np.hypot(*(x[w] - x[u])))
    for q, near, gap in ((u, t < o.snap, t * L), (w, t > 1 - o.snap, (1 - t) * L)):
        if near and _near_vertex(mesh, q, v, ray, o, res, gap):
            return q
    kind = int(mesh.edge_kind[c, i])
    q_acute = _acute_join(mesh, v, u, w, t, kind, ray, o)
    if q_acute is not None:
        return q_acute
    tiny = 1e-9
    if t < tiny or t > 1 - tiny:  # only a constrained vertex off the ray can get here
        q = u if t < 0.5 else w
        return q
    p_edge = x[u] + t * (x[w] - x[u])
    point = ray.at(ray.along(p_edge)) if kind == FREE else p_edge
    m, ch = mesh.split_edge(u, w, point)
    res.change = res.change.merge(ch)
    return m


def _end_near_fixed(mesh: TriMesh, v: int, c: int, i: int, ray: _Ray, o: _Opts,
                    s_hit: float) -> int | None:
    """Where an end in cell c = (v, u, w) within ``acute_gap`` of what cannot move goes.

    -1: on to the crossing of the exit edge (u, w), a crack or boundary edge that little
    beyond the end; a vertex u or w (a crack or fixed boundary vertex) that close to the end,
    ahead of v: the end joins it; None: the end stays where it is. A tip left that close to
    a crack or the boundary would leave cells about the gap thin between them.
    """
    if o.acute_gap <= 0:
        return None
    if mesh.edge_kind[c, i] != FREE and s_hit - o.length <= o.acute_gap:
        return -1
    x, E = mesh.x, ray.at(o.length)
    for q in (int(mesh.cells[c, _NXT[i]]), int(mesh.cells[c, _PRV[i]])):
        if (float(np.hypot(*(x[q] - E))) <= o.acute_gap and ray.along(x[q]) > ray.along(x[v])
                and not mesh.is_free_vertex(q)
                and _arrival(mesh, q, v)[0] in ("coalescence", "boundary")):
            return q
    return None


def _gap_ahead(mesh: TriMesh, v: int, ray: _Ray, o: _Opts) -> tuple[int, int] | None:
    """The crack or boundary edge (cell, local index) the ray meets just beyond the end v.

    With v within ``acute_gap`` of the edge's line, else None: a tip left that close to what
    cannot move would leave cells about that thin.
    """
    if o.acute_gap <= 0:
        return None
    how = _leave(mesh, v, ray, o.join_tol)
    if how is None or how[0] != "cell":
        return None
    _, c, i = how
    if mesh.edge_kind[c, i] == FREE:
        return None
    x = mesh.x
    u, w = int(mesh.cells[c, _NXT[i]]), int(mesh.cells[c, _PRV[i]])
    e, r = x[w] - x[u], x[v] - x[u]
    dist = abs(float(e[0] * r[1] - e[1] * r[0])) / float(np.hypot(*e))  # v from its line
    return (c, i) if dist <= o.acute_gap else None


def _end_in_cell(mesh: TriMesh, c: int, E: np.ndarray, res: SegmentResult) -> int:
    """The end point E as a vertex in cell c, without a degenerate cell.

    The cell is split in three, or, with E within round-off of one of its edges, that edge is
    split at E.
    """
    P = mesh.x[mesh.cells[c]]

    def cross(a: np.ndarray, b: np.ndarray) -> float:
        return float(a[0] * b[1] - a[1] * b[0])

    area = cross(P[1] - P[0], P[2] - P[0])
    lam = [cross(P[(i + 2) % 3] - P[(i + 1) % 3], E - P[(i + 1) % 3]) / area for i in range(3)]
    i = int(np.argmin(lam))
    if lam[i] > 1e-9:
        m, ch = mesh.split_cell(c, E)
    else:
        m, ch = mesh.split_edge(int(mesh.cells[c, (i + 1) % 3]), int(mesh.cells[c, (i + 2) % 3]),
                                E)
    res.change = res.change.merge(ch)
    return m


def _step(mesh: TriMesh, v: int, ray: _Ray, o: _Opts, res: SegmentResult) -> tuple[int, bool]:
    """Advance the chain by one edge from v; returns the new vertex and whether it ends."""
    x = mesh.x
    how = _leave(mesh, v, ray, o.join_tol)
    if how is None:
        res.stop = "blocked" if v == res.vertices[0] else "boundary"
        return v, True
    kind, a, b = how
    if kind == "edge":
        k, lab = mesh.edge_tag(v, a)
        if k == CRACK:  # the ray runs along an existing crack
            res.stop, res.joined = "coalescence", lab
            return v, True
        if k == BOUNDARY:  # the ray runs along the boundary: a crack must be interior
            res.stop = "boundary"
            return v, True
        h = float(np.hypot(*(x[a] - x[v])))
        sw = ray.along(x[a])
        if o.length < sw - o.end_tol(h):
            q, ch = mesh.split_edge(v, a, ray.at(o.length))
            res.change = res.change.merge(ch)
            return q, True
        return a, sw >= o.length - o.end_tol(h)
    c, i = a, b
    u, w = int(mesh.cells[c, _NXT[i]]), int(mesh.cells[c, _PRV[i]])
    h = float(np.hypot(*(x[w] - x[u])))
    fu, fw = ray.side(x[u]), ray.side(x[w])
    s_hit = ray.along(x[u] + fu / (fu - fw) * (x[w] - x[u]))
    if o.length < s_hit - o.end_tol(h):
        near = _end_near_fixed(mesh, v, c, i, ray, o, s_hit)
        if near is None:
            return _end_in_cell(mesh, c, ray.at(o.length), res), True
        if near >= 0:
            return near, True
    q = _cross(mesh, v, c, i, ray, o, res)
    # where the chain vertex really is (a vertex moved onto the ray sits off the crossing)
    return q, ray.along(mesh.x[q]) >= o.length - o.end_tol(h)


def insert_segment(mesh: TriMesh, start: int, direction: Any, length: float, crack_id: int,
                   *, snap: float = 0.25, end_snap: float = 0.2, join_tol: float = 1e-12,
                   join_angle: float = 0.0, min_angle_floor: float = 20.0,
                   min_edge: float = 0.0, join_dist: float = 0.0, acute_deg: float = 0.0,
                   acute_gap: float = 0.0, end_join: float = 0.0) -> SegmentResult:
    """Make the segment from vertex ``start`` along ``direction`` a chain of crack edges.

    Args:
        mesh: The mesh (modified in place).
        start: Vertex index the segment starts from (e.g. a crack tip).
        direction: An angle (radians) or a 2-vector.
        length: Requested length.
        crack_id: Label of the new crack edges.
        snap: A crossing within ``snap`` (fraction of the crossed edge) of one of its vertices
            moves that vertex onto the ray (free vertices: to their projection; boundary
            vertices: along the boundary) instead of splitting the edge, if the move keeps its
            cells valid and their smallest angle >= min(``min_angle_floor``, now).
        end_snap: The chain ends at a crossing (or an existing vertex) within ``end_snap``
            (fraction of the local edge length) of the requested end, rather than leaving a
            short last edge; 0 gives the exact length.
        join_tol: A vertex closer to the ray than ``join_tol`` times the local edge length is
            on the ray (used as it is).
        join_angle: A crack (or fixed boundary) vertex near a crossing, seen from ``start``
            within this angle (degrees) of the ray, is joined as it is (coalescence, or the
            chain ends on the boundary there); 0 (default) never.
        min_angle_floor: Quality floor for the vertex moves (degrees).
        min_edge: Like ``end_snap``, as a length: the chain ends at a crossing within
            ``min_edge`` of the requested end (so no last edge is shorter, on any mesh).
        join_dist: Like ``join_angle``, as a length: a crack (or fixed boundary) vertex ahead
            of the chain, within ``join_dist`` of a crossing, is joined as it is (so its offset
            from the ray, in ``max_offset``, is below ``join_dist`` too); 0 (default) never.
            So the ray splits no edge closer than ``join_dist`` to such a vertex, however
            fine the mesh around it (a join angle seen from a start close to the vertex
            allows a large offset).
        acute_deg: A crack edge crossed at an angle below this (degrees) is not split: the
            chain ends at its end nearest the crossing ahead of the chain (a coalescence);
            0 (default) never. See the module docstring.
        acute_gap: A crack (or fixed boundary) vertex of a crossed edge, ahead of the chain
            and within this distance of the ray, is joined as it is, and an end within it of
            a crack or boundary edge ahead, or of such a vertex, goes there; 0 (default)
            never.
        end_join: A ray ending on a crack or boundary edge (a coalescence, or the boundary)
            within this distance of a vertex of that edge that no sliver pass can remove (a
            crack end, bend or junction, a corner: not a vertex on a straight run) ends at
            that vertex instead: the edge left between the two would be that short, and no
            cell at an edge of length L between two vertices that cannot move has an
            inscribed diameter above L; 0 (default) never.

    Returns:
        The chain; the mesh then has the new crack edges tagged ``crack_id``.
    """
    ray = _Ray(mesh.x[start].copy(), _direction(direction))
    o = _Opts(float(length), int(crack_id), snap, end_snap, join_tol, join_angle,
              min_angle_floor, float(min_edge), float(join_dist), float(acute_deg),
              float(acute_gap), float(end_join))
    res = SegmentResult(vertices=[start])
    v = start
    force: tuple[int, int] | None = None
    forced = False
    while True:
        if force is not None:  # on to the crack or boundary edge just ahead of the end
            q, done = _cross(mesh, v, force[0], force[1], ray, o, res), True
            force, forced = None, True
        else:
            q, done = _step(mesh, v, ray, o, res)
        if q == v:
            break
        tag, owner = mesh.edge_tag(v, q)
        if tag == CRACK:  # reached along an edge of a crack: a join; never take its edges over
            res.stop, res.joined = "coalescence", owner
            break
        if tag == BOUNDARY:
            res.stop = "boundary"
            break
        mesh.set_edge_tag(v, q, CRACK, o.crack_id)
        res.edges.append((v, q))
        res.vertices.append(q)
        stop, lab = _arrival(mesh, q, v)
        v = q
        if stop is not None:
            res.stop, res.joined = stop, lab
            break
        if done:
            force = None if forced else _gap_ahead(mesh, v, ray, o)
            if force is not None:
                continue
            res.stop = "length"
            break
    x = mesh.x[res.vertices]
    res.length = ray.along(x[-1]) if len(x) else 0.0
    res.max_offset = float(np.max(np.abs((x - ray.P0) @ np.array([-ray.d[1], ray.d[0]]))))
    return res
