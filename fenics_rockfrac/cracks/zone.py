"""The process zone: one physical length that decides nucleation and growth, whatever the mesh.

The zone length l (``nucleation.zone``, metres) is the size of the region of rock that acts
as one unit when a crack starts or advances: the fracture process zone, a few grains across,
where microcracking relaxes the stress before a macroscopic crack forms. It sets

- **the flaws** (potential nuclei): one per square of side l of a fixed lattice anchored at
  the origin of coordinates, at a uniform position inside its square, with a Weibull strength
  (22) for the area l^2; position and strength are drawn from a hash of (seed, square index),
  so they depend on neither the mesh nor the partition (:class:`Flaws`);
- **the stress a flaw and a tip see**: the mean of the DG stress over the disc of radius l
  around it (:func:`disc_rule`, a polar product rule with no point at the centre, so a tip's
  singular field gives a finite mean that converges as h -> 0), evaluated on the DG field by
  point location (:class:`Locator`, :func:`stresses_at`);
- **shielding**: no flaw within l of a crack (any crack edge, a tip included) nucleates: that
  rock belongs to the crack's own process zone; nor one within l/2 of the body's boundary
  (its disc would lie mostly outside the rock).

Why the expected count of nucleations per area does not depend on h: under a stress field
sigma, flaw k nucleates when s_eff(<sigma>_k) >= S_k, where <sigma>_k is the disc mean (a
property of the field, exact for any field the mesh resolves) and S_k is drawn independently
of the mesh; the flaws' positions and strengths are the same on every mesh. The expected
count in a region R of area |R| under a uniform stress with s_eff = s is therefore
|R| / l^2 * P_l(s), P_l the Weibull probability (22) for the area l^2, on any mesh, and for
|R| a union of squares the strength of R, the weakest of its flaws, follows (22) for the area
|R| exactly (the squares tile the plane once: A / l^2 flaws of area l^2 each). For small
P_l that count is |R| x^m / A0 (x = (s - s_min)/s0), independent of l as well; l bounds it
(at most one nucleus per l^2, fewer with shielding) where the stress exceeds most strengths.
The mesh enters only through how well the DG field resolves the stress averaged over the
disc (the quadrature is exact for cubic fields inside one cell), so h only decides how well
the zone is resolved. (The vertex strengths of :mod:`~fenics_rockfrac.cracks.nucleation`,
the paper's per-vertex patches, tile the body three times over and their number grows as
1/h^2: with a shielding disc tied to h the count per area grew 1.8-3.3x per halving of h.)

A scene that sets no zone gets l = c_R tau (:func:`zone_length`): the distance a tip running at
the Rayleigh speed covers in one damage relaxation time, the length over which the damage law
(11) takes an interface behind a running tip from bonded to debonded: the model's own dynamic
process zone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fenics_rockfrac.interface.weibull import uniform_hash, weibull_quantile

__all__ = ["MONOTONE_MODELS", "MAX_FLAWS", "Flaws", "Locator", "disc_mean", "disc_rule",
           "segment_distances", "stress_bound", "stresses_at", "zone_length"]

# the built-in effective stresses are nondecreasing in s1 and tau, so s_eff on any plane is at
# most f(sigma_1, R) (the largest principal stress, the Mohr radius): a cheap exact bound
MONOTONE_MODELS = ("l2", "mc", "mc-cutoff")
# a zone so small that the body holds more flaws than this is refused (memory, time)
MAX_FLAWS = 2_000_000
_OFFSET = np.int64(1 << 31)  # lattice indices packed as two unsigned 32-bit halves


def zone_length(spec: Any, c_R: float) -> float:
    """``nucleation.zone``, or c_R tau where the scene sets none (see the module docstring)."""
    return float(spec.zone or c_R * spec.tau)


def disc_rule(n_r: int = 2, n_theta: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Points (q, 2) in the unit disc and weights (q,) summing to 1: the mean over the disc.

    Gauss-Jacobi in r (weight r, n_r points, none at the centre) times the trapezoid rule in
    theta (n_theta points): exact for polynomials of degree <= min(2 n_r - 1, n_theta - 1).
    """
    from scipy.special import roots_jacobi

    x, w = roots_jacobi(n_r, 0.0, 1.0)  # weight (1 + x) on [-1, 1]: r = (1 + x) / 2
    r = 0.5 * (1.0 + x)
    th = 2.0 * math.pi * (np.arange(n_theta) + 0.5) / n_theta
    pts = (r[:, None, None] * np.stack([np.cos(th), np.sin(th)], axis=1)[None]).reshape(-1, 2)
    wts = np.repeat(w / w.sum(), n_theta) / n_theta
    return pts, wts


class Locator:
    """Point location in a triangle mesh (cells counter-clockwise), vectorised.

    The cell whose centroid is among a point's nearest ones and whose barycentric coordinates
    are all >= -tol; points no cell holds (outside the body) get cell -1.
    """

    def __init__(self, x: np.ndarray, cells: np.ndarray) -> None:
        from scipy.spatial import cKDTree

        self.x, self.cells = np.asarray(x, dtype=float), np.asarray(cells, dtype=np.int64)
        P = self.x[self.cells]
        self._P = P
        self._tree = cKDTree(P.mean(axis=1))
        d = P - P.mean(axis=1, keepdims=True)
        self._rmax = float(np.sqrt((d ** 2).sum(axis=2)).max()) if len(P) else 0.0

    def bary(self, c: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Barycentric coordinates (n, 3) of points p (n, 2) in cells c (n,)."""
        P = self._P[c]
        a, b, d = P[:, 0], P[:, 1], P[:, 2]
        det = (b[:, 0] - a[:, 0]) * (d[:, 1] - a[:, 1]) - (d[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
        l1 = ((p[:, 0] - a[:, 0]) * (d[:, 1] - a[:, 1])
              - (d[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1])) / det
        l2 = ((b[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1])
              - (p[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
        return np.stack([1.0 - l1 - l2, l1, l2], axis=1)

    def locate(self, p: np.ndarray, tol: float = 1e-10,
               guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(cell (n,), barycentric (n, 3)) of points p (n, 2); cell -1 outside.

        ``guess``: a cell per point (e.g. its cell on the mesh of the last check, whose
        unchanged rows are kept), tried first; -1 or out of range: none.
        """
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        n = len(p)
        cell = np.full(n, -1, dtype=np.int64)
        lam = np.zeros((n, 3))
        nc = len(self.cells)
        todo = np.arange(n)
        if guess is not None and n:
            g = np.asarray(guess, dtype=np.int64)
            ok = (g >= 0) & (g < nc)
            L = self.bary(np.where(ok, g, 0), p)
            ok &= L.min(axis=1) >= -tol
            cell[ok], lam[ok] = g[ok], L[ok]
            todo = np.flatnonzero(~ok)
        for k in (8, 32):
            if not todo.size or not nc:
                break
            k = min(k, nc)
            _, idx = self._tree.query(p[todo], k=k)
            idx = idx.reshape(len(todo), k)
            found = np.zeros(len(todo), dtype=bool)
            for j in range(k):
                miss = ~found
                c = idx[miss, j]
                L = self.bary(c, p[todo[miss]])
                ok = L.min(axis=1) >= -tol
                rows = np.flatnonzero(miss)[ok]
                cell[todo[rows]] = c[ok]
                lam[todo[rows]] = L[ok]
                found[rows] = True
                if found.all():
                    break
            todo = todo[~found]
        for i in todo:  # rare: far from every nearby centroid (graded meshes) or outside
            cand = self._tree.query_ball_point(p[i], 2.0 * self._rmax)
            if not cand:
                continue
            c = np.asarray(cand, dtype=np.int64)
            L = self.bary(c, np.repeat(p[i][None], len(c), axis=0))
            j = int(np.argmax(L.min(axis=1)))
            if L[j].min() >= -tol:
                cell[i], lam[i] = c[j], L[j]
        return cell, lam


def stresses_at(y: np.ndarray, degree: int, cell: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """(n, 3) sxx, syy, sxy of the DG state y (rows per cell) at located points.

    ``y``: DG coefficients per cell (v: nb x 2, then sigma: nb x 3 = xx, xy, yy), relative to
    the cell's stored vertex order (reference coordinates = barycentrics 1 and 2).
    """
    import basix.ufl

    el = basix.ufl.element("DG", "triangle", degree).basix_element
    phi = el.tabulate(0, np.ascontiguousarray(lam[:, 1:]))[0, :, :, 0]
    nb = phi.shape[1]
    sig = y[cell, 2 * nb:].reshape(len(cell), nb, 3)
    s = np.einsum("pi,pik->pk", phi, sig)
    return np.column_stack([s[:, 0], s[:, 2], s[:, 1]])


def disc_mean(loc: Locator, y: np.ndarray, degree: int, centres: np.ndarray, radius: float,
              guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The mean stress over discs of ``radius`` around ``centres`` (the part in the body).

    Returns:
        (means (n, 3) sxx, syy, sxy; the cell of every quadrature point (n, q), -1 outside),
        the second a ``guess`` for the next call on a mesh that keeps unchanged rows.
    """
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    q, w = disc_rule()
    if not len(centres):
        return np.zeros((0, 3)), np.zeros((0, len(w)), dtype=np.int64)
    pts = (centres[:, None, :] + radius * q[None]).reshape(-1, 2)
    cell, lam = loc.locate(pts, guess=None if guess is None else guess.ravel())
    inside = cell >= 0
    s = np.zeros((len(pts), 3))
    if inside.any():
        s[inside] = stresses_at(y, degree, cell[inside], lam[inside])
    W = w[None, :] * inside.reshape(len(centres), -1)
    tot = W.sum(axis=1)
    out = np.einsum("nq,nqk->nk", W, s.reshape(len(centres), -1, 3))
    return out / np.where(tot > 0, tot, 1.0)[:, None], cell.reshape(len(centres), -1)


def segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray,
                      within: float = math.inf) -> np.ndarray:
    """Distance of every point p (n, 2) to the nearest of the segments a-b (k, 2 each).

    Only segments within ``within`` of a point (by their midpoint and half length) are
    measured; points farther than that from all get inf.
    """
    from scipy.spatial import cKDTree

    p = np.asarray(p, dtype=float).reshape(-1, 2)
    out = np.full(len(p), math.inf)
    if not len(a) or not len(p):
        return out
    mid, half = 0.5 * (a + b), 0.5 * np.linalg.norm(b - a, axis=1)
    reach = float(half.max()) + (within if math.isfinite(within) else 1e300)
    tree = cKDTree(mid)
    if math.isfinite(within):
        lists = tree.query_ball_point(p, reach)
    else:
        lists = [range(len(a))] * len(p)
    rows = np.repeat(np.arange(len(p)), [len(lst) for lst in lists])
    if not rows.size:
        return out
    segs = np.fromiter((j for lst in lists for j in lst), dtype=np.int64, count=rows.size)
    d = b[segs] - a[segs]
    t = np.clip(np.einsum("ij,ij->i", p[rows] - a[segs], d)
                / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0.0, 1.0)
    dist = np.linalg.norm(p[rows] - (a[segs] + t[:, None] * d), axis=1)
    np.minimum.at(out, rows, dist)
    return out


def stress_bound(s: np.ndarray, f: Any, params: dict[str, float]) -> np.ndarray:
    """f(sigma_1, R) per state (n, 3: sxx, syy, sxy), R the Mohr radius.

    At least s_eff on every plane for an f nondecreasing in both arguments: every plane's
    (s1, tau) lies in the Mohr circle, so s1 <= sigma_1 and tau <= R.
    """
    c = 0.5 * (s[:, 0] + s[:, 1])
    R = np.hypot(0.5 * (s[:, 0] - s[:, 1]), s[:, 2])
    return np.asarray(f(c + R, R, **params), dtype=float)


@dataclass
class Flaws:
    """The potential nuclei of a body (see the module docstring).

    Attributes:
        x: Positions (n, 2).
        key: The lattice square of each (i, j packed in one integer): the hash key.
        sigma_bar: Weibull tensile strength (22) for the area zone^2.
        used: Flaws that have nucleated.
    """

    x: np.ndarray
    key: np.ndarray
    sigma_bar: np.ndarray
    used: np.ndarray
    zone: float

    @classmethod
    def in_body(cls, loc: Locator, boundary: tuple[np.ndarray, np.ndarray], zone: float,
                spec: Any) -> Flaws:
        """The flaws of the lattice that lie in the body, at least zone / 2 from its boundary.

        Args:
            loc: Point location in the body's mesh.
            boundary: The boundary edges' end points (a, b), (k, 2) each.
            zone: The zone length l (m).
            spec: The ``[nucleation]`` table (m, s0, s_min, A0, seed).
        """
        lo, hi = loc.x.min(axis=0), loc.x.max(axis=0)
        i0, j0 = np.floor(lo / zone).astype(np.int64)
        i1, j1 = np.floor(hi / zone).astype(np.int64)
        n = (i1 - i0 + 1) * (j1 - j0 + 1)
        if n > MAX_FLAWS:
            raise ValueError(f"nucleation.zone = {zone:g} m: the body would hold {n:.3g} "
                             f"flaws (at most {MAX_FLAWS:.0e}); set a larger zone")
        gi, gj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
        ii, jj = gi.ravel(), gj.ravel()
        key = (((ii + _OFFSET).astype(np.uint64) << np.uint64(32))
               | (jj + _OFFSET).astype(np.uint64))
        seed = spec.seed
        x = zone * np.column_stack([ii + uniform_hash(seed, key, stream=2),
                                    jj + uniform_hash(seed, key, stream=3)])
        cell, _ = loc.locate(x)
        keep = cell >= 0
        a, b = boundary
        keep[keep] = segment_distances(x[keep], a, b, within=0.5 * zone) >= 0.5 * zone
        x, key = x[keep], key[keep]
        u = uniform_hash(seed, key, stream=4)
        sb = np.asarray(weibull_quantile(u, zone * zone, spec.m, spec.s0, spec.s_min, spec.A0),
                        dtype=float)
        return cls(x, key, sb, np.zeros(len(x), dtype=bool), zone)
