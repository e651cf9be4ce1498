"""Vertex data of the nucleation test (MODEL.md §7) on the serial mesh of the network.

- the stress at a vertex: the area-weighted mean of the DG traces of the cells around it;
- its Weibull strength (22) for the area of its patch of triangles, at a uniform keyed to the
  vertex's id and the seed (:mod:`~fenics_rockfrac.interface.weibull`): a vertex keeps its
  quantile when its patch is refined, so the failure probability of a region does not depend
  on how finely it is meshed (the patches tile it three times over);
- the choice between the two conjugate critical planes, by the seed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fenics_rockfrac.interface.strength import critical_planes
from fenics_rockfrac.interface.weibull import uniform_hash, weibull_quantile

__all__ = ["choose_plane", "critical_planes", "patch_areas", "vertex_strengths",
           "vertex_stresses"]


def vertex_stresses(mesh: Any, y: np.ndarray, degree: int) -> np.ndarray:
    """(nv, 3) sxx, syy, sxy at the vertices: area-weighted means of the cells' DG traces.

    ``y``: DG coefficients per cell of the mesh (v: nb x 2, then sigma: nb x 3 = xx, xy, yy).
    """
    import basix.ufl

    el = basix.ufl.element("DG", "triangle", degree).basix_element
    phi = el.tabulate(0, np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))[0, :, :, 0]
    nb = phi.shape[1]
    nc, nv = mesh.nc, mesh.nv
    area = mesh.areas()
    sig = y[:, 2 * nb:].reshape(nc, nb, 3)
    at = np.einsum("vi,cik->cvk", phi, sig) * area[:, None, None]
    cells = mesh.cells.ravel()
    w = np.bincount(cells, weights=np.repeat(area, 3), minlength=nv)
    s = np.stack([np.bincount(cells, weights=at[:, :, k].ravel(), minlength=nv)
                  for k in range(3)], axis=1) / np.where(w > 0, w, 1.0)[:, None]
    return np.column_stack([s[:, 0], s[:, 2], s[:, 1]])


def patch_areas(mesh: Any) -> np.ndarray:
    """Area of the patch of triangles around each vertex."""
    return np.bincount(mesh.cells.ravel(), weights=np.repeat(mesh.areas(), 3),
                       minlength=mesh.nv)


def vertex_strengths(mesh: Any, spec: Any) -> np.ndarray:
    """The Weibull strength sigma_bar of every vertex for its current patch area.

    ``spec`` is a ``[nucleation]`` table (m, s0, s_min, A0, seed).
    """
    u = uniform_hash(spec.seed, np.asarray(mesh.vid[: mesh.nv]))
    return np.asarray(weibull_quantile(u, patch_areas(mesh), spec.m, spec.s0, spec.s_min,
                                       spec.A0))


def choose_plane(theta: np.ndarray, conj: np.ndarray, seed: int,
                 ids: np.ndarray) -> np.ndarray:
    """Pick one of the two conjugate critical planes per vertex, reproducibly by the seed."""
    u = uniform_hash(seed, ids, stream=1)
    return np.where(u < 0.5, theta, conj)
