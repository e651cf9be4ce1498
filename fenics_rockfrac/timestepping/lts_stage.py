"""One cluster's stages for local time stepping: the arrays, the kernels and the forms.

:class:`ClusterStages` holds the integrator's vectors (the evaluation state z, which is the
system's state Function so that the DOLFINx forms read it; the step-start state y0; the stage
derivatives K_i; the residual b; the flux register R) and evaluates stage i of cluster k in
three phases (see :mod:`.lts`):

1. the evaluation state: z = y0 + dt_k sum_j A_ij K_j on the cluster's cells, the finer
   cluster's linear predictor y + (tau - t) K_0 on its halo cells, the coarser cluster's dense
   output y0 + dt_{k+1} sum_j b_j(theta) K_j on the other halo;
2. the bulk residual of the cluster's cells and facets into b (and the finer side's fluxes
   into R), then, where the cluster has any, the DOLFINx-assembled terms of its forms;
3. the power z . b and K_i = M^-1 b on its cells.

With the C kernel (contiguous DG layout) the phases are one call of ``lts_stage`` in
``kernels/_bulk.c`` when nothing comes between them (serial, no DOLFINx terms in the cluster),
which is what most (fine, inner) cluster stages are: per-stage Python and cffi overhead is
otherwise comparable to the work of a small cluster. Every coefficient of a stage depends
only on the cluster, the stage and the sub-step index, so all are computed once per coarse
step size. The NumPy backend runs the same phases on dof index arrays (the reference).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from dolfinx import la
from mpi4py import MPI

from fenics_rockfrac.compat import assemble_into
from fenics_rockfrac.kernels._cbulk import is_contiguous
from fenics_rockfrac.kernels.mass import ReferenceMass

if TYPE_CHECKING:
    from collections.abc import Callable

    from fenics_rockfrac.dgsystem import DGSystem
    from fenics_rockfrac.timestepping.clusters import Cluster
    from fenics_rockfrac.timestepping.rk import Tableau

__all__ = ["ClusterStages"]

STATE, BULK, SOLVE = 1, 2, 4  # the phases (as in _bulk.c)


class ClusterStages:
    """The vectors and the stage evaluation of every cluster (see the module docstring).

    Args:
        system: The DG system (C or NumPy bulk kernel).
        clusters: The clusters, finest first.
        tab: The RK tableau.
        dense: The tableau's continuous extension, theta -> weights b_j(theta).
        rate: Ratio of neighbouring clusters' steps.
    """

    def __init__(self, system: DGSystem, clusters: list[Cluster], tab: Tableau,
                 dense: Callable[[float], np.ndarray], rate: int) -> None:
        bulk = system.bulk
        assert bulk is not None
        mass = system.space.mass
        assert isinstance(mass, ReferenceMass)
        self.system, self.clusters, self.tab, self.dense, self.rate = (system, clusters, tab,
                                                                        dense, rate)
        self.bulk, self.mass, self.comm = bulk, mass, system.comm
        self.serial = self.comm.size == 1
        self.dofs = bulk.dofs
        self.ns = len(tab.b)
        self.zvec = system.q.x  # forms read the system's state Function: it is the stage state
        self.z = self.zvec.array
        n = self.z.size
        self.y = self.z
        self.y0 = np.zeros(n)
        self.K = [np.zeros(n) for _ in range(self.ns)]
        self.bvec = system.space.new_vector()
        self.b = self.bvec.array
        self.R = np.zeros(n)  # flux register (rows of coarse cells next to finer ones)
        self.tmp = np.zeros(n)
        self.c = bulk.backend == "c" and is_contiguous(self.dofs)
        self._fused = [self.serial and cl.forms is not None and cl.forms.L is None
                       and not cl.has_rates for cl in clusters]
        self._ids = [self.dofs[cl.cells] for cl in clusters]  # NumPy path: dof index arrays
        if self.c:
            self._c_setup()

    # --- coefficients -----------------------------------------------------------------------
    def set_steps(self, dts: list[float]) -> None:
        """Every stage coefficient for the clusters' steps dts (finest first)."""
        tab, ns, rate = self.tab, self.ns, self.rate
        self.ast, self.af, self.wf, self.ac, self.bfin = [], [], [], [], []
        for k, dt in enumerate(dts):
            self.ast.append(np.ascontiguousarray(dt * tab.A))
            self.af.append([float(c) * dt for c in tab.c])
            self.wf.append([float(b) * dt for b in tab.b])
            self.bfin.append(np.ascontiguousarray(dt * tab.b))
            ac = np.zeros((rate, ns, ns))
            if k + 1 < len(dts):  # theta = (s + c_i) / rate in the coarser cluster's step
                for s in range(rate):
                    for i in range(ns):
                        ac[s, i] = dts[k + 1] * self.dense((s + float(tab.c[i])) / rate)
            self.ac.append(ac)
        if self.c:
            ffi = self.ffi
            self._keep_coef = (self.ast, self.ac, self.bfin)
            self._astp = [[ffi.from_buffer("double *", a[i]) for i in range(ns)]
                          for a in self.ast]
            self._acp = [[[ffi.from_buffer("double *", a[s, i]) for i in range(ns)]
                          for s in range(rate)] for a in self.ac]
            self._bfinp = [ffi.from_buffer("double *", b) for b in self.bfin]

    # --- the C path ---------------------------------------------------------------------------
    def _c_setup(self) -> None:
        c, m = self.bulk._c, self.mass
        self.lib, self.ffi = c.mod.lib, c.mod.ffi
        ffi, p = self.ffi, c.p
        d = ffi.new("lts_data *")
        d.nc_owned, d.ns = c.nc_owned, self.ns
        for name in ("z", "y0", "b", "R", "tmp"):
            setattr(d, name, ffi.from_buffer("double *", getattr(self, name)))
        d.y = d.z
        for i, Ki in enumerate(self.K):
            d.K[i] = ffi.from_buffer("double *", Ki)
        d.Dt, d.detJ, d.Jinv, d.Tf, d.qw = p["D"], p["detJ"], p["Jinv"], p["Tf"], p["qw"]
        d.normal, d.length, d.zk = p["n"], p["length"], p["zk"]
        d.fnodes, d.fc, d.flf, d.fo = p["fnodes"], p["fc"], p["flf"], p["fo"]
        d.Minv, d.inv_rho_detJ, d.Winv = (m._p["Minv"], m._p["inv_rho_detJ"], m._p["Winv"])
        self.d = d
        self._keep = (c, m)  # the struct points into their arrays
        self.cs = []
        for cl in self.clusters:
            s = ffi.new("lts_cluster *")
            s.nc, s.nf = cl.cells.size, cl.facets.size
            s.nhf, s.nhc, s.nrf = cl.halo_fine.size, cl.halo_coarse.size, cl.reflux.size
            for name in ("cells", "facets", "halo_fine", "halo_coarse", "reflux"):
                setattr(s, name, ffi.from_buffer("int64_t *", getattr(cl, name)))
            s.modes = ffi.from_buffer("int32_t *", cl.modes)
            self.cs.append(s)
        self._cells = [s.cells for s in self.cs]
        self._zeros = np.zeros(4)
        null = ffi.NULL
        self._begin_args = (d.y0, d.y, ffi.from_buffer("double *", self._zeros), null, null,
                            null, null)
        self._k_args = tuple(d.K[i] if i < self.ns else null for i in range(4))

    def set_state(self, y: np.ndarray) -> None:
        """The state array the integrator advances (full local array)."""
        if y is self.y:
            return
        self.y = y
        if self.c:
            self.d.y = yp = self.ffi.from_buffer("double *", y)
            self._begin_args = (self.d.y0, yp, *self._begin_args[2:])

    # --- the operations of a cluster's step -----------------------------------------------------
    def begin(self, k: int) -> None:
        """y0 = y on cluster k's cells (the start of its step)."""
        if self.c:
            self.lib.cells_lincomb(self.cs[k].nc, self._cells[k], *self._begin_args)
            return
        d = self._ids[k]
        self.y0[d] = self.y[d]

    def finish(self, k: int) -> None:
        """Y = y0 + dt_k sum_i b_i K_i on cluster k's cells (the end of its step)."""
        if self.c:
            self.lib.cells_lincomb(self.cs[k].nc, self._cells[k], self.d.y, self.d.y0,
                                   self._bfinp[k], *self._k_args)
            return
        self._lincomb(self._ids[k], self.y, self.y0, self.bfin[k], self.ns)

    def _lincomb(self, d: np.ndarray, out: np.ndarray, x0: np.ndarray, a: Any,
                 n: int) -> None:
        t = x0[d]
        for j in range(n):
            if a[j] != 0.0:
                t += a[j] * self.K[j][d]
        out[d] = t

    def stage(self, k: int, i: int, s: int, tau: float) -> float:
        """Stage i of cluster k (sub-step s of its coarser cluster's step) at time tau.

        K_i receives M^-1 R_k on the cluster's cells and R the finer side's register part;
        returns the stage power z . R_k (reduced over ranks).
        """
        if self.c and self._fused[k]:
            return float(self.lib.lts_stage(self.d, self.cs[k], i, self._astp[k][i],
                                            self.af[k][i], self._acp[k][s][i], self.wf[k][i],
                                            STATE | BULK | SOLVE))
        cl = self.clusters[k]
        assert cl.forms is not None
        self._phases(k, i, s, STATE)
        if not self.serial:
            self.zvec.scatter_forward()
        self._phases(k, i, s, BULK)
        L = cl.forms.L
        if L is not None or cl.has_rates:
            self.system.set_time(tau)
        if L is not None:
            if cl.interfaces:  # interface facets also feed ghost cells
                self.b[self.mass.n_owned:] = 0.0
            assemble_into(self.b, L)
            if cl.interfaces:
                self.bvec.scatter_reverse(la.InsertMode.add)
        power = self._phases(k, i, s, SOLVE)
        if not self.serial:
            power = self.comm.allreduce(power, op=MPI.SUM)
        return power

    def _phases(self, k: int, i: int, s: int, phase: int) -> float:
        """The phases of a stage on the C kernel or its NumPy reference (local power)."""
        if self.c:
            return float(self.lib.lts_stage(self.d, self.cs[k], i, self._astp[k][i],
                                            self.af[k][i], self._acp[k][s][i], self.wf[k][i],
                                            phase))
        cl, d = self.clusters[k], self._ids[k]
        if phase & STATE:
            self._lincomb(d, self.z, self.y0, self.ast[k][i], i)
            if cl.halo_fine.size:
                self._lincomb(self.dofs[cl.halo_fine], self.z, self.y, [self.af[k][i]],
                              1 if self.af[k][i] != 0.0 else 0)
            if cl.halo_coarse.size:
                self._lincomb(self.dofs[cl.halo_coarse], self.z, self.y0, self.ac[k][s, i],
                              self.ns)
        if phase & BULK:
            self.bulk.apply_subset(self.z, self.b, cl.cells, cl.facets, cl.modes, self.R,
                                   self.wf[k][i], add=False)
        if not phase & SOLVE:
            return 0.0
        power = float(np.einsum("ij,ij->", self.z[d], self.b[d]))
        self.mass.solve_cells(self.b, self.K[i], cl.cells)
        return power

    def reflux(self, k: int) -> float:
        """Y += M^-1 R on cluster k's rows next to k - 1, R = 0 there; the energy change."""
        if self.c:
            de = float(self.lib.lts_reflux(self.d, self.cs[k]))
        else:
            rows = self.clusters[k].reflux
            d = self.dofs[rows]
            self.mass.solve_cells(self.R, self.tmp, rows)
            de = float(np.einsum("ij,ij->", self.y[d], self.R[d])
                       + 0.5 * np.einsum("ij,ij->", self.tmp[d], self.R[d]))
            self.y[d] += self.tmp[d]
            self.R[d] = 0.0
        if not self.serial:
            de = self.comm.allreduce(de, op=MPI.SUM)
        return de

    def rates(self, k: int) -> dict[str, float]:
        """Energy rates of cluster k at its last evaluation."""
        cl = self.clusters[k]
        assert cl.forms is not None
        part = cl.forms.interface
        return self.system.rates(cl.forms.rates, interfaces=part if part is not None else False)
