"""Conservative transfer of a DG P_p state and of crack facet fields onto an edited mesh.

Cell state. Coefficients are per cell, in the mesh's cell vertex order (counter-clockwise):
blocks of components, each node-major (by default v: nb x 2, then sigma: nb x 3 = xx, xy, yy),
nodes those of basix's DG P_p Lagrange element. A new cell whose cid is in the old mesh is the
same triangle: copied. Every other new cell gets the L2 projection of the old state onto P_p of
the cell, component by component, integrated exactly over its intersections with the old cells
it may meet (its ancestors in the old mesh, from the parent log: a new cell lies inside their
union). Triangle-triangle intersections are clipped (Sutherland-Hodgman) and integrated by
Gauss rules of degree 2p on a fan of triangles, all vectorised over the (new, old) pairs, in
coordinates relative to the new cell (round-off then scales with the cell, not the domain). The
mass matrix is assembled from the same pieces and points as the right-hand side, so a
polynomial of degree p is reproduced to the solve's round-off whatever the round-off of the
clipped geometry. A new cell with a single ancestor lies inside it, and there the projection is
the restriction of the old polynomial: it is interpolated at the new nodes (exact, no
quadrature). Splits and refinement only ever produce such cells: their transfer loses
nothing; flips, smoothing, vertex moves and collapses project.

Why componentwise L2 is the energy projection: the energy inner product weights v by rho and
sigma by the compliance A, both constant on a cell. If the old cells under a new cell have its
material (edits never mix materials: edges between materials are constrained), the weights
commute with the projection, which is then the orthogonal projection in the energy norm: it
reproduces any polynomial of degree p (a uniform state exactly), keeps int rho v exactly, and
never adds energy. Where a caller transfers between different material maps, ``rho_old`` /
``rho_new`` make the v-projection one of the momentum density (rho_old v / rho_new), so momentum
is still exact; sigma is projected as it is (traction-like, no weight). Energy is then not
guaranteed to decrease (the compliance changed).

Facet fields. Crack edges carry values at the p + 1 Gauss points of each edge (basix Gauss-
Jacobi on [0, 1], ordered from the edge's lower-vid vertex). A crack edge split into pieces
gives each piece the values of its parent at the piece's own Gauss points: by default the
degree-p Lagrange interpolant of the parent's p + 1 values (exact for fields of degree <= p,
and the pieces' Gauss rules integrate it exactly, so the integral over the parent is kept), or
the parent's mean (``mode="constant"``: bounds such as 0 <= D <= 1 kept, profile smeared).
Interpolation can overshoot between Gauss points, so ``bounds`` clips (e.g. D, eta in [0, 1]);
clipping gives up exact conservation where it acts.
"""

from __future__ import annotations

from typing import Any

import basix
import basix.ufl
import numpy as np

from fenics_rockfrac.compat import quadrature
from fenics_rockfrac.remesh.mesh import TriMesh, triangle_areas

__all__ = ["ancestor_pairs", "clip_triangles", "dg_element", "reorient", "reversed_nodes",
           "state_energy", "transfer", "transfer_facet_fields"]

_ELEMENTS: dict[int, Any] = {}


def dg_element(degree: int) -> Any:
    """The basix DG P_p Lagrange element on the triangle (cached)."""
    if degree not in _ELEMENTS:
        _ELEMENTS[degree] = basix.ufl.element("DG", "triangle", degree).basix_element
    return _ELEMENTS[degree]


def _mass_ref(degree: int) -> np.ndarray:
    """The mass matrix int phi_i phi_j of the reference triangle (area 1/2)."""
    el = dg_element(degree)
    X, w = quadrature(basix.CellType.triangle, 2 * degree)
    phi = el.tabulate(0, X)[0, :, :, 0]
    return phi.T @ (w[:, None] * phi)


def ancestor_pairs(old: TriMesh, new: TriMesh, cells: np.ndarray) -> tuple[np.ndarray, ...]:
    """(new slot, old slot) pairs: each new cell in ``cells`` with its ancestors in ``old``.

    Walks the parent log of ``new`` back until every cid is one of ``old`` (vectorised per
    generation). Raises ValueError if ``new`` does not descend from ``old``.
    """
    old_sorted = np.sort(old.cid)
    ns = np.asarray(cells, dtype=np.int64)
    nbox = np.zeros((new.nc, 4))
    nbox[ns] = new._cbox[new.cid[ns]]
    anc = new.cid[ns]
    out_n, out_o = [], []
    while len(ns):
        pos = np.clip(np.searchsorted(old_sorted, anc), 0, len(old_sorted) - 1)
        hit = old_sorted[pos] == anc
        out_n.append(ns[hit])
        out_o.append(anc[hit])
        ns, anc = ns[~hit], anc[~hit]
        if not len(ns):
            break
        if np.any(anc >= len(new._plen)) or np.any(new._plen[anc] == 0):
            raise ValueError("transfer: the new mesh does not descend from the old one")
        lens = new._plen[anc]
        start = np.repeat(new._pstart[anc], lens)
        offs = np.arange(lens.sum()) - np.repeat(np.cumsum(lens) - lens, lens)
        ns, anc = np.repeat(ns, lens), new._pflat[start + offs]
        if lens.max() > 1:  # only several parents can make ancestries merge, or miss the cell
            ns, anc = _unique_pairs(ns, anc)
            box = new._cbox[anc]
            lo = np.maximum(box[:, :2], nbox[ns, :2])
            hi = np.minimum(box[:, 2:], nbox[ns, 2:])
            keep = np.all(hi - lo > -1e-12 * np.ptp(nbox[ns].reshape(-1, 2, 2), axis=1), axis=1)
            ns, anc = ns[keep], anc[keep]
    pn = np.concatenate(out_n) if out_n else np.zeros(0, dtype=np.int64)
    po = old.slot_of_cid(np.concatenate(out_o)) if out_o else np.zeros(0, dtype=np.int64)
    pn, po = _unique_pairs(pn, po)
    keep = _boxes_overlap(new.triangles(pn), old.triangles(po))
    return pn[keep], po[keep]


def _unique_pairs(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct (a, b) pairs of non-negative ints, sorted by a then b."""
    base = int(b.max()) + 1 if len(b) else 1
    key = np.unique(a * base + b)
    return key // base, key % base


def _boxes_overlap(S: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Whether the bounding boxes of triangles S and T (n, 3, 2) overlap (with a margin)."""
    lo = np.maximum(S.min(axis=1), T.min(axis=1))
    hi = np.minimum(S.max(axis=1), T.max(axis=1))
    size = np.maximum(np.ptp(S, axis=1).max(axis=1), np.ptp(T, axis=1).max(axis=1))
    return np.all(hi - lo > -1e-12 * size[:, None], axis=1)


def clip_triangles(S: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Intersections of triangles S (n, 3, 2) with triangles C (n, 3, 2), both CCW.

    Sutherland-Hodgman against C's three edges, vectorised over the n pairs. Returns the
    polygons (n, K, 2) (counter-clockwise, padded) and their vertex counts (n,).
    """
    n = len(S)
    poly, count = S.astype(float).copy(), np.full(n, 3)
    rows = np.arange(n)[:, None]
    for k in range(3):
        a, e = C[:, k], C[:, (k + 1) % 3] - C[:, k]
        K = poly.shape[1]
        i = np.arange(K)[None, :]
        valid = i < count[:, None]
        nxt = np.where(i + 1 < count[:, None], i + 1, 0)
        side = e[:, None, 0] * (poly[..., 1] - a[:, None, 1]) \
            - e[:, None, 1] * (poly[..., 0] - a[:, None, 0])
        sp, sq = side, side[rows, nxt]
        p, q = poly, poly[rows, nxt]
        pin, qin = sp >= 0, sq >= 0
        cross = valid & (pin != qin)
        den = np.where(cross, sp - sq, 1.0)
        inter = p + (q - p) * (sp / den)[..., None]
        vals = np.stack([inter, q], axis=2).reshape(n, 2 * K, 2)
        mask = np.stack([cross, valid & qin], axis=2).reshape(n, 2 * K)
        pos = np.cumsum(mask, axis=1) - 1
        count = mask.sum(axis=1)
        width = max(int(count.max()) if n else 0, 1)
        out = np.zeros((n, width, 2))
        r, c = np.nonzero(mask)
        out[r, pos[r, c]] = vals[r, c]
        poly = out
    return poly, count


def _fan_quadrature(poly: np.ndarray, count: np.ndarray,
                    degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss points and weights exact to ``degree`` on polygons, for the non-empty ones.

    A fan from each polygon's first vertex (signed areas, so that round-off slivers cancel).
    Returns the polygon of each fan triangle (s,), its points (s, q, 2) and weights (s, q).
    """
    X, w = quadrature(basix.CellType.triangle, degree)
    K = poly.shape[1]
    pr, k = np.nonzero(np.arange(1, K - 1)[None, :] + 1 < count[:, None])
    k = k + 1
    p0, p1, p2 = poly[pr, 0], poly[pr, k], poly[pr, k + 1]
    det = 2 * triangle_areas(np.stack([p0, p1, p2], axis=1))
    keep = det != 0
    pr, p0, p1, p2, det = pr[keep], p0[keep], p1[keep], p2[keep], det[keep]
    pts = p0[:, None] + X[None, :, :1] * (p1 - p0)[:, None] + X[None, :, 1:] * (p2 - p0)[:, None]
    return pr, pts, det[:, None] * w[None, :]


def _to_ref(T: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Reference coordinates of points X (n, m, 2) in triangles T (n, 3, 2)."""
    J = np.stack([T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]], axis=2)  # columns: the two edges
    Ji = np.linalg.inv(J)
    return np.einsum("nij,nmj->nmi", Ji, X - T[:, None, 0])


def _tab(degree: int, R: np.ndarray) -> np.ndarray:
    """Basis values at reference points R (n, m, 2): (n, m, nb)."""
    n, m = R.shape[:2]
    if n * m == 0:
        return np.zeros((n, m, dg_element(degree).dim))
    phi = dg_element(degree).tabulate(0, R.reshape(-1, 2))[0, :, :, 0]
    return phi.reshape(n, m, -1)


def _blocks(coeffs: np.ndarray, nb: int, blocks: tuple[int, ...]) -> np.ndarray:
    """Per-cell coefficients (n, nb * sum(blocks)) -> (n, nb, ncomp)."""
    parts, o = [], 0
    for k in blocks:
        parts.append(coeffs[:, o: o + nb * k].reshape(-1, nb, k))
        o += nb * k
    return np.concatenate(parts, axis=2)


def _unblocks(U: np.ndarray, blocks: tuple[int, ...]) -> np.ndarray:
    parts, o = [], 0
    for k in blocks:
        parts.append(U[:, :, o: o + k].reshape(len(U), -1))
        o += k
    return np.concatenate(parts, axis=1)


def _local(Tn: np.ndarray, To: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both triangles of each pair relative to the new one's first vertex.

    Round-off then scales with the cell size, not with the coordinates: on small cells far
    from the origin this is what keeps a uniform state to 1e-15 rather than 1e-12.
    """
    o = Tn[:, :1].copy()
    return Tn - o, To - o


def _interpolate(old: TriMesh, new: TriMesh, pn: np.ndarray, po: np.ndarray, U: np.ndarray,
                 degree: int) -> np.ndarray:
    """Old polynomials (U: per pair) at the new cells' nodes (new inside old): (k, nb, nc)."""
    Xref = dg_element(degree).points
    Tn, To = _local(new.triangles(pn), old.triangles(po))
    X = Tn[:, None, 0] + Xref[None, :, :1] * (Tn[:, None, 1] - Tn[:, None, 0]) \
        + Xref[None, :, 1:] * (Tn[:, None, 2] - Tn[:, None, 0])
    phi = _tab(degree, _to_ref(To, X))
    return np.einsum("nmb,nbc->nmc", phi, U)


def _project(old: TriMesh, new: TriMesh, pn: np.ndarray, po: np.ndarray, U: np.ndarray,
             degree: int, targets: np.ndarray) -> np.ndarray:
    """L2 projection onto the new cells ``targets`` (sorted) from the pairs (pn, po, U)."""
    Tn, To = _local(new.triangles(pn), old.triangles(po))
    poly, count = clip_triangles(To, Tn)
    pr, X, W = _fan_quadrature(poly, count, 2 * degree)
    u = np.einsum("nmb,nbc->nmc", _tab(degree, _to_ref(To[pr], X)), U[pr])
    phi = _tab(degree, _to_ref(Tn[pr], X))
    wphi = phi * W[:, :, None]
    row = np.searchsorted(targets, pn[pr])
    nb = phi.shape[2]
    rhs = np.zeros((len(targets), nb, u.shape[2]))
    np.add.at(rhs, row, np.einsum("nmb,nmc->nbc", wphi, u))
    # the mass matrix from the same pieces and points as the right-hand side: whatever the
    # round-off in the clipped geometry, a polynomial of degree p is then reproduced to the
    # solve's accuracy (the exact mass matrix would leave the geometric round-off in)
    M = np.zeros((len(targets), nb, nb))
    np.add.at(M, row, np.einsum("nmb,nmd->nbd", wphi, phi))
    return np.linalg.solve(M, rhs)


def transfer(old: TriMesh, new: TriMesh, old_coeffs: np.ndarray, degree: int,
             blocks: tuple[int, ...] = (2, 3), rho_old: np.ndarray | None = None,
             rho_new: np.ndarray | None = None) -> np.ndarray:
    """The DG state on ``new`` (new.nc, ncoef) from ``old_coeffs`` (old.nc, ncoef) on ``old``.

    ``new`` must descend from ``old`` (edits on a :meth:`TriMesh.copy` of it). ``rho_old``
    (old.nc,) and ``rho_new`` (new.nc,) switch the first block (v) to a projection of the
    momentum density (see the module notes); by default no weights.
    """
    if (rho_old is None) != (rho_new is None):
        raise ValueError("transfer: give both rho_old and rho_new, or neither")
    raw = np.asarray(old_coeffs, dtype=float)
    out = np.empty((new.nc, raw.shape[1]))
    src = old.slot_of_cid(new.cid)
    same = src >= 0
    out[same] = raw[src[same]]  # the same triangles: copied, in the raw layout
    changed = np.flatnonzero(~same)
    if not len(changed):
        return out
    pn, po = ancestor_pairs(old, new, changed)
    U = _blocks(raw[po], dg_element(degree).dim, blocks)  # per pair, only what is needed
    if rho_old is not None:
        U[:, :, : blocks[0]] *= np.asarray(rho_old)[po, None, None]
    res = np.zeros((len(changed),) + U.shape[1:])
    one = np.bincount(pn, minlength=new.nc)[pn] == 1
    row = np.searchsorted(changed, pn)
    res[row[one]] = _interpolate(old, new, pn[one], po[one], U[one], degree)
    many = np.unique(pn[~one])
    if len(many):
        res[np.searchsorted(changed, many)] = _project(old, new, pn[~one], po[~one], U[~one],
                                                       degree, many)
    if rho_old is not None:
        res[:, :, : blocks[0]] /= np.asarray(rho_new)[changed, None, None]
    out[changed] = _unblocks(res, blocks)
    return out


def reversed_nodes(degree: int) -> np.ndarray:
    """Where each DG node goes when a cell's vertex order is reversed.

    With vertices (v0, v1, v2) stored as (v2, v1, v0), node k of the old order is node
    ``perm[k]`` of the new one (an involution).
    """
    X = dg_element(degree).points
    Y = np.stack([X[:, 0], 1 - X[:, 0] - X[:, 1]], axis=1)  # barycentric (l2, l1, l0)
    d = np.linalg.norm(Y[:, None, :] - X[None, :, :], axis=2)
    perm = np.argmin(d, axis=1)
    assert np.allclose(d[np.arange(len(X)), perm], 0), "node set not symmetric"
    return perm


def reorient(coeffs: np.ndarray, flipped: np.ndarray, degree: int,
             blocks: tuple[int, ...] = (2, 3)) -> np.ndarray:
    """Coefficients in the input vertex order -> the order the mesh stores (or back).

    ``flipped`` is :attr:`TriMesh.input_flipped`: cells given clockwise are stored reversed,
    so their nodes are permuted (e.g. DOLFINx cells, whose orientation is arbitrary).
    """
    out = np.array(coeffs, dtype=float)
    f = np.flatnonzero(flipped)
    if len(f):
        nb = dg_element(degree).dim
        U = _blocks(out[f], nb, blocks)
        V = np.empty_like(U)
        V[:, reversed_nodes(degree)] = U
        out[f] = _unblocks(V, blocks)
    return out


def state_energy(mesh: TriMesh, coeffs: np.ndarray, degree: int, lam: Any, mu: Any,
                 rho: Any) -> dict[str, Any]:
    """Kinetic and strain energy and momentum of a DG state (v, sigma) on ``mesh``.

    1/2 rho |v|^2 + 1/2 sigma : C^-1 sigma, plane strain isotropic: sigma : C^-1 sigma =
    (sigma : sigma - nu' tr(sigma)^2) / (2 mu) with nu' = lam / (2 (lam + mu)) (the project's
    ``forms.compliance``). lam, mu, rho: scalars or per cell. Exact (Gauss rule of degree 2p).

    Returns:
        kinetic, strain, total (floats) and momentum int rho v (2,).
    """
    nc = mesh.nc
    lam, mu, rho = (np.broadcast_to(np.asarray(a, dtype=float), nc) for a in (lam, mu, rho))
    nb = dg_element(degree).dim
    U = _blocks(np.asarray(coeffs, dtype=float), nb, (2, 3))
    Mr = _mass_ref(degree)
    det = 2 * mesh.areas()
    G = np.einsum("nai,ab,nbj->nij", U, Mr, U) * det[:, None, None]  # int u_i u_j per cell
    kin = 0.5 * float(np.sum(rho * (G[:, 0, 0] + G[:, 1, 1])))
    nu = lam / (2 * (lam + mu))
    sxx, sxy, syy = 2, 3, 4
    ss = G[:, sxx, sxx] + 2 * G[:, sxy, sxy] + G[:, syy, syy]
    tr2 = G[:, sxx, sxx] + 2 * G[:, sxx, syy] + G[:, syy, syy]
    strain = 0.5 * float(np.sum((ss - nu * tr2) / (2 * mu)))
    ones = Mr.sum(axis=1)  # int phi_i on the reference cell
    mom = np.einsum("n,nai,a->i", rho * det, U[:, :, :2], ones)
    return {"kinetic": kin, "strain": strain, "total": kin + strain, "momentum": mom}


def _gauss(degree: int) -> tuple[np.ndarray, np.ndarray]:
    X, w = quadrature(basix.CellType.interval, 2 * degree + 1)
    return X[:, 0], w


def _lagrange(nodes: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Lagrange basis through ``nodes`` (q,) at points s (..., m): (..., m, q)."""
    out = np.ones(s.shape + (len(nodes),))
    for j, xj in enumerate(nodes):
        for k, xk in enumerate(nodes):
            if k != j:
                out[..., j] *= (s - xk) / (xj - xk)
    return out


def _old_sources(key: tuple[int, int], okey: dict[tuple[int, int], int],
                 new: TriMesh) -> set[int]:
    """The old crack edges (indices) a crack edge of ``new`` descends from.

    Through the split records (a piece lies on its parent) and the merge records (a merged
    edge covers its two parts), back to edges of the old mesh.
    """
    out: set[int] = set()
    stack, seen = [key], set()
    while stack:
        k = stack.pop()
        if k in seen:
            continue
        seen.add(k)
        if k in okey:
            out.add(okey[k])
            continue
        if k in new.edge_parent:
            stack.append(new.edge_parent[k])
        if k in new.edge_merged:
            stack += list(new.edge_merged[k])
    return out


def _overlaps(old: TriMesh, oe: np.ndarray, new_ends: np.ndarray,
              sources: list[set[int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The parts of new edges covered by old ones: (new edge, old edge, t0, t1) rows.

    t0 < t1 are the ends of the overlap as parameters on the new edge (from its lower-vid
    vertex); the old edges of one new edge lie on its line (crack geometry is exact), and,
    being distinct edges of a conforming mesh, do not overlap each other.
    """
    rows = [(k, j) for k, src in enumerate(sources) for j in sorted(src)]
    if not rows:
        z = np.zeros(0, dtype=np.int64)
        return np.stack([z, z], axis=1), np.zeros(0), np.zeros(0)
    kj = np.array(rows, dtype=np.int64)
    pa, pb = new_ends[kj[:, 0], 0], new_ends[kj[:, 0], 1]
    e = pb - pa
    ee = np.sum(e * e, axis=1)
    ta = np.sum((old.x[oe[kj[:, 1], 0]] - pa) * e, axis=1) / ee
    tb = np.sum((old.x[oe[kj[:, 1], 1]] - pa) * e, axis=1) / ee
    t0 = np.clip(np.minimum(ta, tb), 0.0, 1.0)
    t1 = np.clip(np.maximum(ta, tb), 0.0, 1.0)
    keep = t1 - t0 > 1e-12
    return kj[keep], t0[keep], t1[keep]


def _project_merged(old: TriMesh, oe: np.ndarray, new_ends: np.ndarray, kj: np.ndarray,
                    t0: np.ndarray, t1: np.ndarray, vals: np.ndarray, fill: float,
                    xi: np.ndarray, w: np.ndarray, n: int, mode: str) -> np.ndarray:
    """The L2 projection onto degree p of each new edge of the old values on its parts.

    Uncovered parts count as ``fill``. The Gauss points' Lagrange basis is orthogonal (the
    p + 1 point rule is exact for degree 2p), so coefficient i is the integral of the field
    against basis i over the edge divided by w_i: the integral over the edge is kept exactly
    (a constant stays that constant, a field of degree <= p is reproduced).
    """
    out = np.full((n, len(xi)), fill)
    if not len(kj):
        return out
    k, j = kj[:, 0], kj[:, 1]
    pa = new_ends[k, 0]
    e = new_ends[k, 1] - pa
    qa = old.x[oe[j, 0]]
    qe = old.x[oe[j, 1]] - qa
    t = t0[:, None] + xi[None, :] * (t1 - t0)[:, None]  # the part's Gauss points, new param
    X = pa[:, None, :] + t[..., None] * e[:, None, :]
    s = np.sum((X - qa[:, None, :]) * qe[:, None, :], axis=2) / np.sum(qe * qe, axis=1)[:, None]
    if mode == "constant":
        f = np.broadcast_to((vals[j] @ w / w.sum())[:, None], t.shape)
    else:
        f = np.einsum("kmq,kq->km", _lagrange(xi, s), vals[j])
    Lt = _lagrange(xi, t)  # (parts, m, q): new basis at the part's points
    contrib = np.einsum("km,kmq->kq", (f - fill) * w[None, :] * (t1 - t0)[:, None], Lt)
    np.add.at(out, k, contrib / w[None, :])
    if mode == "constant":
        mean = out @ w / w.sum()
        out = np.broadcast_to(mean[:, None], out.shape).copy()
    return out


def transfer_facet_fields(old: TriMesh, new: TriMesh, fields: dict[str, np.ndarray],
                          degree: int, mode: str = "interpolant",
                          bounds: dict[str, tuple[float, float]] | None = None,
                          fill: dict[str, float] | None = None
                          ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Crack facet fields onto the crack edges of ``new``.

    ``fields[name]`` has p + 1 Gauss values per edge of ``old.crack_edges()``. A piece of an
    old edge gets its interpolant (or mean, ``mode="constant"``); an edge merged from several
    (:func:`~fenics_rockfrac.remesh.remove_slivers`) gets the L2 projection of the old values
    on its parts (the length-weighted mean in constant mode), with ``fill`` on any part no old
    edge covers: the integral along the crack is kept.

    Returns the fields on ``new.crack_edges()`` and a mask of the edges not wholly covered by
    old ones (new crack edges, set to ``fill[name]``, default 0, where not covered).
    """
    xi, w = _gauss(degree)
    oe, _ = old.crack_edges()
    ne, _ = new.crack_edges()
    okey = {(int(old.vid[a]), int(old.vid[b])): k for k, (a, b) in enumerate(oe)}
    src = np.full(len(ne), -1)
    keys = []
    for k, (a, b) in enumerate(ne):
        key = (int(new.vid[a]), int(new.vid[b]))
        keys.append(key)
        while key not in okey and key in new.edge_parent:
            key = new.edge_parent[key]
        src[k] = okey.get(key, -1)
    has = src >= 0
    # edges with a merge in their history: the projection of the old edges they cover
    merged = np.flatnonzero(~has) if new.edge_merged else np.zeros(0, dtype=np.int64)
    sources = [_old_sources(keys[k], okey, new) for k in merged]
    ends = new.x[ne[merged]]
    kj, t0, t1 = _overlaps(old, oe, ends, sources)
    covered = np.zeros(len(merged))
    np.add.at(covered, kj[:, 0], t1 - t0)
    whole = np.zeros(len(ne), dtype=bool)
    whole[merged] = covered >= 1.0 - 1e-9
    pa, pb = old.x[oe[src[has], 0]], old.x[oe[src[has], 1]]  # the parents' ends, lower vid first
    e = pb - pa
    ee = np.sum(e * e, axis=1)
    s0, s1 = np.zeros(len(ne)), np.ones(len(ne))  # where each piece's ends sit on its parent
    s0[has] = np.sum((new.x[ne[has, 0]] - pa) * e, axis=1) / ee
    s1[has] = np.sum((new.x[ne[has, 1]] - pa) * e, axis=1) / ee
    out = {}
    for name, vals in fields.items():
        vals = np.asarray(vals, dtype=float)
        fv = (fill or {}).get(name, 0.0)
        res = np.full((len(ne), len(xi)), fv)
        pv = vals[src[has]]
        if mode == "constant":
            res[has] = (pv @ w / w.sum())[:, None]
        else:
            s = s0[has, None] + xi[None, :] * (s1 - s0)[has, None]
            res[has] = np.einsum("kmq,kq->km", _lagrange(xi, s), pv)
        if len(merged):
            res[merged] = _project_merged(old, oe, ends, kj, t0, t1, vals, fv, xi, w,
                                          len(merged), mode)
        if bounds and name in bounds:
            res = np.clip(res, *bounds[name])
        out[name] = res
    return out, ~(has | whole)
