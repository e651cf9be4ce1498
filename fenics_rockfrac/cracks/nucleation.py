"""Vertex data of the nucleation test (MODEL.md §7): patch areas, strengths, stresses, planes.

A vertex's strength uses A = the area of its patch of triangles (:mod:`~fenics_rockfrac.
interface.weibull`, keyed to the vertex's input index and the seed, so the field is the same
for any number of ranks). The stress at a vertex is the area-weighted mean of the DG traces
of the cells around it, summed across ranks.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fenics_rockfrac.interface.strength import critical_planes
from fenics_rockfrac.interface.weibull import uniform_hash, weibull_sample

__all__ = ["choose_plane", "critical_planes", "vertex_patch_areas", "vertex_strengths",
           "vertex_stresses", "vertex_sums"]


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



def choose_plane(theta: np.ndarray, conj: np.ndarray, seed: int,
                 ids: np.ndarray) -> np.ndarray:
    """Pick one of the two conjugate critical planes per vertex, reproducibly by the seed."""
    u = uniform_hash(seed, ids, stream=1)
    return np.where(u < 0.5, theta, conj)


def vertex_stresses(space: Any, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(input index, stress (n, 3) = sxx, syy, sxy) at every owned vertex.

    The stress at a vertex is the area-weighted mean of the DG traces of the cells around it,
    summed across ranks (so a vertex on a partition boundary sees its whole patch).
    """
    import basix

    msh = space.msh
    nc = msh.topology.index_map(2).size_local
    area = _owned_cell_areas(msh)
    # DG stress at the reference vertices of every owned cell
    el = basix.ufl.element("DG", "triangle", space.degree).basix_element
    phi = el.tabulate(0, np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))[0, :, :, 0]  # (3, nb)
    nb = phi.shape[1]
    sig = y[space.W.dofmap.list[:nc, 2 * nb:]].reshape(nc, nb, 3)  # xx, xy, yy
    at_v = np.einsum("vi,cik->cvk", phi, sig) * area[:, None, None]  # (nc, 3 vertices, 3)
    weighted = np.concatenate([at_v, np.repeat(area, 3).reshape(nc, 3, 1)], axis=2)
    ids, sums = vertex_sums(msh, weighted)
    sxx, sxy, syy = (sums[:, k] / sums[:, 3] for k in range(3))
    return ids, np.column_stack([sxx, syy, sxy])
