"""Diagnostics: probes (seismograms) and the energy history, reduced over MPI ranks.

A probe point is evaluated in exactly one cell on exactly one rank: among the owned cells
containing it (on any rank), the one with the smallest *original* (input-mesh) index. That
choice does not depend on the partition, so serial and parallel runs record the same trace.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from dolfinx import fem, geometry
from mpi4py import MPI

__all__ = ["EnergyHistory", "Probes", "StateViews"]

PROBE_FIELDS = ("vx", "vy", "sxx", "syy", "sxy")


class StateViews:
    """Collapsed velocity and stress Functions that mirror the mixed state (for eval, output)."""

    def __init__(self, W: fem.FunctionSpace) -> None:
        V, self.v_map = W.sub(0).collapse()
        S, self.s_map = W.sub(1).collapse()
        self.v = fem.Function(V, name="velocity")
        self.sigma = fem.Function(S, name="stress")

    def update(self, y: np.ndarray) -> None:
        """Copy the state array into the views."""
        self.v.x.array[:] = y[self.v_map]
        self.sigma.x.array[:] = y[self.s_map]


class Probes:
    """Receivers recording velocity and stress at fixed points over time.

    Args:
        views: The state views to evaluate.
        names: Probe names.
        points: Array (n, 2) of coordinates.
    """

    def __init__(self, views: StateViews, names: list[str], points: np.ndarray) -> None:
        self.views = views
        self.names = list(names)
        msh = views.v.function_space.mesh
        comm = msh.comm
        self.comm = comm
        n = len(names)
        pts = np.zeros((n, 3))
        if n:
            pts[:, :2] = np.asarray(points, dtype=float).reshape(n, 2)
        self.points = pts
        nc = msh.topology.index_map(msh.topology.dim).size_local
        tree = geometry.bb_tree(msh, msh.topology.dim, entities=np.arange(nc, dtype=np.int32))
        cand = geometry.compute_collisions_points(tree, pts)
        coll = geometry.compute_colliding_cells(msh, cand, pts)
        orig = np.asarray(msh.topology.original_cell_index)
        big = np.iinfo(np.int64).max
        best = np.full(n, big, dtype=np.int64)
        local_cell = np.full(n, -1, dtype=np.int32)
        for i in range(n):
            cells = coll.links(i)
            cells = cells[cells < nc]
            if cells.size:
                j = int(np.argmin(orig[cells]))
                best[i], local_cell[i] = orig[cells[j]], cells[j]
        gbest = np.zeros_like(best)
        comm.Allreduce(best, gbest, op=MPI.MIN)
        missing = [names[i] for i in range(n) if gbest[i] == big]
        if missing:
            raise ValueError(f"probe(s) {', '.join(missing)} lie outside the mesh")
        self.mine = np.flatnonzero(best == gbest)
        self.cells = local_cell[self.mine]
        self.times: list[float] = []
        self.rows: list[np.ndarray] = []

    def record(self, t: float) -> None:
        """Evaluate every probe at the views' current state (collective)."""
        vals = np.zeros((len(self.names), 5))
        if self.mine.size:
            pts = self.points[self.mine]
            v = self.views.v.eval(pts, self.cells).reshape(-1, 2)
            s = self.views.sigma.eval(pts, self.cells).reshape(-1, 4)
            vals[self.mine] = np.column_stack([v, s[:, 0], s[:, 3], s[:, 1]])
        total = np.zeros_like(vals)
        self.comm.Allreduce(vals, total, op=MPI.SUM)
        self.times.append(t)
        self.rows.append(total.ravel())

    def table(self) -> tuple[list[str], np.ndarray]:
        """Header and data (one row per recorded time) of the seismogram."""
        header = ["t"] + [f"{n}.{f}" for n in self.names for f in PROBE_FIELDS]
        if not self.rows:
            return header, np.zeros((0, len(header)))
        data = np.column_stack([np.array(self.times), np.array(self.rows)])
        return header, data

    def series(self, name: str, fld: str) -> np.ndarray:
        """Time series of one field of one probe."""
        i = self.names.index(name) * 5 + PROBE_FIELDS.index(fld)
        return np.array([r[i] for r in self.rows])


class EnergyHistory:
    """Energies over time: kinetic, strain, work, radiated and dissipated."""

    header = ("t", "kinetic", "strain", "work", "radiated", "dissipated")

    def __init__(self) -> None:
        self.rows: list[tuple[float, ...]] = []

    def record(self, t: float, kin: float, strain: float, integrator: Any) -> None:
        """Append one row."""
        self.rows.append((t, kin, strain, integrator.work, integrator.radiated,
                          integrator.dissipated))

    def array(self) -> np.ndarray:
        """The history as an array (rows, 6)."""
        return np.array(self.rows).reshape(-1, len(self.header))
