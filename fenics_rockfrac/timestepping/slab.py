"""Spacetime DG in time slabs: dG(q) in time, upwind at the slab's start, for M q' = R(t, q).

The semi-discrete right-hand side R is linear in the state: R(t, q) = K q + F(t), where
K = dR/dq is obtained from the SAME UFL form by ``ufl.derivative`` (no second copy of the
physics) and F(t) = R(t, 0) is the load. On a slab [t_n, t_n + dt] the solution is
Q(tau) = sum_j phi_j(tau) Q_j (Lagrange in time at the q + 1 right Radau points, so the slab's
end value is the last coefficient), and the Galerkin conditions with test functions psi_i
and the upwind jump at t_n read

    sum_j [A_ij M - dt B_ij K] Q_j = psi_i(0) M q_n + dt int_0^1 psi_i F(t_n + tau dt) dtau,
    A_ij = int psi_i phi_j' + psi_i(0) phi_j(0),   B_ij = int psi_i phi_j.

The (q+1) x (q+1) block operator is a PETSc MatNest of linear combinations of M and K,
converted to AIJ (parallel like the DG vectors) and factorised once with MUMPS (or solved by
GMRES with block Jacobi/ILU) while dt is unchanged. dG(q) is unconditionally stable (the
energy at slab ends never grows without load) and superconverges at slab ends toward 2q + 1.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from dolfinx import fem
from dolfinx.fem import petsc as fpetsc
from petsc4py import PETSc

from fenics_rockfrac import compat
from fenics_rockfrac.timestepping.rk import EnergyIntegrals

__all__ = ["DGSlab", "time_basis"]


def time_basis(q: int) -> dict[str, np.ndarray]:
    """dG(q) time matrices on [0, 1] with Lagrange basis at the right Radau points.

    Returns:
        nodes, A, B, psi0 (test functions at 0), Gauss points/weights (for loads).
    """
    if q == 0:
        nodes = np.array([1.0])
    else:  # right Radau points on [0, 1]: roots of P_{q+1} - P_q mapped, plus tau = 1
        c = np.zeros(q + 2)
        c[q + 1], c[q] = 1.0, -1.0
        r = np.sort(np.polynomial.legendre.legroots(c).real)
        nodes = 0.5 * (r + 1.0)
        nodes[-1] = 1.0
    n = q + 1
    V = np.vander(nodes, n, increasing=True)
    coef = np.linalg.inv(V)  # phi_j(tau) = sum_k coef[k, j] tau^k

    def phi(tau: np.ndarray) -> np.ndarray:
        return np.vander(np.atleast_1d(tau), n, increasing=True) @ coef

    def dphi(tau: np.ndarray) -> np.ndarray:
        tau = np.atleast_1d(tau)
        D = np.zeros((tau.size, n))
        for k in range(1, n):
            D[:, k] = k * tau ** (k - 1)
        return D @ coef

    xg, wg = np.polynomial.legendre.leggauss(q + 2)
    tg, wg = 0.5 * (xg + 1.0), 0.5 * wg
    P, dP = phi(tg), dphi(tg)
    p0 = phi(np.array([0.0]))[0]
    A = P.T @ (wg[:, None] * dP) + np.outer(p0, p0)
    B = P.T @ (wg[:, None] * P)
    return {"nodes": nodes, "A": A, "B": B, "psi0": p0, "tg": tg, "wg": wg, "Pg": P}


class DGSlab(EnergyIntegrals):
    """dG(q) slab stepping of a linear DG system (:class:`~fenics_rockfrac.dgsystem.DGSystem`).

    Same interface as :class:`~fenics_rockfrac.timestepping.ExplicitRK` (``step``,
    ``integrals``, ``work``, ``radiated``, ``dissipated``).

    Args:
        system: The semi-discrete system (linear: no interfaces).
        q: Time degree 0..3.
        solver: ``"direct"`` (MUMPS, factorised once per dt) or ``"iterative"`` (GMRES).
    """

    def __init__(self, system: Any, q: int, solver: str = "direct") -> None:
        if system.interfaces is not None:
            raise ValueError("dg-slab needs a linear system; its contact and damage terms are "
                             "not")
        self.system, self.q, self.solver = system, q, solver
        self.comm = system.comm
        self.tb = time_basis(q)
        self.K = fpetsc.assemble_matrix(fem.form(system.jacobian()))
        self.K.assemble()
        self.M = fpetsc.assemble_matrix(system.space.mass_form())
        self.M.assemble()
        self.dt: float | None = None
        self.integrals = {"power": 0.0, "work": 0.0, "radiated": 0.0}  # power: E_end - E_0
        self.aux_increment = None

    def _setup(self, dt: float) -> None:
        n = self.q + 1
        A, B = self.tb["A"], self.tb["B"]
        blocks = []
        for i in range(n):
            row = []
            for j in range(n):
                S = self.M.copy()
                S.scale(A[i, j])
                S.axpy(-dt * B[i, j], self.K,
                       structure=PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
                row.append(S)
            blocks.append(row)
        nest = PETSc.Mat().createNest(blocks, comm=self.comm)
        self.S = nest.convert("aij")
        ksp = compat.ksp(self.comm)
        ksp.setOperators(self.S)
        if self.solver == "direct":
            ksp.setType("preonly")
            ksp.getPC().setType("lu")
            ksp.getPC().setFactorSolverType("mumps")
        else:
            ksp.setType("gmres")
            ksp.setTolerances(rtol=1e-12, atol=1e-30, max_it=2000)
            ksp.getPC().setType("bjacobi")
        ksp.setUp()
        self.ksp = ksp
        self.x = self.S.createVecRight()
        self.b = self.S.createVecLeft()
        self.dt = dt
        space = self.system.space
        nloc = space.W.dofmap.index_map.size_local * space.W.dofmap.index_map_bs
        self.nloc = nloc
        # work vectors of the step, allocated once
        self._yv = self.M.createVecRight()
        self._My = self.M.createVecLeft()
        self._state = space.new_vector()
        self._loads = np.zeros((self.tb["tg"].size, nloc))

    def step(self, t: float, y: np.ndarray, dt: float) -> None:
        """Advance y (owned+ghost array) over the slab [t, t + dt]."""
        if self.dt is None or not math.isclose(dt, self.dt, rel_tol=1e-12):
            self._setup(dt)
        sysm, tb, n, nl = self.system, self.tb, self.q + 1, self.nloc
        space = sysm.space
        E0 = sum(space.energies(y))
        yv, My = self._yv, self._My
        yv.array[:] = y[:nl]
        self.M.mult(yv, My)
        loads = self._loads
        for g, tg in enumerate(tb["tg"]):
            sysm.load(t + tg * dt, loads[g])
        # block i: psi_i(0) M y + dt sum_g w_g psi_i(tau_g) F(t_g), all blocks in one product
        blocks = self.b.array.reshape(n, nl)
        blocks[:] = np.outer(tb["psi0"], My.array)
        blocks += (dt * (tb["wg"][:, None] * tb["Pg"])).T @ loads
        self.ksp.solve(self.b, self.x)
        if int(self.ksp.getConvergedReason()) < 0:
            raise RuntimeError(f"dg-slab: the slab solve failed ({self.ksp.getConvergedReason()})")
        X = self.x.array.reshape(n, nl)
        # energy rates at the Gauss points of the slab solution (work, radiated, user terms)
        acc: dict[str, float] = {}
        state = self._state
        for g, tg in enumerate(tb["tg"]):
            state.array[:nl] = tb["Pg"][g] @ X
            state.scatter_forward()
            sysm.q.x.array[:] = state.array
            sysm.set_time(t + tg * dt)
            for key, val in sysm.rates().items():
                acc[key] = acc.get(key, 0.0) + tb["wg"][g] * val
        state.array[:nl] = X[-1]
        state.scatter_forward()
        y[:] = state.array
        E1 = sum(space.energies(y))
        for key, val in acc.items():
            self.integrals[key] = self.integrals.get(key, 0.0) + dt * val
        self.integrals["power"] += E1 - E0
