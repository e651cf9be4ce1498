"""Geometry helpers, constraint kinds and the change record of the remeshing core."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["BOUNDARY", "CRACK", "FREE", "Change", "rectangle_sides", "triangle_areas",
           "triangle_diameters", "triangle_inscribed_diameters", "triangle_min_angles",
           "triangles_overlap"]

FREE, BOUNDARY, CRACK = 0, 1, 2
_NXT = (1, 2, 0)
_PRV = (2, 0, 1)


def _empty() -> np.ndarray:
    return np.zeros(0, dtype=np.int64)


@dataclass
class Change:
    """What an edit changed, for callers that keep data by cid or vid.

    Attributes:
        removed: cids of the cells that no longer exist.
        added: cids of the new cells (their parents are recorded in the mesh).
        new_vertices: vids of the vertices created.
        moved_vertices: vids of existing vertices that moved.
    """

    removed: np.ndarray = field(default_factory=_empty)
    added: np.ndarray = field(default_factory=_empty)
    new_vertices: np.ndarray = field(default_factory=_empty)
    moved_vertices: np.ndarray = field(default_factory=_empty)

    @staticmethod
    def combine(changes: Iterable[Change]) -> Change:
        """The net change of a sequence of edits (cids and vids are never reused)."""
        changes = list(changes)
        if not changes:
            return Change()
        cat = lambda name: np.unique(np.concatenate(  # noqa: E731
            [np.asarray(getattr(c, name), dtype=np.int64) for c in changes]))
        rem, add, new_v, moved = cat("removed"), cat("added"), cat("new_vertices"), \
            cat("moved_vertices")
        return Change(np.setdiff1d(rem, add), np.setdiff1d(add, rem), new_v,
                      np.setdiff1d(moved, new_v))

    def merge(self, other: Change) -> Change:
        """The net change of ``self`` followed by ``other`` (cells born and gone cancel)."""
        born_and_gone = np.intersect1d(self.added, other.removed)
        removed = np.union1d(self.removed, np.setdiff1d(other.removed, born_and_gone))
        added = np.union1d(np.setdiff1d(self.added, born_and_gone), other.added)
        new_v = np.union1d(self.new_vertices, other.new_vertices)
        moved = np.setdiff1d(np.union1d(self.moved_vertices, other.moved_vertices), new_v)
        return Change(removed, added, new_v, moved)


def _grow(a: np.ndarray, n: int) -> np.ndarray:
    """``a`` with room for ``n`` rows (doubling, so appends are amortised O(1))."""
    if n <= len(a):
        return a
    out = np.zeros((max(n, 2 * len(a), 16),) + a.shape[1:], dtype=a.dtype)
    out[: len(a)] = a
    return out


def triangle_areas(P: np.ndarray) -> np.ndarray:
    """Signed areas of triangles ``P`` (..., 3, 2), counter-clockwise positive."""
    u = P[..., 1, :] - P[..., 0, :]
    v = P[..., 2, :] - P[..., 0, :]
    return 0.5 * (u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0])


def triangle_min_angles(P: np.ndarray) -> np.ndarray:
    """Smallest interior angle (degrees) of triangles ``P`` (..., 3, 2)."""
    out = np.full(P.shape[:-2], 180.0)
    for i in range(3):
        u = P[..., _NXT[i], :] - P[..., i, :]
        v = P[..., _PRV[i], :] - P[..., i, :]
        cross = np.abs(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0])
        ang = np.degrees(np.arctan2(cross, np.sum(u * v, axis=-1)))  # accurate for slivers
        out = np.minimum(out, ang)
    return out


def triangle_diameters(P: np.ndarray) -> np.ndarray:
    """Longest edge of triangles ``P`` (..., 3, 2)."""
    e = P[..., [1, 2, 0], :] - P
    return np.sqrt(np.max(np.sum(e * e, axis=-1), axis=-1))


def triangle_inscribed_diameters(P: np.ndarray) -> np.ndarray:
    """Inscribed-circle diameter 4 |area| / perimeter of triangles ``P`` (..., 3, 2).

    The length the explicit time step follows (:func:`~fenics_rockfrac.dgsystem.stability_limit`).
    """
    e = P[..., [1, 2, 0], :] - P
    per = np.sum(np.sqrt(np.sum(e * e, axis=-1)), axis=-1)
    return 4.0 * np.abs(triangle_areas(P)) / np.where(per > 0, per, 1.0)


def triangles_overlap(S: np.ndarray, T: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """Whether triangles S (k, 3, 2) and T (m, 3, 2) (CCW) overlap with positive area (k, m).

    Separating axes: two convex polygons are disjoint (or only touch) iff an edge line of one
    has the whole other polygon on its closed outer side.
    """
    sep = np.zeros((len(S), len(T)), dtype=bool)
    for A, B, swap in ((S, T, False), (T, S, True)):
        scale = np.max(np.ptp(A, axis=1), axis=1) ** 2  # (n,)
        for i in range(3):
            a, e = A[:, i], A[:, (i + 1) % 3] - A[:, i]  # (n, 2)
            r = B[None, :, :, :] - a[:, None, None, :]  # (n, o, 3, 2)
            side = e[:, None, None, 0] * r[..., 1] - e[:, None, None, 1] * r[..., 0]
            out = np.all(side <= tol * scale[:, None, None], axis=2)  # (n, o)
            sep |= out.T if swap else out
    return ~sep


def _neighbours(cells: np.ndarray, nv: int) -> np.ndarray:
    """Neighbour across each edge (opposite local vertex j), -1 on the boundary."""
    nc = len(cells)
    a = cells[:, [1, 2, 0]].ravel()
    b = cells[:, [2, 0, 1]].ravel()
    key = np.minimum(a, b) * nv + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = ks[1:] == ks[:-1]
    if np.any(same[1:] & same[:-1]):
        raise ValueError("TriMesh: an edge is shared by more than two cells")
    nbr = np.full(3 * nc, -1, dtype=np.int64)
    i = np.flatnonzero(same)
    h1, h2 = order[i], order[i + 1]
    nbr[h1], nbr[h2] = h2 // 3, h1 // 3
    return nbr.reshape(nc, 3)


def rectangle_sides(x0: float, y0: float, x1: float, y1: float,
                    tol: float = 1e-12) -> Callable[[np.ndarray], np.ndarray]:
    """Boundary labels 1..4 = left, right, bottom, top of a rectangle (0 elsewhere)."""
    scale = tol * max(x1 - x0, y1 - y0)

    def label(ends: np.ndarray) -> np.ndarray:
        mid = ends.mean(axis=1)
        out = np.zeros(len(ends), dtype=np.int64)
        for k, (axis, val) in enumerate(((0, x0), (0, x1), (1, y0), (1, y1)), start=1):
            out[np.abs(mid[:, axis] - val) < scale] = k
        return out

    return label
