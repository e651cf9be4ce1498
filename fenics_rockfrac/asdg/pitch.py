"""Tent pitching on a triangle mesh (2D space x time).

Every vertex carries a time t_v (the advancing front is the piecewise-linear function with
these vertex values). A pitched vertex's time rises to

    t_new = min(target, min over triangles K of its patch, vertices w of K other than v, of
                t_w + R H_K),      R = safety / c_max,

with H_K the smallest altitude of K. The front then satisfies the cone condition |grad t| <= R
on every triangle, for every triangulation: if |t_i - t_j| <= R H_K for all vertex pairs of K,
the affine front on K has gradient sum_i (t_i - t_0) grad(phi_i), whose largest norm over that
hexagon of differences is R H_K max_i |grad phi_i| = R. Raising v to t_new > t_v keeps that
invariant (t_new - t_w <= R H_K by the rule, and t_w - t_new < t_w - t_v <= R H_K), minimum or
not. A local minimum always rises, t_new >= t_v + min(target - t_v, R H_K), so the front
progresses; every vertex reaches the target (an output time or t_end) in finitely many steps,
and none ever passes it.

A ``max_height`` (a load's period over the steps it needs, set by the method) caps the rise
as well: t_new <= t_v + max_height only lowers t_new, so the cone condition still holds.

A batch is a maximal independent set (taken in time order) of the vertices that can rise by at
least half of their full causal step R min_K H_K (or reach the target); it contains the lowest
vertex, so every batch progresses. The tent at v is one spacetime tetrahedron per triangle
(v, a, b) of its patch: (v, t_v), (a, t_a), (b, t_b), (v, t_new). Two tents are independent
when their patches share no triangle, i.e. when their vertices are not neighbours.

How it would run on several ranks (not built: aSDG is serial). Partition the *vertices*
(e.g. the vertices owned by a rank in DOLFINx's cell partition, each shared vertex to one
owner) and give each rank its owned vertices' patches plus one ring of ghost triangles. A
tent at v reads the traces of its patch's triangles and the times of v's neighbours, and
writes the traces of its patch and t_v; so a tent whose patch lies inside a rank's owned
triangles needs nothing from elsewhere, and two tents on different ranks are independent
exactly when their patches do not touch (the same rule as within a batch). Each rank then
pitches its interior vertices asynchronously, with no global batch: a vertex whose patch
touches another rank's (an interface vertex) may pitch only when its causal rule, evaluated
with the neighbours' times as last received, allows it, and after it is pitched its new time
and the traces of the triangles shared with the neighbour rank are sent (one message per
neighbour rank and pitch round, non-blocking). The pairwise rule t_new <= t_w + R H_K stays
safe with stale neighbour times, since a neighbour's time only rises: a stale t_w is a
lower bound, so the rule is conservative, never wrong. To keep two ranks from pitching
adjacent interface vertices at once, interface vertices take turns by a colouring of the
rank graph (a rank pitches its interface vertices only in its colour's round), or a vertex
defers to the neighbour of lower global index. Output times stay global synchronisation
points (every vertex stops at the target), which is where energies, probes and the crack
checks are reduced, as in the serial code. Load balance follows element solves, not cells:
the weight of a vertex is its patch size times its expected number of pitches, about
t_end c_max / (safety min_K H_K) over its patch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Batch", "TentPitcher", "front_gradient", "min_altitude"]


def min_altitude(x: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Smallest altitude of each triangle: 2 |K| / longest edge."""
    a, b, c = x[cells[:, 0]], x[cells[:, 1]], x[cells[:, 2]]
    area2 = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    longest = np.max([np.linalg.norm(b - c, axis=1), np.linalg.norm(c - a, axis=1),
                      np.linalg.norm(a - b, axis=1)], axis=0)
    return area2 / longest


def front_gradient(x: np.ndarray, cells: np.ndarray, tv: np.ndarray) -> np.ndarray:
    """|grad t| of the affine front over each triangle, vertex times tv (ncells, 3)."""
    a, b, c = x[cells[:, 0]], x[cells[:, 1]], x[cells[:, 2]]
    J = np.stack([b - a, c - a], axis=2)  # (n, 2, 2): columns edge vectors
    dt = np.stack([tv[:, 1] - tv[:, 0], tv[:, 2] - tv[:, 0]], axis=1)
    g = np.linalg.solve(np.transpose(J, (0, 2, 1)), dt[:, :, None])[:, :, 0]
    return np.linalg.norm(g, axis=1)


@dataclass
class Batch:
    """Independent tents pitched together.

    Attributes:
        vertices: The pitched vertices.
        t_old: Their times before the pitch.
        t_new: Their times after.
    """

    vertices: np.ndarray
    t_old: np.ndarray
    t_new: np.ndarray


class TentPitcher:
    """The advancing front over a triangle mesh and the causal pitch of its local minima.

    Args:
        x: (nv, 2) vertex coordinates.
        cells: (nc, 3) vertex indices of the triangles.
        c_max: Fastest wave speed.
        safety: Fraction of the causal slope 1/c_max the front may take (0 < safety < 1).
        t0: Initial (flat) time.
        max_height: No tent taller than this (s; e.g. to resolve a load's period): a
            pitched vertex rises by at most this, on top of the causal rule.
    """

    def __init__(self, x: np.ndarray, cells: np.ndarray, c_max: float, safety: float = 0.9,
                 t0: float = 0.0, max_height: float = math.inf) -> None:
        if not 0.0 < safety < 1.0:
            raise ValueError(f"tent pitching safety = {safety:g}: use 0 < safety < 1")
        if not max_height > 0:
            raise ValueError(f"tent pitching: max_height = {max_height:g} s must be positive")
        self.max_height = float(max_height)
        if not (np.isfinite(c_max) and c_max > 0):
            raise ValueError(f"c_max = {c_max:g}: the fastest wave speed must be positive")
        self.x = np.asarray(x, dtype=float)[:, :2]
        self.cells = np.asarray(cells, dtype=np.int64)
        self.nv = self.x.shape[0]
        self.slope = safety / c_max
        self.t = np.full(self.nv, float(t0))
        self.H = min_altitude(self.x, self.cells)
        if np.any(self.H <= 0):
            raise ValueError("tent pitching: the mesh has degenerate triangles")
        c = self.cells
        e = np.concatenate([c[:, [0, 1]], c[:, [1, 2]], c[:, [2, 0]]])
        self.edges = np.unique(np.sort(e, axis=1), axis=0)
        # corners (v, w, K): one row per ordered pair of distinct vertices of a triangle
        pairs = [(i, j) for i in range(3) for j in range(3) if i != j]
        self._cv = np.concatenate([c[:, i] for i, _ in pairs])
        self._cw = np.concatenate([c[:, j] for _, j in pairs])
        self._cH = np.tile(self.H, len(pairs))
        self.full_step = np.full(self.nv, np.inf)  # R min over the patch of H_K
        np.minimum.at(self.full_step, self._cv, self.slope * self._cH)
        self.full_step = np.minimum(self.full_step, self.max_height)
        # vertex -> (cell, local index) of its patch
        order = np.argsort(c.ravel(), kind="stable")
        self.patch_ptr = np.searchsorted(c.ravel()[order], np.arange(self.nv + 1))
        self.patch_cell = order // 3
        self.patch_local = order % 3
        self.tents = 0

    def pitch(self, target: float) -> Batch | None:
        """Pitch a batch of independent tents toward ``target``; None when the front is there.

        Candidates are the vertices below the target that can rise by at least half of their
        own full causal step R min_K H_K (or reach the target); every local minimum is one.
        The batch is a maximal independent set of candidates, taken greedily in (time, index)
        order, so the lowest vertex is always in it: every batch progresses.
        """
        t = self.t
        below = t < target
        if not below.any():
            return None
        tn = np.minimum(float(target), t + self.max_height)
        np.minimum.at(tn, self._cv, t[self._cw] + self.slope * self._cH)
        gain = tn - t
        cand = below & ((gain >= 0.5 * self.full_step) | (tn == target))
        rank = np.empty(self.nv, dtype=np.int64)
        rank[np.lexsort((np.arange(self.nv), t))] = np.arange(self.nv)
        i, j = self.edges[:, 0], self.edges[:, 1]
        chosen = np.zeros(self.nv, dtype=bool)
        alive = cand.copy()
        while alive.any():
            both = alive[i] & alive[j]
            low = alive.copy()
            low[np.where(rank[i] < rank[j], j, i)[both]] = False
            chosen |= low
            alive &= ~low
            alive[j[low[i]]] = False
            alive[i[low[j]]] = False
        verts = np.flatnonzero(chosen)
        return Batch(verts, t[verts].copy(), tn[verts])

    def commit(self, batch: Batch) -> None:
        """Advance the front by a pitched batch (after its tents were solved)."""
        self.t[batch.vertices] = batch.t_new
        self.tents += batch.vertices.size

    def patch(self, v: int) -> tuple[np.ndarray, np.ndarray]:
        """Cells of the patch of v and v's local index in each."""
        s = slice(self.patch_ptr[v], self.patch_ptr[v + 1])
        return self.patch_cell[s], self.patch_local[s]
