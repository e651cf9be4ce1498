"""``dg-rk``: DG in space with explicit Runge-Kutta (SSP-RK3 or RK4) and compiled kernels.

The step is ``numerics.cfl`` times the limit C(p, RK) h_min / (c_d (2p+1)) of the smallest
cell (:func:`~fenics_rockfrac.dgsystem.stability_limit`), or a fixed ``numerics.dt``, refused
above the limit before stepping starts. Interfaces advance their gap with the RK stages and
their eta and D between steps. With nucleation the method is handed each modified domain and
rebuilds its system on it (:meth:`DGRK.rebuild`); it stays ``dg-rk`` through every crack.

With ``numerics.lts = true`` the same system is stepped by clustered local time stepping
(:mod:`fenics_rockfrac.timestepping.lts`): cells are grouped by their own limit, the run's
step (:meth:`DGRK.target_dt`) is the coarsest cluster's, fixed at the start (shortened to
divide t_end), and the clusters are re-assigned for that same step whenever the mesh changes
(:meth:`DGRK.rebuild`, :meth:`DGRK.refresh_geometry`). summary.json then holds ``lts``: the
clusters, their cells and steps, the cell-steps taken and the ideal speed-ups.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.dgspace import DGSpace
from fenics_rockfrac.dgsystem import DGSystem, stability_limit
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.formcache import FormCache
from fenics_rockfrac.forms.user import Extensions
from fenics_rockfrac.interface_set import InterfaceForms, InterfaceSet
from fenics_rockfrac.methods.base import DGStateMethod
from fenics_rockfrac.timestepping import ExplicitRK
from fenics_rockfrac.timestepping.clusters import cell_limits
from fenics_rockfrac.timestepping.lts import LTSRK, cluster_levels, coarse_step

__all__ = ["DGRK", "transfer_interface_fields"]


def transfer_interface_fields(old: InterfaceSet | None, new: InterfaceSet | None) -> None:
    """Copy D, eta, gap, s_bar and slip from old points to the same points of ``new``.

    Points are matched by position; the rupture records move with them and k follows the
    copied slip.
    """
    if new is None or old is None:
        return
    index = {(round(a, 12), round(b, 12)): i
             for i, (a, b) in enumerate(old.point_coordinates())}
    for j, (a, b) in enumerate(new.point_coordinates()):
        i = index.get((round(a, 12), round(b, 12)))
        if i is not None:
            for name in ("D", "eta", "gap", "s_bar", "slip"):
                getattr(new, name).x.array[j] = getattr(old, name).x.array[i]
            new.rupture_time[j] = old.rupture_time[i]
            new.peak_rate[j] = old.peak_rate[i]
            new.slip_rate[j] = old.slip_rate[i]
    new.update_friction(old._t)
    if [s for s, _ in new.stations] == [s for s, _ in old.stations]:  # the series go on
        new.station_times, new.station_rows = old.station_times, old.station_rows


class DGRK(DGStateMethod):
    """DG-RK on a domain.

    Args:
        domain: The domain.
        extensions: User terms / interior flux.
    """

    name: ClassVar[str] = "dg-rk"

    def __init__(self, domain: Domain, extensions: Extensions | None = None) -> None:
        super().__init__(domain, extensions)
        num = domain.scene.numerics
        self.degree, self.rk_order = int(num.degree), int(num.rk_order)
        self.space = DGSpace(domain, self.degree, num.kernel)
        limit = self.dt_limit
        if num.dt > limit:
            raise SetupError(
                f"numerics.dt = {num.dt:.4g} s exceeds the explicit stability limit "
                f"{limit:.4g} s (RK{self.rk_order}, degree {self.degree}, smallest cell "
                f"{domain.h_min:.3g} m, c_d = {domain.c_max:.4g} m/s); use numerics.dt <= "
                f"{limit:.4g} or numerics.dt = 0 with numerics.cfl")
        self.lts_dt: float | None = None  # the coarsest cluster's step (numerics.lts)
        self.form_cache = FormCache()  # the forms' kernels, compiled once for every rebuild
        self._build()
        self.y = self.space.initial_state()
        self.integrals = {"power": 0.0, "work": 0.0, "radiated": 0.0}

    def _build(self) -> None:
        self.system = DGSystem(self.space, self.extensions, self.form_cache)
        itf = self.system.interfaces
        self.rk: ExplicitRK | LTSRK
        if self.scene.numerics.lts:
            self.rk = self._lts()
            return
        self.rk = ExplicitRK(self.rk_order, self.space.new_vector, self.system.rhs,
                             self.system.rates, stage=self.space.q.x,
                             aux=self.system.aux_rate if itf is not None else None)

    def _lts(self, old: LTSRK | None = None) -> LTSRK:
        """The LTS integrator on the current mesh, for the coarse step fixed at the start.

        ``old``: the integrator of the same system before vertices moved; where the cells keep
        their clusters, its clusters and their compiled forms are reused (forms read the
        geometry when they are assembled).
        """
        num = self.scene.numerics
        frac = self._global_dt() / self.dt_limit
        if self.lts_dt is None:
            self.lts_dt = coarse_step(self.system, frac, num.lts_rate, num.lts_clusters,
                                      self.rk_order, self.scene.scene.t_end)
        level, nk = cluster_levels(self.system, frac, self.lts_dt, num.lts_rate, self.rk_order)
        same = (old is not None and old.system is self.system and old.nk == nk
                and bool(self.domain.comm.allreduce(np.array_equal(old.level, level),
                                                    op=MPI.LAND)))
        return LTSRK(self.system, level, nk, self.lts_dt, num.lts_rate, self.rk_order,
                     aux=self._cluster_points if self.system.interfaces is not None else None,
                     clusters=old.clusters if same and old is not None else None)

    def _cluster_points(self, forms: InterfaceForms, t: float, dt: float,
                        increment: np.ndarray) -> None:
        """LTS: a cluster's interface points over its step ending at t (its cells are at t)."""
        itf = self.system.interfaces
        assert itf is not None
        q = self.space.q.x
        q.array[:] = self.y  # the forms read the state Function (the stage state until now)
        if self.domain.comm.size > 1:
            q.scatter_forward()
        self.system.set_time(t)
        itf.advance_part(dt, increment, forms)

    @property
    def dt_limit(self) -> float:
        """The explicit stability limit on the current mesh."""
        return stability_limit(self.domain.h_min, self.domain.c_max, self.degree, self.rk_order)

    def _global_dt(self) -> float:
        num = self.scene.numerics
        return num.cfl * self.dt_limit if num.dt <= 0 else min(num.dt, self.dt_limit)

    def target_dt(self) -> float:
        """Cfl x limit, or numerics.dt capped at the limit (a modified mesh can lower it).

        With local time stepping: the coarsest cluster's step, the same through every mesh
        change (the clusters follow the mesh instead).
        """
        if self.lts_dt is not None:
            return self.lts_dt
        return self._global_dt()

    def step(self, t: float, dt: float) -> None:
        """One RK step (or one coarse LTS step); then the interfaces' gap, eta and D."""
        self.rk.integrals = self.integrals
        self.rk.step(t, self.y, dt)
        if isinstance(self.rk, LTSRK):  # in the integrals, so that checkpoints carry it
            self.integrals["lts_cell_steps"] = (self.integrals.get("lts_cell_steps", 0.0)
                                                + self.rk.cell_steps)
        itf = self.system.interfaces
        if itf is not None:
            self.space.q.x.array[:] = self.y
            self.system.set_time(t + dt)
            if isinstance(self.rk, LTSRK):  # the points advanced with their clusters' steps
                itf.record_stations()
            else:
                assert self.rk.aux_increment is not None
                itf.after_step(dt, self.rk.aux_increment)
        self.count_step()

    @property
    def interfaces(self) -> InterfaceSet | None:
        """The interface fields."""
        return self.system.interfaces

    def rebuild(self, domain: Domain, coeffs: np.ndarray | None = None) -> None:
        """Continue on ``domain``: the same mesh with more interfaces, or a new mesh.

        On the same mesh the state and the facet fields carry over (fields by position). On a
        new mesh ``coeffs`` holds the DG coefficients by original cell index (the caller then
        sets the facet fields); without them the state is left zero for a restore.
        """
        old = self.system.interfaces
        y = self.y
        same = domain.msh is self.domain.msh
        self.domain = domain
        self.space = DGSpace(domain, self.degree, self.scene.numerics.kernel)
        self._build()
        if same:
            if self.space.new_vector().array.size != y.size:
                raise RuntimeError("rebuild changed the dof layout")
            transfer_interface_fields(old, self.system.interfaces)
            self.y = y
            return
        if coeffs is not None:
            from fenics_rockfrac.cracks.mirror import scatter_cells

            self.y = scatter_cells(self.space, coeffs)
        else:
            self.y = self.space.new_vector().array.copy()

    def refresh_geometry(self) -> None:
        """Vertices moved: mass, kernels and the step limit re-read the cells.

        With local time stepping the clusters are re-assigned (same coarse step).
        """
        self.system.refresh_geometry()
        if isinstance(self.rk, LTSRK):
            self.rk = self._lts(self.rk)

    def model_terms(self) -> list[str]:
        """The assembled terms."""
        return self.system.model_terms()

    def summary(self) -> dict[str, Any]:
        """dt_limit, degree, rk_order, dofs; with local time stepping ``lts``."""
        out: dict[str, Any] = {"dt_limit": self.dt_limit, "degree": self.degree,
                               "rk_order": self.rk_order, "dofs": self.space.num_dofs,
                               "h_min": self.domain.h_min}
        if isinstance(self.rk, LTSRK):
            out["lts"] = self.lts_summary()
        return out

    def lts_summary(self) -> dict[str, Any]:
        """The clusters (of the current mesh) and the cell-steps of the run so far.

        ``ideal_speedup_own``: the global step's cell-steps over the sum of every cell's own
        steps (each cell at its own limit, the bound of any LTS); ``ideal_speedup_clusters``:
        over the cell-steps of one coarse step of these clusters (what the clusters can
        achieve at best). Both for one unit of time on the current mesh.
        """
        assert isinstance(self.rk, LTSRK)
        d = self.domain
        frac = self._global_dt() / self.dt_limit
        own = 1.0 / (frac * cell_limits(d, self.degree, self.rk_order)[: d.num_cells_owned])
        own_sum = d.comm.allreduce(float(own.sum()), op=MPI.SUM)
        glob = d.num_cells / self._global_dt()
        return {**self.rk.info(), "cell_steps": int(self.integrals.get("lts_cell_steps", 0)),
                "ideal_speedup_own": glob / own_sum,
                "ideal_speedup_clusters": glob / (self.rk.cell_steps / self.rk.dt)}
