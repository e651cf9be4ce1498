"""Diagnostics: probes (seismograms), the energy history and the interface samples.

Everything here is reduced over MPI ranks (the same on every rank).

A probe point is evaluated in exactly one cell on exactly one rank: among the owned cells
containing it (on any rank), the one with the smallest *original* (input-mesh) index. That
choice does not depend on the partition, so serial and parallel runs record the same trace.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from dolfinx import fem, geometry
from mpi4py import MPI

if TYPE_CHECKING:
    from fenics_rockfrac.scene.schema import Scene

__all__ = ["INTERFACE_QUANTITIES", "EnergyHistory", "InterfaceLog", "Probes", "StateViews",
           "collapse_dg", "locate_probes"]

PROBE_FIELDS = ("vx", "vy", "sxx", "syy", "sxy")
# what interfaces.csv holds per interface and sampled time (InterfaceSet.sample computes them)
INTERFACE_QUANTITIES = ("length", "mean_D", "min_gap", "mean_gap", "max_gap", "mean_sBn",
                        "mean_sn", "mean_st")


def collapse_dg(W: fem.FunctionSpace, i: int) -> tuple[fem.FunctionSpace, np.ndarray]:
    """Sub-space i of a mixed discontinuous space as a space of its own, and its dof map.

    What ``W.sub(i).collapse()`` returns (map[k]: W's local dof of the new space's local dof
    k, owned and ghost), built cell by cell: in a discontinuous space every dof belongs to one
    cell, so no global renumbering is needed (DOLFINx's collapse of a mixed space takes a
    minute at 6e4 cells and grows faster than the mesh).
    """
    sub = W.sub(i)
    V = fem.functionspace(W.mesh, sub.ufl_element())
    bs = V.dofmap.bs
    msh = W.mesh
    nc = msh.topology.index_map(2).size_local + msh.topology.index_map(2).num_ghosts
    vl = np.asarray(V.dofmap.list[:nc], dtype=np.int64)
    mine = (vl[:, :, None] * bs + np.arange(bs)).reshape(nc, -1)  # node-major, as sub's
    parent = np.asarray(sub.dofmap.list[:nc], dtype=np.int64)
    im = V.dofmap.index_map
    out = np.full((im.size_local + im.num_ghosts) * bs, -1, dtype=np.int64)
    out[mine] = parent
    if out.size and out.min() < 0:
        raise RuntimeError(f"sub-space {i} is not discontinuous: use W.sub(i).collapse()")
    return V, out


class StateViews:
    """Velocity, stress and displacement Functions of a state (probes, fields, figures).

    Built from a mixed DG space (its sub-spaces, :func:`collapse_dg`, mirroring the state, see
    :meth:`update`; the displacement lives in the velocity's space) or, with :meth:`of`, from
    existing Functions (e.g. CG-Newmark's velocity, the stress of its displacement and the
    displacement itself).
    """

    u: fem.Function | None = None

    def __init__(self, W: fem.FunctionSpace | None = None) -> None:
        if W is None:
            return
        V, self.v_map = collapse_dg(W, 0)
        S, self.s_map = collapse_dg(W, 1)
        self.v = fem.Function(V, name="velocity")
        self.sigma = fem.Function(S, name="stress")
        self.u = fem.Function(V, name="displacement")

    @classmethod
    def of(cls, v: fem.Function, sigma: fem.Function,
           u: fem.Function | None = None) -> StateViews:
        """Views that are the given Functions."""
        out = cls()
        out.v, out.sigma, out.u = v, sigma, u
        return out

    def update(self, y: np.ndarray, u: np.ndarray | None = None) -> None:
        """Copy the mixed state array (and the displacement, velocity layout) into the views."""
        self.v.x.array[:] = y[self.v_map]
        self.sigma.x.array[:] = y[self.s_map]
        if u is not None and self.u is not None:
            self.u.x.array[:] = u


def locate_probes(msh: Any, names: list[str], points: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cell each probe is read in (see the module: one owned cell on one rank).

    Args:
        msh: The mesh.
        names: Probe names (for the error).
        points: (n, 2) coordinates.

    Returns:
        (n, 3) points, the probes this rank reads and their local cells.

    Raises:
        SetupError: naming the probes outside the mesh.
    """
    comm = msh.comm
    n = len(names)
    pts = np.zeros((n, 3))
    if n:
        pts[:, :2] = np.asarray(points, dtype=float).reshape(n, 2)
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
        from fenics_rockfrac.errors import SetupError

        raise SetupError(f"probe(s) {', '.join(missing)} lie outside the mesh")
    mine = np.flatnonzero(best == gbest)
    return pts, mine, local_cell[mine]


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
        self.comm = msh.comm
        self.points, self.mine, self.cells = locate_probes(msh, self.names, points)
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

    def extend(self, times: np.ndarray, values: np.ndarray) -> None:
        """Append samples a method read itself.

        Args:
            times: (m,) their times.
            values: (m, n, 5) in :data:`PROBE_FIELDS` order (the same on every rank).
        """
        for t, row in zip(np.asarray(times), np.asarray(values), strict=True):
            self.times.append(float(t))
            self.rows.append(np.asarray(row, dtype=float).ravel())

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

    def record(self, t: float, kin: float, strain: float, work: float, radiated: float,
               dissipated: float) -> None:
        """Append one row."""
        self.rows.append((t, kin, strain, work, radiated, dissipated))

    def array(self) -> np.ndarray:
        """The history as an array (rows, 6)."""
        return np.array(self.rows).reshape(-1, len(self.header))


class InterfaceLog:
    """The interface samples of a run (interfaces.csv) in long format.

    A row per sampled time and interface, so the width stays fixed whatever the number of
    interfaces and cracks.
    Columns ``t``, ``interface`` (the interface's index: the scene's ``[[interface]]`` tables
    first, then the nucleated cracks in the order they appeared, crack k being interface
    n_scene + k; the order of summary.json's ``interfaces``) and :data:`INTERFACE_QUANTITIES`:
    its length, the length-weighted means of D and of the gap with the gap's minimum and
    maximum, and the means of the bonded normal traction ``sB_n`` and of the target tractions
    ``s_n``, ``s_t`` (along the piece's normal e_n and its tangent e). An interface appears from
    the first sample after it exists.
    """

    header = ("t", "interface", *INTERFACE_QUANTITIES)

    def __init__(self) -> None:
        self.blocks: list[np.ndarray] = []

    def record(self, t: float, values: np.ndarray) -> None:
        """Append one sample: ``values`` (interfaces, quantities) at time t."""
        v = np.asarray(values, dtype=float).reshape(-1, len(INTERFACE_QUANTITIES))
        n = v.shape[0]
        self.blocks.append(np.column_stack([np.full(n, t), np.arange(n, dtype=float), v]))

    @property
    def times(self) -> list[float]:
        """The sampled times."""
        return [float(b[0, 0]) for b in self.blocks if b.size]

    def array(self) -> np.ndarray:
        """Every row, (rows, len(header))."""
        if not self.blocks:
            return np.zeros((0, len(self.header)))
        return np.concatenate(self.blocks)

    def restore(self, rows: np.ndarray) -> None:
        """The samples of :meth:`array` (from a checkpoint)."""
        rows = np.asarray(rows, dtype=float).reshape(-1, len(self.header))
        cut = np.flatnonzero(np.diff(rows[:, 0]) != 0) + 1
        self.blocks = [b for b in np.split(rows, cut) if b.size]

    def series(self, interface: int, quantity: str) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) of one quantity of one interface, over the samples that hold it."""
        rows = self.array()
        rows = rows[rows[:, 1] == interface]
        return rows[:, 0], rows[:, self.header.index(quantity)]


class ExactError:
    """Relative error of views (v, sigma) against the scene's plane wave.

    ``energy``: of (v, sigma) in the energy norm; ``velocity``: of v in the rho-weighted L2
    norm. The same forms serve every method (DG, the CG velocity and stress of u, aSDG's flat
    fronts), integrated with degree 2p + 4.
    """

    def __init__(self, views: StateViews, scene: Scene, mat: Any, degree: int) -> None:
        import ufl

        from fenics_rockfrac import forms as F
        from fenics_rockfrac.dgspace import plane_wave_state

        msh = views.v.function_space.mesh
        self.comm = msh.comm
        self.t = fem.Constant(msh, 0.0)
        x = ufl.SpatialCoordinate(msh)
        v_ex, s_ex = plane_wave_state(scene, x, self.t, mat)
        dxq = ufl.Measure("dx", msh, metadata={"quadrature_degree": 2 * degree + 4})
        ke, se = F.energy_density(views.v - v_ex, views.sigma - s_ex, mat)
        kr, sr = F.energy_density(v_ex, s_ex, mat)
        self.forms = {"energy": (fem.form((ke + se) * dxq), fem.form((kr + sr) * dxq)),
                      "velocity": (fem.form(ke * dxq), fem.form(kr * dxq))}

    def __call__(self, t: float, norm: str = "energy") -> float:
        """The relative error at time t (the views hold the state at t)."""
        import math

        from fenics_rockfrac.compat import set_constant

        set_constant(self.t, t)
        e, r = (self.comm.allreduce(fem.assemble_scalar(f), op=MPI.SUM)
                for f in self.forms[norm])
        return math.sqrt(e / r)
