"""Probes read from the spacetime solution: every sample inside the tent that covers it.

A tent's solution is a P_p polynomial in (x, y, t) on each of its spacetime tetrahedra, so a
probe at x_p can be read at any time t_s, not only where the front is flat. Over the probe's
triangle K (the cell the recorder's :class:`~fenics_rockfrac.diagnostics.Probes` picks) the
front's height at x_p is

    h(x_p) = t_0 + lam_1 (t_1 - t_0) + lam_2 (t_2 - t_0),

with (lam_0, lam_1, lam_2) the barycentric coordinates of x_p in K and t_i the times of K's
vertices, in K's own vertex order. A tent pitched at vertex k of K adds the tetrahedron
between the front before it (h_bottom) and after it (h_top, t_k raised): it holds the samples
h_bottom < t_s <= h_top. Written this way the top of one tetrahedron and the bottom of the next
over K are the same floating-point number (same times, same order of operations), and a flat
front at T gives h = T exactly, so the half-open intervals partition the probe's time axis:
every sample is read once, and a sample at a flat front's time is read on the top facet of the
tent that completed the front over K, where the polynomial equals the stored trace (the
flat-front state) to round-off. The sample's reference coordinates in the tetrahedron are its
barycentric coordinates in (x, y, t); the value is the reference basis there times the
tetrahedron's nodal solution.

Both tent paths (compiled and NumPy) hand each chunk's solutions to :meth:`TentProbes.sample`
after the solve; only the tetrahedra over probe cells are read, and nothing of the solution
changes.
"""

from __future__ import annotations

import numpy as np

from fenics_rockfrac.asdg.kernels import tabulate_reference

__all__ = ["TentProbes"]


class TentProbes:
    """Samples of probe points at given times, taken from the tents as they are solved.

    Args:
        x: (nv, 2) vertex coordinates.
        cells: (nc, 3) triangles.
        p: Polynomial degree.
        points: (n, 2) probe coordinates.
        probe_cells: (n,) the cell each probe is read in.
        times: Sample times, ascending (all later than the front's time when built).

    Attributes:
        times: The sample times (:meth:`snap` may move them onto a flat front).
        values: (n_times, n, 5) samples (vx, vy, sxx, syy, sxy), NaN until read.
        taken: Samples already handed out by :meth:`take`.
    """

    def __init__(self, x: np.ndarray, cells: np.ndarray, p: int, points: np.ndarray,
                 probe_cells: np.ndarray, times: np.ndarray) -> None:
        self.p = p
        self.points = np.asarray(points, dtype=float).reshape(-1, 2)
        self.cell = np.asarray(probe_cells, dtype=np.int64).reshape(-1)
        self.times = np.array(times, dtype=float).reshape(-1)
        if np.any(np.diff(self.times) < 0):
            raise ValueError("probe sample times must be ascending")
        n = self.cell.size
        self.values = np.full((self.times.size, n, 5), np.nan)
        self.taken = 0
        # barycentric coordinates of each probe in its cell, in the cell's vertex order
        xc = np.asarray(x, dtype=float)[np.asarray(cells)[self.cell]]  # (n, 3, 2)
        J = np.stack([xc[:, 1] - xc[:, 0], xc[:, 2] - xc[:, 0]], axis=2)  # (n, 2, 2)
        lam12 = np.linalg.solve(J, (self.points - xc[:, 0])[:, :, None])[:, :, 0] if n else \
            np.zeros((0, 2))
        self.lam = np.column_stack([1.0 - lam12.sum(axis=1), lam12])
        self.has_probe = np.zeros(np.asarray(cells).shape[0], dtype=bool)
        self.has_probe[self.cell] = True

    def snap(self, target: float, tol: float) -> None:
        """Sample times within ``tol`` of a flat front's time ``target`` move onto it.

        The front is flat at exactly ``target`` while a sample time meant to be the same one
        (a multiple of another step) may differ from it by round-off.
        """
        near = np.abs(self.times[self.taken:] - target) <= tol
        self.times[self.taken:][near] = target

    def _height(self, tv: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """The front's height at the probes, vertex times tv (m, 3) in cell order."""
        return tv[:, 0] + lam[:, 1] * (tv[:, 1] - tv[:, 0]) + lam[:, 2] * (tv[:, 2] - tv[:, 0])

    def sample(self, cell: np.ndarray, k: np.ndarray, coords: np.ndarray,
               sol: np.ndarray) -> None:
        """Read the samples that the solved tetrahedra of a chunk cover.

        Args:
            cell: (ne,) the triangle under each tetrahedron.
            k: (ne,) the local index of the pitched vertex in it.
            coords: (ne, 4, 3) the tetrahedra's vertices (v_old, a, b, v_new) in (x, y, t).
            sol: (ne, 5 nn) their solutions (nodal values, node-major).
        """
        rows = np.flatnonzero(self.has_probe[cell])
        if rows.size == 0 or self.taken == self.times.size:
            return
        # (tetrahedron, probe) pairs over the same cell
        r_of, j_of = np.nonzero(cell[rows][:, None] == self.cell[None, :])
        r, j = rows[r_of], j_of
        kk = k[r]
        m = r.size
        tv = np.empty((m, 3))
        for i in range(3):  # bottom times in the cell's vertex order
            tv[np.arange(m), (kk + i) % 3] = coords[r, i, 2]
        lam = self.lam[j]
        bottom = self._height(tv, lam)
        tv[np.arange(m), kk] = coords[r, 3, 2]
        top = self._height(tv, lam)
        lo = np.searchsorted(self.times, bottom, side="right")
        hi = np.searchsorted(self.times, top, side="right")
        nn = sol.shape[1] // 5
        for q in np.flatnonzero(hi > lo):
            ts = self.times[lo[q]: hi[q]]
            V = coords[r[q]]
            J = (V[1:] - V[0]).T  # (3, 3): columns the edges from v_old
            P = np.column_stack([np.repeat(self.points[j[q]][None, :], ts.size, axis=0), ts])
            X = np.linalg.solve(J, (P - V[0]).T).T  # reference coordinates of the samples
            phi = tabulate_reference("tetrahedron", self.p, X)  # (m, nn)
            self.values[lo[q]: hi[q], j[q]] = phi @ sol[r[q]].reshape(nn, 5)

    def take(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The samples at times <= t not handed out yet: times (m,), values (m, n, 5).

        Raises:
            RuntimeError: if one of them was not read (a tent did not cover it).
        """
        end = int(np.searchsorted(self.times, t, side="right"))
        sl = slice(self.taken, max(end, self.taken))
        vals = self.values[sl]
        if np.isnan(vals).any():
            raise RuntimeError(f"aSDG probes: a sample at or before t = {t:g} was not covered "
                               "by any tent")
        self.taken = sl.stop
        return self.times[sl].copy(), vals.copy()
