"""Per-cell affine maps and the pairing of interior facets, for the bulk kernels."""

from __future__ import annotations

import numpy as np
from dolfinx import mesh as dmesh

from fenics_rockfrac.kernels.reference import FACET_VERTICES

__all__ = ["MeshGeometry"]


class MeshGeometry:
    """Jacobians of all local cells and the interior facets that touch an owned cell.

    Attributes:
        detJ: |det J| per local cell (owned then ghost), twice the area.
        Jinv: (nc, 2, 2) with Jinv[c, r, b] = dX_r/dx_b.
        fc: (nf, 2) the two cells of each interior facet ('+' first).
        flf: (nf, 2) local facet index in each cell.
        fo: (nf, 2) orientation of the facet points in each cell's table (0/1).
        n: (nf, 2) unit normal, outward of the '+' cell.
        length: (nf,) facet length.
    """

    def __init__(self, msh: dmesh.Mesh, exclude: np.ndarray | None = None) -> None:
        tdim = 2
        top = msh.topology
        nc_owned = top.index_map(tdim).size_local
        nc = nc_owned + top.index_map(tdim).num_ghosts
        self.nc_owned, self.nc = nc_owned, nc
        x = msh.geometry.x[:, :2]
        g = msh.geometry.dofmaps[0][:nc]
        if g.shape[1] != 3:
            raise ValueError("bulk kernels need affine (P1-geometry) triangles")
        x0, x1, x2 = x[g[:, 0]], x[g[:, 1]], x[g[:, 2]]
        J = np.stack([x1 - x0, x2 - x0], axis=2)  # J[c, i, r] = dx_i/dX_r
        det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
        self.detJ = np.abs(det)
        self.Jinv = np.linalg.inv(J)  # Jinv[c, r, i] = dX_r/dx_i
        top.create_connectivity(tdim - 1, tdim)
        f2c = top.connectivity(tdim - 1, tdim)
        nfac = top.index_map(tdim - 1).size_local + top.index_map(tdim - 1).num_ghosts
        offs = f2c.offsets
        counts = np.diff(offs[: nfac + 1])
        interior = np.flatnonzero(counts == 2)
        cells = f2c.array[offs[interior][:, None] + np.arange(2)[None, :]]
        keep = (cells[:, 0] < nc_owned) | (cells[:, 1] < nc_owned)
        if exclude is not None and len(exclude):
            keep &= ~np.isin(interior, exclude)
        interior, cells = interior[keep], cells[keep]
        order = np.lexsort((cells.max(axis=1), cells.min(axis=1)))  # sweep cells in order
        interior, cells = interior[order], cells[order]
        fg = dmesh.entities_to_geometry(msh, tdim - 1, interior.astype(np.int32))
        self.fc = cells.astype(np.int64)
        self.flf = np.zeros_like(self.fc)
        self.fo = np.zeros_like(self.fc)
        for side in range(2):
            gc = g[cells[:, side]]  # (nf, 3) geometry nodes of the side cell
            on = (gc[:, :, None] == fg[:, None, :]).any(axis=2)  # which cell vertices are on f
            lf = np.argmin(on, axis=1)  # facet i is opposite vertex i
            a = np.array([FACET_VERTICES[i][0] for i in lf], dtype=np.int64)
            first = gc[np.arange(lf.size), a]
            self.flf[:, side] = lf
            self.fo[:, side] = (first != fg[:, 0]).astype(np.int64)
        A, B = x[fg[:, 0]], x[fg[:, 1]]
        t = B - A
        self.length = np.linalg.norm(t, axis=1)
        n = np.column_stack([t[:, 1], -t[:, 0]]) / self.length[:, None]
        centroid = (x0 + x1 + x2)[cells[:, 0]] / 3.0
        flip = np.sum(n * (0.5 * (A + B) - centroid), axis=1) < 0
        n[flip] *= -1
        self.n = n
