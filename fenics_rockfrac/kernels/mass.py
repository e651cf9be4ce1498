"""The DG mass on affine triangles from the reference mass: no matrix is assembled or stored.

M_c = detJ_c (M_ref (x) W_c) with W_c = rho_c I_2 on velocity and, on the stress components
(xx, xy, yy) of the symmetric element,

    W_c = (diag(1, 2, 1) - alpha_c [[1, 0, 1], [0, 0, 0], [1, 0, 1]]) / (2 mu_c),
    alpha_c = lambda_c / (2 lambda_c + 2 mu_c),

the compliance form 1/(2mu) (sigma:tau - alpha tr sigma tr tau). Its inverse is M_ref^-1 and a
3x3 per cell: one pass over the state. ``kernels.massinv.BlockMass`` (blocks of the
assembled UFL mass matrix) is the reference this is tested against.
"""

from __future__ import annotations

import numpy as np
from dolfinx import la
from mpi4py import MPI

from fenics_rockfrac.kernels.reference import ReferenceOperators

__all__ = ["ReferenceMass", "compliance_weight"]


def compliance_weight(lam: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """W_c (nc, 3, 3) of the stress mass in the (xx, xy, yy) components."""
    alpha = lam / (2 * lam + 2 * mu)
    base = np.diag([1.0, 2.0, 1.0])
    tr = np.array([[1.0, 0.0, 1.0], [0.0, 0.0, 0.0], [1.0, 0.0, 1.0]])
    return (base[None] - alpha[:, None, None] * tr[None]) / (2 * mu)[:, None, None]


class ReferenceMass:
    """Block-diagonal mass and its inverse from reference data (C or NumPy backend).

    Args:
        ref: Reference operators of the degree.
        dofs: Cell dofs (local cells x 5 nb), owned cells first.
        nc_owned: Number of owned cells.
        detJ: |det J| per local cell.
        rho, lam, mu: Material per local cell (lam: effective 2D constant).
        comm: Communicator for the energy reductions.
        backend: ``"c"`` or ``"numpy"``.
    """

    def __init__(self, ref: ReferenceOperators, dofs: np.ndarray, nc_owned: int,
                 detJ: np.ndarray, rho: np.ndarray, lam: np.ndarray, mu: np.ndarray,
                 comm: MPI.Comm, backend: str = "c") -> None:
        no = nc_owned
        self.ref, self.nb, self.no, self.comm = ref, ref.nb, no, comm
        self.dofs = np.ascontiguousarray(dofs[:no], dtype=np.int64)
        self.n_owned = self.dofs.size
        d = detJ[:no]
        W = compliance_weight(lam[:no], mu[:no])
        self.rho_detJ = np.ascontiguousarray(rho[:no] * d)
        self.inv_rho_detJ = 1.0 / self.rho_detJ
        self.W = np.ascontiguousarray(W * d[:, None, None])
        self.Winv = np.ascontiguousarray(np.linalg.inv(W) / d[:, None, None])
        self.M = np.ascontiguousarray(ref.M)
        self.Minv = np.ascontiguousarray(ref.Minv)
        self.backend = backend
        if backend == "c":
            from fenics_rockfrac.kernels._cbulk import load_module

            self._mod = load_module(ref.degree)
            ffi = self._mod.ffi
            self._p = {k: ffi.from_buffer("int64_t *" if k == "dofs" else "double *",
                                          getattr(self, k))
                       for k in ("dofs", "M", "Minv", "rho_detJ", "inv_rho_detJ", "W", "Winv")}
            from fenics_rockfrac.kernels._cbulk import is_contiguous

            if is_contiguous(self.dofs):
                self._p["dofs"] = ffi.NULL
            self._e = np.zeros(2)

    def solve(self, b: np.ndarray, out: la.Vector) -> None:
        """Out = M^-1 b on owned dofs, then ghosts updated."""
        if self.backend == "c":
            ffi, p = self._mod.ffi, self._p
            self._mod.lib.mass_solve(self.no, ffi.NULL, self.nb, ffi.from_buffer("double *", b),
                                     ffi.from_buffer("double *", out.array), p["dofs"],
                                     p["Minv"], p["inv_rho_detJ"], p["Winv"])
        else:
            nb = self.nb
            bc = b[self.dofs]
            xv = np.einsum("ij,cjk->cik", self.Minv, bc[:, : 2 * nb].reshape(-1, nb, 2))
            xs = np.einsum("ij,cjk->cik", self.Minv, bc[:, 2 * nb:].reshape(-1, nb, 3))
            xv *= self.inv_rho_detJ[:, None, None]
            xs = np.einsum("cik,clk->cil", xs, self.Winv)
            out.array[self.dofs] = np.concatenate(
                [xv.reshape(-1, 2 * nb), xs.reshape(-1, 3 * nb)], axis=1)
        out.scatter_forward()

    def solve_cells(self, b: np.ndarray, out: np.ndarray, cells: np.ndarray) -> None:
        """Out = M^-1 b on the dofs of the listed owned cells only (no ghost update).

        Local time stepping solves one cluster at a time; other cells of ``out`` are untouched.
        """
        if self.backend == "c":
            ffi, p = self._mod.ffi, self._p
            self._mod.lib.mass_solve(cells.size, ffi.from_buffer("int64_t *", cells), self.nb,
                                     ffi.from_buffer("double *", b),
                                     ffi.from_buffer("double *", out), p["dofs"], p["Minv"],
                                     p["inv_rho_detJ"], p["Winv"])
            return
        nb, d = self.nb, self.dofs[cells]
        bc = b[d]
        xv = np.einsum("ij,cjk->cik", self.Minv, bc[:, : 2 * nb].reshape(-1, nb, 2))
        xs = np.einsum("ij,cjk->cik", self.Minv, bc[:, 2 * nb:].reshape(-1, nb, 3))
        xv *= self.inv_rho_detJ[cells][:, None, None]
        xs = np.einsum("cik,clk->cil", xs, self.Winv[cells])
        out[d] = np.concatenate([xv.reshape(-1, 2 * nb), xs.reshape(-1, 3 * nb)], axis=1)

    def owned_dot(self, a: np.ndarray, b: np.ndarray) -> float:
        """Sum over owned dofs of a*b, reduced."""
        n = self.n_owned
        return float(self.comm.allreduce(float(a[:n] @ b[:n]), op=MPI.SUM))

    def energies(self, y: np.ndarray, comm: MPI.Comm | None = None) -> tuple[float, float]:
        """Kinetic and strain energy (reduced)."""
        if self.backend == "c":
            ffi, p = self._mod.ffi, self._p
            self._mod.lib.mass_energy(self.no, self.nb, ffi.from_buffer("double *", y),
                                      p["dofs"], p["M"], p["rho_detJ"], p["W"],
                                      ffi.from_buffer("double *", self._e))
            local = self._e.copy()
        else:
            nb = self.nb
            yc = y[self.dofs]
            yv = yc[:, : 2 * nb].reshape(-1, nb, 2)
            ys = yc[:, 2 * nb:].reshape(-1, nb, 3)
            kin = 0.5 * np.einsum("c,cik,ij,cjk->", self.rho_detJ, yv, self.M, yv)
            strain = 0.5 * np.einsum("cik,ij,ckl,cjl->", ys, self.M, self.W, ys)
            local = np.array([kin, strain])
        out = self.comm.allreduce(local, op=MPI.SUM)
        return float(out[0]), float(out[1])
