"""Sliver removal: flips and edge collapses that may remove crack and boundary vertices.

A crack segment that crosses an edge close to a vertex that cannot move (a vertex of another
crack, a corner, a boundary vertex), or two cracks crossing at a small angle, leave cells with a
tiny inscribed diameter, and the explicit time step of the whole run follows the smallest one.
:func:`~fenics_rockfrac.remesh.repair` never moves a crack or boundary vertex and
:func:`~fenics_rockfrac.remesh.coarsen` only removes free ones, so a sliver whose vertices all
lie on cracks or on the boundary stays. :func:`remove_slivers` works on every cell whose
inscribed diameter is below ``aim``; for each, the best of these edits (by the smallest
inscribed diameter of the cells it makes) is applied:

- a flip of a free interior edge of the cell;
- a collapse of an edge (v, w) of v's star onto w, removing v, where v is

  * free (interior, unlocked, only free edges, one material around it): w any neighbour; or
  * on a **straight run**: exactly two constrained edges at v, both of one crack (same label)
    or both of one boundary side, collinear with v between their far ends a and w (to
    round-off), v unlocked and not kept; w is then one of the two run neighbours.

A run collapse replaces the edges (a, v) and (v, w) by the edge (a, w). Since v lay on the
segment a-w, the union of the new crack (boundary) edges is the same point set as before: the
crack and the domain keep their geometry exactly, a straight run stays straight, and no vertex
moves. So every crack vertex is still on the segment it was inserted on, and the cells of each
side of a crack still cover exactly that side (the state's transfer never mixes the two faces).
Crack ends, branch and junction vertices (one, or more than two, constrained edges, or edges of
different labels), corners (two boundary edges not collinear, or of two sides), vertices where
materials meet, locked vertices and the ``keep`` vertices (e.g. active tips) are never removed.

An edit is accepted only if every cell it makes is valid, its smallest inscribed diameter
exceeds that of the cells it removes by ``_GAIN`` (so the passes end), and its smallest angle
is not below min(``min_angle_floor``, the removed cells' smallest angle). A merge of two crack
edges is recorded in ``TriMesh.edge_merged`` so that
:func:`~fenics_rockfrac.remesh.transfer_facet_fields` gives the merged edge the length-weighted
L2 projection of the facet fields of the two; the cells get parents by overlap, so
:func:`~fenics_rockfrac.remesh.transfer` projects the DG state conservatively onto them.

Where no such edit helps (e.g. a crack tip, which cannot be removed, at a distance delta from
another crack's straight run: every cell between them has an inscribed diameter of about
delta) the sliver stays; the crack network counts it (``limits_hit["sliver"]``).

Such a sliver is tried again at every later call, and most of a crack run's tries are these
(88 % on the rectangle at h = 5 mm at 60 us). An
:class:`~fenics_rockfrac.remesh.quality.EditMemo` of cells remembers the cells whose try found
no edit and skips them while nothing their try reads has changed: a try of cell c reads the
cells around c's vertices and around their neighbours, so it depends only on the cells,
coordinates, locks, edge tags and kept flags within two rings of c's vertices. Every edit,
and at the next call every difference from the mesh the memo last saw, forgets the failures
within two rings of what changed. A skipped try is one that would have failed again, so a
run with the memo makes exactly the edits of a run without it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from fenics_rockfrac.remesh.mesh import (
    BOUNDARY,
    CRACK,
    Change,
    TriMesh,
    triangle_areas,
    triangle_inscribed_diameters,
    triangle_min_angles,
)
from fenics_rockfrac.remesh.quality import EditMemo, _free_star, after_delete

__all__ = ["SLIVER_AIM", "remove_slivers", "run_neighbours"]

# cells with an inscribed diameter below SLIVER_AIM h_tip are worked on: four times the
# study's bound of 0.05 h_tip, so that cells are lifted well clear of it, yet below the 0.29
# h_tip of an equilateral tip cell (refinement's well-shaped cells are left alone)
SLIVER_AIM = 0.2
# an edit must raise the smallest inscribed diameter of the cells it changes by this factor:
# every accepted edit then makes real progress, and the passes end (a flat cell next to a
# vertex that cannot move keeps its height however long its base; such edits do nothing)
_GAIN = 1.05
# two run edges are collinear when the cross product of their directions is below this
# fraction of their lengths' product (round-off of vertices put exactly on one ray)
_COLLINEAR = 1e-10
# degrees: round-off in the smallest angle (a wedge's angle at a junction is the same after a
# collapse along one of its cracks; computed again it may differ in the last bits)
_ANGLE_TOL = 1e-9
# passes over the cells below the aim (each pass re-selects them; few are ever needed)
_PASSES = 6


@dataclass
class _Edit:
    """A candidate edit: its kind, its vertices, and the quality of the cells it makes."""

    score: float  # smallest inscribed diameter of the new cells
    kind: str  # "flip" or "collapse"
    v: int
    w: int
    run: tuple[int, int, int] | None = None  # (other run neighbour a, kind, label)


def run_neighbours(mesh: TriMesh, v: int) -> tuple[int, int, int, int] | None:
    """(a, b, kind, label) if v lies on a straight run between a and b, else None.

    A straight run: exactly two constrained edges at v, (v, a) and (v, b), both crack edges of
    one label (v interior) or both boundary edges of one side, collinear with v strictly
    between a and b, one material around v, v unlocked.
    """
    if mesh.locked[v]:
        return None
    on_b, cons = mesh.vertex_constraints(v)
    if len(cons) != 2:
        return None
    (a, ka, la), (b, kb, lb) = cons
    if ka != kb or la != lb or ka not in (CRACK, BOUNDARY) or on_b != (ka == BOUNDARY):
        return None
    cells, _ = mesh.star(v)
    if len(set(mesh.mat[cells].tolist())) != 1:
        return None
    x = mesh.x
    e, r = x[b] - x[a], x[v] - x[a]
    ee = float(e @ e)
    if abs(float(e[0] * r[1] - e[1] * r[0])) > _COLLINEAR * ee or not 0 < float(r @ e) < ee:
        return None
    return int(a), int(b), int(ka), int(la)


def _accept(old: np.ndarray, new: np.ndarray, floor: float) -> float | None:
    """The new cells' smallest inscribed diameter if they may replace the old, else None."""
    A = triangle_areas(new)
    scale = float(np.max(np.ptp(old, axis=1)) ** 2)
    if np.any(A <= 1e-12 * scale):
        return None
    d_old = float(triangle_inscribed_diameters(old).min())
    d_new = float(triangle_inscribed_diameters(new).min())
    if d_new <= _GAIN * d_old:  # (before the angles: most tries stop here)
        return None
    a_old = float(triangle_min_angles(old).min())
    a_new = float(triangle_min_angles(new).min())
    if a_new < min(floor, a_old) - _ANGLE_TOL:
        return None
    return d_new


def _flip_edit(mesh: TriMesh, c: int, j: int, floor: float) -> _Edit | None:
    """Flipping edge j of cell c, if it is free and the flip is acceptable."""
    a, b = int(mesh.cells[c, (j + 1) % 3]), int(mesh.cells[c, (j + 2) % 3])
    f = mesh.flip_pair(a, b)
    if f is None:
        return None
    c1, c2, o1, o2 = f
    x = mesh.x
    score = _accept(x[mesh.cells[[c1, c2]]], np.stack([x[[o1, a, o2]], x[[o2, b, o1]]]), floor)
    return None if score is None else _Edit(score, "flip", a, b)


def _collapse_cells(mesh: TriMesh, v: int, w: int) -> tuple[list[int], np.ndarray] | None:
    """The star of v and the cells a collapse of v onto w makes, if it keeps the topology.

    The link condition: v and w share as neighbours exactly the opposite vertices of the cells
    on the edge (v, w) (two inside, one on the boundary), so no edge is doubled.
    """
    ring_v, cells, _ = mesh.ring(v)
    C = mesh.cells[cells]
    on_vw = np.any(C == w, axis=1)
    opposite = {int(u) for row in C[on_vw] for u in row if u != v and u != w}
    ring_w, _, _ = mesh.ring(w)
    if not 1 <= on_vw.sum() <= 2 or (set(ring_v) & set(ring_w)) != opposite:
        return None
    keep = C[~on_vw]
    return cells, np.where(keep == v, w, keep)


def _collapse_edits(mesh: TriMesh, v: int, keep: set[int], floor: float) -> list[_Edit]:
    """The acceptable collapses of v (free onto any neighbour, or along its straight run)."""
    if int(mesh.vid[v]) in keep:
        return []
    run = run_neighbours(mesh, v)
    targets: list[tuple[int, tuple[int, int, int] | None]]
    if run is not None:
        a, b, kind, lab = run
        targets = [(b, (a, kind, lab)), (a, (b, kind, lab))]
    elif (star := _free_star(mesh, v)) is not None:  # the rule coarsening collapses by
        targets = [(int(w), None) for w in star[0]]
    else:
        return []
    out = []
    for w, r in targets:
        got = _collapse_cells(mesh, v, w)
        if got is None:
            continue
        cells, tris = got
        x = mesh.x
        score = _accept(x[mesh.cells[cells]], x[tris], floor)
        if score is not None:
            out.append(_Edit(score, "collapse", v, w, r))
    return out


def _apply(mesh: TriMesh, e: _Edit) -> tuple[Change, list[int]]:
    """Carry out a flip, or a collapse of e.v onto e.w (e.v removed, e.w's edge tags kept).

    Returns the change and the vertices (indices, after the edit) of the new cells.
    """
    if e.kind == "flip":
        f = mesh.flip_pair(e.v, e.w)
        assert f is not None
        return mesh.flip(e.v, e.w), [e.v, e.w, f[2], f[3]]
    v, w = e.v, e.w
    got = _collapse_cells(mesh, v, w)
    assert got is not None
    cells, tris = got
    touched = sorted({int(u) for t in tris for u in t})
    last = mesh.nv - 1
    tags = {}
    if e.run is not None:
        a, kind, lab = e.run
        tags[(min(a, w), max(a, w))] = (kind, lab)
        if kind == CRACK:  # the facet fields of the two edges go to the merged one
            mesh.edge_merged[mesh._vkey(a, w)] = (mesh._vkey(a, v), mesh._vkey(v, w))
    ch = mesh._replace(cells, [tuple(int(u) for u in t) for t in tris], None, tags)
    mesh._delete_vertex(v)
    return ch, after_delete(touched, v, last)


def _fix_cell(mesh: TriMesh, c: int, keep: set[int], floor: float
              ) -> tuple[Change, list[int]] | None:
    """The best acceptable edit of cell c, applied (:func:`_apply`); None where none is."""
    cands: list[_Edit] = []
    for j in range(3):
        f = _flip_edit(mesh, c, j, floor)
        if f is not None:
            cands.append(f)
    for v in (int(u) for u in mesh.cells[c]):
        cands += _collapse_edits(mesh, v, keep, floor)
    if not cands:
        return None
    return _apply(mesh, max(cands, key=lambda e: e.score))


def remove_slivers(mesh: TriMesh, h_tip: float, aim: float = SLIVER_AIM,
                   min_angle_floor: float = 20.0, region: np.ndarray | None = None,
                   keep: Iterable[int] = (), memo: EditMemo | None = None) -> Change:
    """Flip and collapse (module docstring) the cells with inscribed diameter < aim h_tip.

    Args:
        mesh: The mesh (modified in place; vertices are removed, so callers keep vertex data
            by vid).
        h_tip: The tip cell size the aim is relative to.
        aim: Cells below ``aim`` * ``h_tip`` are worked on, smallest first.
        min_angle_floor: An edit may lower the smallest angle of the cells it changes only
            while that stays >= this (degrees).
        region: Vertex indices; with it, only the cells touching them (default: all).
        keep: vids of vertices that must stay (e.g. the active crack tips).
        memo: An ``EditMemo("cell")``: the failures of earlier calls on this mesh (module
            docstring), updated; the edits are the same with it and without it.

    Returns:
        The net change.
    """
    kept = {int(k) for k in keep}
    if memo is not None:
        memo.start(mesh, (float(h_tip), float(aim), float(min_angle_floor)), kept)
    inreg: set[int] | None = None
    if region is not None:
        inreg = {int(u) for u in mesh.vid[np.asarray(region, dtype=np.int64)]}
    changes: list[Change] = []
    for _ in range(_PASSES):
        d = mesh.inscribed_diameters()
        bad = np.flatnonzero(d < aim * h_tip)
        if inreg is not None and len(bad):
            vids = mesh.vid[mesh.cells[bad]]
            bad = bad[np.isin(vids, list(inreg)).any(axis=1)]
        done = 0
        slots = bad[np.argsort(d[bad])]
        for slot, cid in zip(slots.tolist(), mesh.cid[slots].tolist(), strict=True):
            if memo is not None and memo.skip(cid):
                continue  # it failed, and nothing it reads has changed since
            # its slot at the pass's start, unless an earlier edit of the pass moved it
            c = slot if slot < mesh.nc and int(mesh.cid[slot]) == cid else int(
                mesh.slot_of_cid(np.array([cid]))[0])
            if c < 0:
                continue  # an earlier edit of this pass removed it
            got = _fix_cell(mesh, c, kept, min_angle_floor)
            if got is not None:
                changes.append(got[0])
                done += 1
                if memo is not None:
                    memo.edited(mesh, got[1])
            elif memo is not None:
                memo.failed.add(int(cid))
        if not done:
            break
    if memo is not None:
        memo.finish(mesh, kept)
    return Change.combine(changes)
