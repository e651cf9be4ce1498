"""The block-diagonal DG mass matrix: per-cell blocks, their inverses, energies.

A DG mass matrix couples only the dofs of one cell, so it is stored as an array of dense
blocks (num_owned_cells, n, n) and inverted once; applying M^-1 is one batched matmul with no
global solve. Every owned dof belongs to exactly one owned cell.
"""

from __future__ import annotations

import numpy as np
from dolfinx import fem, la
from mpi4py import MPI

__all__ = ["BlockMass"]


class BlockMass:
    """Per-cell blocks of a DG mass form on a (mixed) DG space.

    Args:
        V: The DG function space (first sub-space: velocity, for the kinetic energy split).
        mass_form: The compiled bilinear mass form.
    """

    def __init__(self, V: fem.FunctionSpace, mass_form: fem.Form) -> None:
        tdim = V.mesh.topology.dim
        nc = V.mesh.topology.index_map(tdim).size_local
        self.V = V
        self.n_owned = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
        dofs = V.dofmap.list[:nc]
        self.dofs = np.ascontiguousarray(dofs)
        if dofs.size != self.n_owned or (dofs.size and dofs.max() >= self.n_owned):
            raise RuntimeError("DG dofs of owned cells are not the owned dofs")
        nd = dofs.shape[1]
        A = fem.assemble_matrix(mass_form)
        A.scatter_reverse()
        csr = A.to_scipy()
        indptr, indices, data = csr.indptr, csr.indices, csr.data
        cell_of = np.empty(self.n_owned, dtype=np.int64)
        loc_of = np.empty(self.n_owned, dtype=np.int64)
        cell_of[dofs.ravel()] = np.repeat(np.arange(nc), nd)
        loc_of[dofs.ravel()] = np.tile(np.arange(nd), nc)
        rows = np.repeat(np.arange(self.n_owned), np.diff(indptr[: self.n_owned + 1]))
        cols = indices[: rows.size]
        if np.any(cell_of[rows] != cell_of[cols]):
            raise RuntimeError("mass matrix is not block diagonal: is the space DG?")
        blocks = np.zeros((nc, nd, nd))
        blocks[cell_of[rows], loc_of[rows], loc_of[cols]] = data[: rows.size]
        self.blocks = blocks
        self.inv = np.linalg.inv(blocks) if nc else blocks.copy()
        # Local dof positions of the first sub-space (velocity) inside a cell block.
        sub_dofs = V.sub(0).collapse()[1]
        is_v = np.zeros(self.n_owned + V.dofmap.index_map.num_ghosts, dtype=bool)
        is_v[np.asarray(sub_dofs)] = True
        self.v_local = is_v[dofs[0]] if nc else np.zeros(nd, dtype=bool)
        if nc and not np.all(is_v[dofs] == self.v_local[None, :]):
            raise RuntimeError("velocity dofs sit at different local positions in different cells")

    def solve(self, b: np.ndarray, out: la.Vector) -> None:
        """Out = M^-1 b on owned dofs, then ghost values updated."""
        bc = b[self.dofs]
        out.array[self.dofs] = np.einsum("cij,cj->ci", self.inv, bc)
        out.scatter_forward()

    def owned_dot(self, a: np.ndarray, b: np.ndarray) -> float:
        """Sum over owned dofs of a*b, reduced over ranks."""
        n = self.n_owned
        return float(self.V.mesh.comm.allreduce(float(a[:n] @ b[:n]), op=MPI.SUM))

    def energies(self, y: np.ndarray, comm: MPI.Comm) -> tuple[float, float]:
        """(1/2 y_v^T M y_v, 1/2 y_s^T M y_s) over owned cells, reduced."""
        yc = y[self.dofs]
        My = np.einsum("cij,cj->ci", self.blocks, yc)
        e = yc * My
        kin = 0.5 * float(e[:, self.v_local].sum())
        strain = 0.5 * float(e[:, ~self.v_local].sum())
        out = comm.allreduce(np.array([kin, strain]), op=MPI.SUM)
        return float(out[0]), float(out[1])
