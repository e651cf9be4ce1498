"""Clustered local time stepping (LTS) for DG-RK: recursive sub-stepping with a flux register.

The scheme
----------
Cells are grouped into clusters by their own stability limit (:mod:`.clusters`): cluster k
steps with dt_k = rate^k dt_0, the coarsest (k = K - 1) with the run's step dt, and facet
neighbours differ by at most one cluster. One step of the run advances cluster K-1
recursively, coarsest first (the sub-cycling of Berger & Colella, J. Comput. Phys. 82 (1989)
64, with Runge-Kutta stages and dense output as in McCorquodale & Colella, Commun. Appl. Math.
Comput. Sci. 6 (2011) 1):

``advance(k, t)``
    1. one RK step (the scene's tableau, RK4 or SSP-RK3) of cluster k's cells from t to
       t + dt_k. At a stage time tau the facets to the next *coarser* cluster read its state
       from the dense output (continuous extension) of its current step, which covers
       [t, t + dt_k]; the facets to the next *finer* cluster read the predictor
       y_f(t) + (tau - t) f_f(t), with f_f(t) = M^-1 R at t, which is the finer cluster's first
       stage of its first sub-step (computed here once, reused there: no extra evaluation);
    2. ``rate`` sub-steps advance(k - 1, t + s dt_{k-1});
    3. reflux: on every facet between k and k - 1 the numerical flux (the exact Riemann
       traction and velocity, not the cells' own traces) that the finer side applied, summed
       over its sub-steps with their RK weights, replaces on the coarse side the provisional
       flux that the coarse stages used: y_c += M^-1 (register). The register is filled by the
       kernels themselves (facet modes of :meth:`~fenics_rockfrac.kernels.BulkOperator.
       apply_subset`).

Properties
----------
- Conservative: across a cluster interface both sides receive the same time integral of the
  same Riemann flux (sum over fine stages of b_i dt_f F*), so int rho v changes only through
  the boundary, to round-off (tests/test_lts.py). Volume and own-trace terms of a cell are
  always evaluated on the same stage state, so the per-cell identity int div sigma =
  int_dK sigma n (which makes momentum change by the flux alone) holds exactly.
- With one cluster it is the global-step RK of :class:`~.rk.ExplicitRK` (round-off: the same
  stages through the same kernels, on a cell list).
- Order: RK order inside clusters. At cluster interfaces the coarse stages see the finer side
  to O(dt^2) (linear predictor) and the finer side sees the coarse one through the dense
  output (order 3 for RK4, 2 for SSP-RK3), so the local error there is O(dt^4) (RK4):
  third order in time, measured ~3 (tests/test_lts.py requires >= 2).
- Energy: no proof (no explicit RK is unconditionally energy stable; the reflux moves an
  O(dt^3) part of the interface energy flux in time). Measured on graded meshes with free
  sides (the coarse-step operator G built column by column): spectral radius <= 1 to
  round-off up to cfl = 1; the energy norm ||G||_M (largest singular value of
  M^1/2 G M^-1/2) is 1 to round-off at p = 1, cfl 0.5 (tests/test_lts.py). At p = 2-3 it
  exceeds 1 by 5e-6-5e-5 per coarse step, as global RK4 itself does at cfl 0.5 (9e-7-1e-5 per
  fine step: RK4 with upwind DG is not strongly stable there either), i.e. a comparable
  worst-case growth per unit time; in runs without load the energy never rises.

Why this scheme
---------------
- Grote, Mehlin & Mitkova, SIAM J. Sci. Comput. 37 (2015) A747 (LTS-RK) keep the full RK order
  through a polynomial-in-time coupling of the fine and coarse dofs and are stable in
  practice, but they are not flux-conservative and their multilevel form (Almquist & Mehlin,
  SIAM J. Sci. Comput. 39 (2017) A2020) needs masked operator applications on every level.
- The ADER-DG clustered LTS of Dumbser, Kaeser & Toro, Geophys. J. Int. 171 (2007) 695 and
  SeisSol (Breuer et al., ISC 2016; Uphoff et al., SC 2017) is conservative through
  time-integrated fluxes of a cell-local space-time predictor, but it is not an RK method:
  with one cluster it does not reduce to the project's DG-RK, and it replaces the kernels.
- Krivodonova, J. Comput. Phys. 229 (2010) 8537, and the predictor-corrector LTS of Hoang, Ju,
  Leng & Wang (Math. Comp. 2020, arXiv:1905.09705) keep RK inside regions, predict the
  interface data in time and correct the interface fluxes for conservation. The scheme here is
  of that family in the flux-register form of AMR: every cluster runs the unchanged RK kernels
  on its cell subset, the coupling is one predictor, one dense output and one register per
  cluster interface, and one cluster is exactly DG-RK.

Supported
---------
Inside the ``dg-rk`` method (``numerics.lts = true``; :class:`~fenics_rockfrac.methods.dg_rk.
DGRK` builds the clusters and steps with :class:`LTSRK`): every boundary kind, sources,
material regions and user terms on cells and boundary facets (the forms of
:class:`~fenics_rockfrac.dgsystem.DGSystem` restricted to each cluster), RK4 and SSP-RK3,
the C and NumPy kernels (not ``kernel = "ufl"`` nor a user interior flux: the clusters run the
bulk kernel; user terms on interior facets are refused), MPI (clusters decided per cell from
global data; the evaluation state's ghosts are updated at every cluster stage; two ranks
reproduce one to 1e-10). Interfaces: the two cells of an interface facet share a cluster
(the finer one's), and each cluster's stages carry the interface forms and rates of its own
interface facets and integrate their gap and slip rates; at the end of each of its steps
the cluster's points advance (gap, slip, contact, damage, friction) over that step, so an
interface point steps with its cells, as under the global step, whatever the clusters of
the other points (a crack's tip cells fine, the rest of it coarse). Nucleation: on every
crack insertion or vertex move the clusters are re-assigned for the same coarse step (cells
that became smaller go to finer, possibly new, clusters). Checkpoints: the coarse step is
the run's dt and the integrator keeps nothing between coarse steps but the state, so a
resumed run is bitwise the uninterrupted one in serial (tests/test_lts.py).

Not supported: ``kernel = "ufl"`` and user interior fluxes (no bulk kernel to run on a cell
subset), user terms on interior facets (a facet between clusters would be integrated by two
of them; refused with a message), and checkpoints resumed on another rank count are equal
only to round-off (as for global RK).

Cost
----
A stage of cluster k is one call of the C kernel for most clusters (:mod:`.lts_stage`:
evaluation state, bulk residual, power and inverse mass fused; only clusters with DOLFINx
terms, or under MPI, split it around the assembly and the ghost update), and the clusters'
forms drop every integral over boundary parts they do not touch, so the clusters away from
loads and interfaces assemble nothing. What remains above the ideal (each cell at its own
limit) is the rate-2 quantisation of the steps and the facets between clusters, which both
sides evaluate (benchmarks/lts.py, benchmarks/results/lts/).

Energy accounting: every stage's power z . R_k and the load/radiation rates of the cluster's
forms are integrated with its RK weights and its dt_k; a reflux adds its exact energy change
(y + Delta/2)^T M Delta. So ``integrals`` closes the balance to the time error, as for
:class:`~.rk.ExplicitRK`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.timestepping.clusters import (
    Cluster,
    assign_clusters,
    build_clusters,
    cell_limits,
)
from fenics_rockfrac.timestepping.lts_stage import ClusterStages
from fenics_rockfrac.timestepping.rk import TABLEAUX, EnergyIntegrals

if TYPE_CHECKING:
    from collections.abc import Callable

    from fenics_rockfrac.dgsystem import DGSystem
    from fenics_rockfrac.interface_set import InterfaceForms

__all__ = ["DENSE_OUTPUT", "LTSRK", "cluster_levels", "coarse_step"]


def _dense_rk4(th: float) -> np.ndarray:
    """Order-3 continuous extension of classical RK4: y(t + th dt) = y + dt sum b_i(th) k_i."""
    t2, t3 = th * th, th * th * th
    return np.array([th - 1.5 * t2 + 2 * t3 / 3, t2 - 2 * t3 / 3, t2 - 2 * t3 / 3,
                     -0.5 * t2 + 2 * t3 / 3])


def _dense_ssprk3(th: float) -> np.ndarray:
    """Order-2 continuous extension of Shu-Osher SSP-RK3 (c = 0, 1, 1/2)."""
    t2 = th * th
    return np.array([th - 5 * t2 / 6, t2 / 6, 2 * t2 / 3])


DENSE_OUTPUT = {4: _dense_rk4, 3: _dense_ssprk3}


def _allowed(system: DGSystem, frac: float, rk_order: int) -> np.ndarray:
    return frac * cell_limits(system.domain, system.degree, rk_order)


def coarse_step(system: DGSystem, frac: float, rate: int, cap: int, rk_order: int,
                t_end: float) -> float:
    """The coarsest cluster's step for a run to t_end.

    The finest step is the global DG-RK step ``frac`` x the global limit; a cell may step up
    to ``frac`` x its own limit. ``cap`` > 0 bounds the number of clusters; the coarsest step
    rate^(K-1) dt_0 is shortened to divide t_end.
    """
    from fenics_rockfrac.dgsystem import stability_limit

    d = system.domain
    dt0 = frac * stability_limit(d.h_min, d.c_max, system.degree, rk_order)
    allowed = _allowed(system, frac, rk_order)[: d.num_cells_owned]
    ratio = d.comm.allreduce(float(allowed.max(initial=dt0)), op=MPI.MAX) / dt0
    nk = 1 + int(math.floor(math.log(max(ratio, 1.0)) / math.log(rate) + 1e-9))
    if cap > 0:
        nk = min(nk, cap)
    n = max(1, math.ceil(t_end / (dt0 * rate ** (nk - 1)) - 1e-12))
    return t_end / n


def cluster_levels(system: DGSystem, frac: float, dt: float, rate: int,
                   rk_order: int) -> tuple[np.ndarray, int]:
    """Cluster per local cell and the number of clusters for a coarsest step dt."""
    assert system.bulk is not None
    return assign_clusters(system.domain, system.bulk.geo.fc,
                           _allowed(system, frac, rk_order), dt, rate)


class LTSRK(EnergyIntegrals):
    """Clustered LTS-RK stepping of a DG system (see the module docstring).

    Args:
        system: The DG system (bulk kernel C or NumPy).
        level: Cluster per local cell (owned then ghost), from :func:`cluster_levels`.
        nk: Number of clusters.
        dt: The coarsest cluster's step (the run's step).
        rate: Ratio of neighbouring clusters' steps.
        rk_order: 3 (SSP-RK3) or 4 (RK4).
        aux: With interfaces: called as ``aux(forms, t, dt_k, increment)`` at the end of
            every step of a cluster with interface facets (after its finer sub-steps and its
            reflux, so its cells hold their state at t), with that cluster's interface forms
            and the integral of their gap and slip rates over its step; it advances those
            points (:meth:`~fenics_rockfrac.interface_set.InterfaceSet.advance_part`).
        clusters: The clusters of this level assignment, if built already (reused).
    """

    def __init__(self, system: DGSystem, level: np.ndarray, nk: int, dt: float,
                 rate: int = 2, rk_order: int = 4,
                 aux: Callable[[InterfaceForms, float, float, np.ndarray], None] | None = None,
                 clusters: list[Cluster] | None = None) -> None:
        if rk_order not in TABLEAUX:
            raise ValueError(f"numerics.rk_order = {rk_order}")
        if system.bulk is None:
            raise SetupError("numerics.lts = true runs the bulk kernel on each cluster; it "
                             "cannot with a user interior flux or numerics.kernel = 'ufl'")
        self.system, self.rate, self.nk = system, int(rate), nk
        self.tab = TABLEAUX[rk_order]
        self.level = level
        self.clusters = clusters if clusters is not None else build_clusters(system, level, nk)
        self.st = ClusterStages(system, self.clusters, self.tab, DENSE_OUTPUT[rk_order],
                                self.rate)
        self.dt = 0.0
        self._set_dt(dt)
        self.t0 = [0.0] * nk
        self.integrals: dict[str, float] = {"power": 0.0, "work": 0.0, "radiated": 0.0}
        self.aux = aux
        self._pending: dict[int, Any] = {}
        self._has_rates = [cl.has_rates for cl in self.clusters]
        self._aux_k = [aux is not None and cl.interfaces for cl in self.clusters]
        self._plain = [not (r or a) for r, a in zip(self._has_rates, self._aux_k, strict=True)]
        self._b = tuple(float(x) for x in self.tab.b)
        self._c = tuple(float(x) for x in self.tab.c)
        d = system.domain
        steps = self.rate ** (nk - 1 - level[: d.num_cells_owned])
        self.cell_steps = int(d.comm.allreduce(int(steps.sum()), op=MPI.SUM))
        self.sizes = [int(d.comm.allreduce(cl.cells.size, op=MPI.SUM)) for cl in self.clusters]

    def _set_dt(self, dt: float) -> None:
        self.dt = dt
        self.dts = [dt / self.rate ** (self.nk - 1 - k) for k in range(self.nk)]
        self.st.set_steps(self.dts)

    # --- the recursion ----------------------------------------------------------------------
    def step(self, t: float, y: np.ndarray, dt: float) -> None:
        """Advance every cluster of y (array of the full local state) from t to t + dt."""
        if dt > self.dt * (1 + 1e-12):
            raise ValueError(f"LTS step {dt:.6g} above the clusters' coarsest step "
                             f"{self.dt:.6g}")
        if dt != self.dt:
            self._set_dt(dt)
        self.st.set_state(y)
        self._advance(self.nk - 1, t, 0, False)
        st = self.st
        if not st.serial:  # ghosts of the new state (every cluster's rows are owned)
            st.z[:] = y
            st.zvec.scatter_forward()
            y[:] = st.z

    def _advance(self, k: int, t: float, s: int, have_first: bool) -> None:
        """One step of cluster k from t (sub-step s of cluster k + 1), then its finer ones."""
        st, c, b = self.st, self._c, self._b
        dt = self.dts[k]
        self.t0[k] = t
        if not have_first:
            st.begin(k)
        if k > 0:  # the finer cluster's first stage: its predictor here, its stage 1 there
            st.begin(k - 1)
            self._pending[k - 1] = self._stage(k - 1, 0, 0, t)
        first = self._pending.pop(k) if have_first else self._stage(k, 0, s, t)
        inc = None
        if self._plain[k]:  # powers only (most clusters): no lists, no rates
            p = b[0] * first
            for i in range(1, len(c)):
                p += b[i] * st.stage(k, i, s, t + c[i] * dt)
            self.integrals["power"] += dt * p
            st.finish(k)
        else:
            stages = [first] + [self._stage(k, i, s, t + c[i] * dt) for i in range(1, len(c))]
            st.finish(k)
            inc = self._account(dt, stages)
        if k > 0:
            for j in range(self.rate):
                self._advance(k - 1, t + j * self.dts[k - 1], j, j == 0)
            self.integrals["power"] += st.reflux(k)
        if inc is not None:  # the cluster's interface points, over its step
            forms = self.clusters[k].forms
            assert self.aux is not None and forms is not None and forms.interface is not None
            self.aux(forms.interface, t + dt, dt, inc)

    def _stage(self, k: int, i: int, s: int, tau: float) -> Any:
        """Stage i of cluster k: its power, or (power, rates, gap rate) where it has those."""
        power = self.st.stage(k, i, s, tau)
        if self._plain[k]:
            return power
        rates = self.st.rates(k) if self._has_rates[k] else None
        aux = None
        forms = self.clusters[k].forms
        if self._aux_k[k] and forms is not None:
            aux = self.system.aux_rate(forms.interface)
        return power, rates, aux

    def _account(self, dt: float, stages: list[tuple[float, Any, Any]]) -> np.ndarray | None:
        """Book a step's powers and rates; return the integral of its gap rate (or None)."""
        b = self._b
        self.integrals["power"] += dt * sum(bi * st[0] for bi, st in zip(b, stages, strict=True))
        if stages[0][1] is not None:
            for key in stages[0][1]:
                self.integrals[key] = self.integrals.get(key, 0.0) + dt * sum(
                    bi * st[1][key] for bi, st in zip(b, stages, strict=True))
        if stages[0][2] is None:
            return None
        inc: np.ndarray = dt * np.sum([bi * st[2] for bi, st in zip(b, stages, strict=True)],
                                      axis=0)
        return inc

    # --- what summary.json reports ------------------------------------------------------------
    def info(self) -> dict[str, Any]:
        """Clusters, cells per cluster, their steps and the cell-steps of one coarse step."""
        return {"clusters": self.nk, "rate": self.rate, "cells": self.sizes,
                "cluster_dt": list(self.dts), "cell_steps_per_step": self.cell_steps}
