"""Stochastic strengths (MODEL.md §7, eq. 22): Weibull with a size effect, keyed to vertices.

    P(s_bar) = 1 - exp(-(A/A0) ((s_bar - s_min)/s0)^m),   s_bar >= s_min
    mean     = s_min + s0 (A0/A)^(1/m) Gamma(1 + 1/m)

A vertex's strength uses A = the area of its patch of triangles. Draws come from a
counter-based hash of (seed, input index of the vertex), not from a per-process stream, so the
field is the same for any number of ranks and any partition.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["choose_plane", "critical_planes", "uniform_hash", "vertex_patch_areas",
           "vertex_strengths", "vertex_stresses", "vertex_sums", "weibull_cdf", "weibull_mean",
           "weibull_quantile", "weibull_sample"]

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLD = np.uint64(0x9E3779B97F4A7C15)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        z = x + _GOLD
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
        return z ^ (z >> np.uint64(31))


def uniform_hash(seed: int, ids: np.ndarray, stream: int = 0) -> np.ndarray:
    """Uniform numbers in (0, 1), one per id, a pure function of (seed, stream, id)."""
    ids = np.asarray(ids, dtype=np.uint64)
    key = _splitmix64(np.array([seed], dtype=np.uint64) ^ (np.uint64(stream) << np.uint64(40)))
    z = _splitmix64(ids ^ key[0])
    return ((z >> np.uint64(11)).astype(np.float64) + 0.5) / float(1 << 53)


def weibull_cdf(s: Any, A: Any, m: float, s0: float, s_min: float, A0: float) -> Any:
    """P(s_bar <= s) of (22)."""
    x = np.maximum((np.asarray(s, dtype=float) - s_min) / s0, 0.0)
    return 1.0 - np.exp(-(np.asarray(A, dtype=float) / A0) * x**m)


def weibull_quantile(p: Any, A: Any, m: float, s0: float, s_min: float, A0: float) -> Any:
    """The strength with P(s_bar) = p."""
    p = np.asarray(p, dtype=float)
    return s_min + s0 * ((A0 / np.asarray(A, dtype=float)) * -np.log1p(-p)) ** (1.0 / m)


def weibull_mean(A: Any, m: float, s0: float, s_min: float, A0: float) -> Any:
    """Mean strength s_min + s0 (A0/A)^(1/m) Gamma(1 + 1/m)."""
    return s_min + s0 * (A0 / np.asarray(A, dtype=float)) ** (1.0 / m) * math.gamma(1 + 1 / m)


def weibull_sample(u: Any, A: Any, m: float, s0: float, s_min: float, A0: float) -> Any:
    """Strengths from uniforms u in (0, 1) by inversion."""
    return weibull_quantile(u, A, m, s0, s_min, A0)


def _owned_cell_areas(msh: Any) -> np.ndarray:
    nc = msh.topology.index_map(2).size_local
    x = msh.geometry.x
    g = msh.geometry.dofmaps[0][:nc]
    a, b, c = x[g[:, 0], :2], x[g[:, 1], :2], x[g[:, 2], :2]
    return 0.5 * np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])


def vertex_sums(msh: Any, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sum per-(owned cell, local vertex) values (nc, 3, k) onto the vertices, across ranks.

    Returns:
        (input index, sums (n, k)) of every owned vertex.
    """
    from dolfinx import fem, la

    V = fem.functionspace(msh, ("Lagrange", 1))
    nc = msh.topology.index_map(2).size_local
    im = V.dofmap.index_map
    dofs = V.dofmap.list[:nc]
    n = im.size_local
    out = np.zeros((n, values.shape[2]))
    vec = la.vector(im, 1)
    for k in range(values.shape[2]):
        vec.array[:] = 0.0
        np.add.at(vec.array, dofs.ravel(), values[:, :, k].ravel())
        vec.scatter_reverse(la.InsertMode.add)
        out[:, k] = vec.array[:n]
    # input (original) index of each P1 dof: through the geometry node it sits on
    inp = np.asarray(msh.geometry.input_global_indices, dtype=np.int64)
    dof_node = np.empty(n + im.num_ghosts, dtype=np.int64)
    dof_node[dofs.ravel()] = msh.geometry.dofmaps[0][:nc].ravel()
    return inp[dof_node[:n]], out


def vertex_patch_areas(msh: Any) -> tuple[np.ndarray, np.ndarray]:
    """(input index, patch area) of every owned vertex.

    The patch area sums the areas of all triangles around the vertex, across ranks.
    """
    area = _owned_cell_areas(msh)
    ids, A = vertex_sums(msh, np.repeat(area, 3).reshape(-1, 3, 1))
    return ids, A[:, 0]


def vertex_strengths(msh: Any, m: float, s0: float, s_min: float, A0: float,
                     seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weibull strength of every owned vertex: (input index, patch area, strength)."""
    ids, A = vertex_patch_areas(msh)
    u = uniform_hash(seed, ids)
    return ids, A, weibull_sample(u, A, m, s0, s_min, A0)



# --- the critical-plane test at vertices (MODEL.md §7) --------------------------------------


def critical_planes(sxx: np.ndarray, syy: np.ndarray, sxy: np.ndarray, model: str,
                    params: dict[str, float], n_angles: int = 720) -> tuple[np.ndarray, ...]:
    """For each stress state, the plane directions maximising s_eff, vectorised over states.

    Plane direction angles theta in [0, pi) from the x axis; the traction on a plane of normal
    n = (-sin theta, cos theta) gives s1 = n.sigma.n and tau = |t.sigma.n|. A grid of
    n_angles is refined by one parabolic step around the best cell.

    Returns:
        (theta_best, s_eff_max, theta_conjugate): the maximiser, its value, and the mirror
        plane about the principal axes (equally critical in uniaxial compression; equal to
        theta_best where the maximum is unique up to symmetry).
    """
    from fenics_rockfrac.interface.strength import EFFECTIVE_STRESSES

    f = EFFECTIVE_STRESSES[model]
    th = np.linspace(0.0, np.pi, n_angles, endpoint=False)
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]
    # n = (-s, c), t = (c, s)
    sn_x = -sxx[None] * s + sxy[None] * c
    sn_y = -sxy[None] * s + syy[None] * c
    s1 = -s * sn_x + c * sn_y
    tau = np.abs(c * sn_x + s * sn_y)
    vals = np.asarray(f(s1, tau, **params), dtype=float)
    i = np.argmax(vals, axis=0)
    cols = np.arange(vals.shape[1])
    h = th[1] - th[0]
    ym, y0, yp = vals[(i - 1) % n_angles, cols], vals[i, cols], vals[(i + 1) % n_angles, cols]
    den = ym - 2 * y0 + yp
    shift = np.where(den < 0, 0.5 * (ym - yp) / np.where(den < 0, den, -1.0), 0.0)
    theta = (th[i] + np.clip(shift, -1, 1) * h) % np.pi
    smax = y0 - 0.25 * (ym - yp) * np.clip(shift, -1, 1)
    # the mirror plane about the principal direction of sigma
    phi = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # principal axis angle
    conj = (2 * phi - theta) % np.pi
    return theta, smax, conj


def choose_plane(theta: np.ndarray, conj: np.ndarray, seed: int,
                 ids: np.ndarray) -> np.ndarray:
    """Pick one of the two conjugate critical planes per vertex, reproducibly by the seed."""
    u = uniform_hash(seed, ids, stream=1)
    return np.where(u < 0.5, theta, conj)


def vertex_stresses(pb: Any, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(input index, stress (n, 3) = sxx, syy, sxy) at every owned vertex.

    The stress at a vertex is the area-weighted mean of the DG traces of the cells around it,
    summed across ranks (so a vertex on a partition boundary sees its whole patch).
    """
    import basix

    msh = pb.msh
    nc = msh.topology.index_map(2).size_local
    area = _owned_cell_areas(msh)
    # DG stress at the reference vertices of every owned cell
    el = basix.ufl.element("DG", "triangle", pb.degree).basix_element
    phi = el.tabulate(0, np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))[0, :, :, 0]  # (3, nb)
    nb = phi.shape[1]
    sig = y[pb.W.dofmap.list[:nc, 2 * nb:]].reshape(nc, nb, 3)  # xx, xy, yy
    at_v = np.einsum("vi,cik->cvk", phi, sig) * area[:, None, None]  # (nc, 3 vertices, 3)
    weighted = np.concatenate([at_v, np.repeat(area, 3).reshape(nc, 3, 1)], axis=2)
    ids, sums = vertex_sums(msh, weighted)
    sxx, sxy, syy = (sums[:, k] / sums[:, 3] for k in range(3))
    return ids, np.column_stack([sxx, syy, sxy])
