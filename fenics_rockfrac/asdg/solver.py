"""The aSDG solver: tents pitched by :mod:`~fenics_rockfrac.asdg.pitch`, solved one patch at a time.

State: per spatial triangle K, the trace of the last solution on the current front over K.
The front is affine over K and the solution is P_p in spacetime, so that trace is a spatial
P_p polynomial: it is stored as its values at the DG P_p Lagrange nodes of K, the dof layout of
the problem's mixed (v, sigma) space, so that on a flat front (an output time) the traces are a
DOLFINx state vector directly (:meth:`ASDGSolver.state`).

One tent (vertex v, patch triangles K_1..K_m) is m spacetime tetrahedra (v_old, a, b, v_new).
Its unknowns are the tetrahedra's P_p states; the equations are the element forms of
:mod:`fenics_rockfrac.forms.spacetime`:

    (volume - front[bottom] + sum_vertical self) c_j + sum_vertical neighbour E_ij c_i
        = -front[bottom] P c_prev - data[boundary] g,

with c_prev the stored trace extended constantly in time (exact: a P_p function of x is P_p on
the tetrahedron), E_ij the extension of the neighbour's polynomial to this tetrahedron's nodes,
and g the boundary data (exterior state, prescribed traction or velocity) at the nodes of DG
P_{p+1}. Tetrahedra over source cells add their source load to the right-hand side
(:mod:`~fenics_rockfrac.asdg.sources`). The tent's top facets are outflow: after the solve, the
new traces are read off them.
All tents of a batch (independent by construction) are solved together, in chunks: with
``kernel="c"`` (the default) one C call per chunk tabulates, assembles and solves every tent
(:mod:`~fenics_rockfrac.asdg.ctents`: structured block LU around each tent's ring or chain);
with ``kernel="numpy"`` (the reference, :class:`~fenics_rockfrac.asdg.numpy_tents.NumpyTents`)
the element matrices are tabulated together and the tents solved as a stack of dense systems
(:mod:`~fenics_rockfrac.asdg.systems`). Interface facets (:mod:`~fenics_rockfrac.asdg.contact`)
iterate their modes per tent; boundary energy (:mod:`~fenics_rockfrac.asdg.energy`) is
integrated per tent.

The solver is composed of parts, each owning its data and reading the shared, read-only
:class:`~fenics_rockfrac.asdg.tentmesh.TentMesh` (mesh arrays, facet kinds, material, the
reference tabulation): the pitcher (:class:`~fenics_rockfrac.asdg.pitch.TentPitcher`), the
boundary dispatch (:class:`~fenics_rockfrac.asdg.dispatch.BoundaryDispatch`, one for both
paths), the boundary energy and its ledger (:class:`~fenics_rockfrac.asdg.energy.
BoundaryEnergy`), the sources (:class:`~fenics_rockfrac.asdg.sources.Sources`), the interface
store (:class:`~fenics_rockfrac.asdg.contact.InterfaceStore`: modes, damage, gap) and the two
tent paths (:class:`~fenics_rockfrac.asdg.ctents.CompiledTents`,
:class:`~fenics_rockfrac.asdg.numpy_tents.NumpyTents`). The solver itself owns the traces and
the state layout.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from fenics_rockfrac.asdg.contact import InterfaceStore
from fenics_rockfrac.asdg.ctents import CompiledTents, has_c_code
from fenics_rockfrac.asdg.dispatch import BoundaryDispatch
from fenics_rockfrac.asdg.energy import BoundaryEnergy
from fenics_rockfrac.asdg.exterior import Exterior
from fenics_rockfrac.asdg.numpy_tents import NumpyTents
from fenics_rockfrac.asdg.pitch import Batch, TentPitcher
from fenics_rockfrac.asdg.probes import TentProbes
from fenics_rockfrac.asdg.sources import Sources
from fenics_rockfrac.asdg.tentmesh import TentMesh
from fenics_rockfrac.diagnostics import collapse_dg
from fenics_rockfrac.forms.boundary import boundary_kind

if TYPE_CHECKING:
    from fenics_rockfrac.dgspace import DGSpace
    from fenics_rockfrac.domain import Domain

__all__ = ["ASDGSolver"]

CHUNK = 256  # tents per stacked assembly and solve


class ASDGSolver:
    """Tent-by-tent spacetime DG on a (serial) DG space.

    Args:
        space: The DG space (its domain: mesh, material, boundary parts, interfaces; its layout
            is the one of the flat-front state).
        safety: Fraction of the causal front slope used by the pitcher.
        exterior: Exterior state for 'exact' boundaries (default: the scene's plane wave).
        kernel: "c" (tents compiled, :mod:`~fenics_rockfrac.asdg.ctents`) or "numpy" (the
            reference :meth:`solve`); default: the scene's numerics.kernel ("c" -> "c",
            otherwise "numpy"). A boundary kind the C kernel has no code for (a registered
            kind with its own self form or parameters, :func:`~fenics_rockfrac.asdg.ctents.
            has_c_code`) runs the whole solver on the NumPy path.
        t0: The flat front's time at the start (a solver built on a modified mesh continues
            from the time of the flat front where the mesh changed).
        max_height: The tallest tent allowed (s; the pitcher's cap, e.g. a load's period over
            the steps that resolve it).

    Boundary facets have one dispatch, shared by both paths (:attr:`dispatch`), read off each
    part's :class:`~fenics_rockfrac.forms.boundary.BoundaryKind`: the self form of the kind's
    trace part with the kind's parameters, the data part of the flux and the energy booking
    (:meth:`~fenics_rockfrac.asdg.energy.BoundaryEnergy.book`).

    Attributes:
        mesh: The shared state of the parts.
        pitcher, dispatch, energy, sources, interfaces: The parts.
        compiled, reference: The compiled and the NumPy tent paths.
        trace: (nc, nb, 5) the traces on the front.
        elements: Spacetime tetrahedra solved so far.
        probes: The probe samples read inside the tents (:meth:`sample_probes`; None: none).
    """

    def __init__(self, space: DGSpace, safety: float = 0.9, exterior: Exterior | None = None,
                 kernel: str | None = None, t0: float = 0.0,
                 max_height: float = math.inf) -> None:
        domain = space.domain
        if domain.comm.size > 1:
            raise ValueError("numerics.method = 'asdg' runs in serial only (use one MPI rank)")
        kinds = [boundary_kind(part.kind) for part in domain.parts]
        for part, kd in zip(domain.parts, kinds, strict=True):
            if part.count > 0 and not kd.runs_under("asdg"):
                raise ValueError(f"numerics.method = 'asdg': boundary kind {part.kind!r} is not "
                                 "supported")
        if kernel is None:
            kernel = "c" if domain.scene.numerics.kernel == "c" else "numpy"
        if kernel not in ("c", "numpy"):
            raise ValueError(f"aSDG kernel {kernel!r}: use 'c' or 'numpy'")
        if kernel == "c" and not all(has_c_code(kd) for prt, kd in zip(domain.parts, kinds,
                                                                       strict=True)
                                     if prt.count):
            kernel = "numpy"  # a kind without C code: the NumPy path runs it
        self.kernel = kernel
        self.space = space
        self.mesh = mesh = TentMesh.build(domain, space.degree)
        self.pitcher = TentPitcher(mesh.x, mesh.cells, domain.c_max, safety, t0=t0,
                                   max_height=max_height)
        self.dispatch = BoundaryDispatch(mesh, exterior)
        self.energy = BoundaryEnergy(mesh, self.dispatch)
        self.interfaces = InterfaceStore(mesh, self.dispatch, self.energy)
        self.index = self._layout()
        self.sources = Sources(mesh, self.energy.ledger)
        parts = (mesh, self.dispatch, self.pitcher, self.interfaces, self.sources, self.energy)
        self.compiled = CompiledTents(*parts)
        self.reference = NumpyTents(*parts)
        self.trace = self.from_state(space.initial_state())
        self.elements = 0
        self.probes: TentProbes | None = None

    # --- what the method, the tests and the benchmarks read ------------------------------
    @property
    def domain(self) -> Domain:
        """The domain."""
        return self.mesh.domain

    @property
    def p(self) -> int:
        """Polynomial degree."""
        return self.mesh.p

    @property
    def x(self) -> np.ndarray:
        """(nv, 2) vertex coordinates."""
        return self.mesh.x

    @property
    def cells(self) -> np.ndarray:
        """(nc, 3) triangles."""
        return self.mesh.cells

    @property
    def across(self) -> np.ndarray:
        """(nc, 3) the cell across each local edge (-1: boundary)."""
        return self.mesh.across

    @property
    def nn(self) -> int:
        """Nodes of a spacetime tetrahedron."""
        return self.mesh.nn

    @property
    def nd(self) -> int:
        """Unknowns of a spacetime tetrahedron."""
        return self.mesh.nd

    @property
    def X_tet(self) -> np.ndarray:
        """(nn, 3) nodes of the reference tetrahedron."""
        return self.mesh.X_tet

    @property
    def work(self) -> float:
        """Energy put in by loads, sources, crack-face pressures and a far state's traction."""
        return self.energy.ledger.work

    @property
    def radiated(self) -> float:
        """Energy through exact and absorbing boundaries."""
        return self.energy.ledger.radiated

    @property
    def dissipated(self) -> dict[str, float]:
        """Energy taken out by dissipative boundary parts, per ``boundary:<part>``."""
        return self.energy.ledger.dissipated

    @property
    def crack_work(self) -> float:
        """The crack-face pressures' share of :attr:`work`."""
        return self.energy.ledger.crack_work

    @property
    def source_work(self) -> float:
        """The sources' share of :attr:`work`."""
        return self.sources.work

    @property
    def source_tets(self) -> int:
        """Tetrahedra that carried a source term."""
        return self.sources.tets

    @property
    def source_seconds(self) -> float:
        """Time spent on source loads and their work."""
        return self.sources.seconds

    @property
    def gap(self) -> np.ndarray:
        """(n_edges, p + 1) normal gap at the interface edges' Gauss points."""
        return self.interfaces.gap

    @property
    def D(self) -> np.ndarray:
        """(n_edges, p + 1) damage at the interface edges' Gauss points."""
        return self.interfaces.D

    @property
    def eta(self) -> np.ndarray:
        """(n_edges, p + 1) contact fraction at the interface edges' Gauss points."""
        return self.interfaces.eta

    @property
    def s_bar(self) -> np.ndarray:
        """(n_edges, p + 1) strength at the interface edges' Gauss points."""
        return self.interfaces.s_bar

    def edge_points(self) -> np.ndarray:
        """(n_edges, p + 1, 2) coordinates of the Gauss points of the point fields."""
        return self.interfaces.edge_points()

    @property
    def mode_iterations(self) -> int:
        """Interface mode iterations so far."""
        return self.interfaces.mode_iterations

    @property
    def mode_unconverged(self) -> int:
        """Chunks whose interface modes did not repeat."""
        return self.interfaces.mode_unconverged

    @property
    def tent_solver(self) -> str:
        """The compiled path's tent solve ("structured", "lapack" or "dense")."""
        return self.compiled.tent_solver

    @tent_solver.setter
    def tent_solver(self, value: str) -> None:
        self.compiled.tent_solver = value

    @property
    def kernel_seconds(self) -> dict[str, float]:
        """Seconds spent in the C call: tabulation, assembly, solve (and trace update)."""
        return self.compiled.kernel_seconds

    # --- state ----------------------------------------------------------------------------
    def _layout(self) -> np.ndarray:
        """Index (cell, node, component) -> entry of the mixed state vector."""
        W = self.space.W
        nc, nb = self.mesh.nc, self.mesh.nb
        V, vmap = collapse_dg(W, 0)
        S, smap = collapse_dg(W, 1)
        vl, sl = V.dofmap.list[:nc], S.dofmap.list[:nc]
        vmap, smap = np.asarray(vmap).reshape(-1), np.asarray(smap).reshape(-1)
        idx = np.empty((nc, nb, 5), dtype=np.int64)
        idx[:, :, 0], idx[:, :, 1] = vmap[2 * vl], vmap[2 * vl + 1]
        # symmetric tensor block: xx, xy, yy (see kernels/reference.py)
        idx[:, :, 2], idx[:, :, 4], idx[:, :, 3] = smap[3 * sl], smap[3 * sl + 1], smap[3 * sl + 2]
        return idx

    def from_state(self, y: np.ndarray) -> np.ndarray:
        """Per-cell nodal values (nc, nb, 5) of a mixed state vector."""
        return np.asarray(y)[self.index].copy()

    def state(self) -> np.ndarray:
        """The traces as a mixed state vector (meaningful when the front is flat)."""
        W = self.space.W
        y = np.zeros(W.dofmap.index_map.size_local * W.dofmap.index_map_bs)
        y[self.index] = self.trace
        return y

    @property
    def time(self) -> float:
        """The front's time where it is flat (else its lowest time)."""
        return float(self.pitcher.t.min())

    def sample_probes(self, points: np.ndarray, cells: np.ndarray,
                      times: np.ndarray) -> TentProbes:
        """From now on read probes at ``points`` (in ``cells``) at ``times`` inside the tents.

        Both tent paths hand their solved tetrahedra to the returned
        :class:`~fenics_rockfrac.asdg.probes.TentProbes`; the times must lie ahead of the front.
        """
        times = np.asarray(times, dtype=float)
        if times.size and times[0] <= self.pitcher.t.max():
            raise ValueError(f"probe sample time {times[0]:g} is not ahead of the front "
                             f"({self.pitcher.t.max():g})")
        self.probes = TentProbes(self.x, self.cells, self.p, points, cells, times)
        self.compiled.probes = self.reference.probes = self.probes
        return self.probes

    # --- tents ----------------------------------------------------------------------------
    def advance(self, target: float, mode: str = "batched",
                rng: np.random.Generator | None = None) -> int:
        """Pitch and solve tents until the whole front is at ``target``; returns the tents.

        ``mode``: "batched" (all tents of a batch in stacked solves) or "sequential" (one tent
        at a time, in batch order or shuffled by ``rng``): the results agree, as tents of a
        batch are independent.
        """
        if mode not in ("batched", "sequential"):
            raise ValueError(f"mode = {mode!r}: use 'batched' or 'sequential'")
        if target < self.pitcher.t.max():
            raise ValueError(f"target {target:g} is behind the front ({self.pitcher.t.max():g})")
        n = 0
        while (b := self.pitcher.pitch(target)) is not None:
            order = np.arange(b.vertices.size)
            if rng is not None:
                order = rng.permutation(order)
            if mode == "batched":  # in chunks: memory and cache stay bounded on large meshes
                for ch in np.array_split(order, -(-order.size // CHUNK)):
                    self.solve(Batch(b.vertices[ch], b.t_old[ch], b.t_new[ch]))
            else:
                for i in order:
                    self.solve(Batch(b.vertices[i: i + 1], b.t_old[i: i + 1], b.t_new[i: i + 1]))
            self.pitcher.commit(b)
            n += b.vertices.size
        return n

    def solve(self, batch: Batch) -> None:
        """Assemble and solve every tent of an independent batch; update the traces.

        Through the compiled tents (``kernel="c"``) or the NumPy reference
        (:class:`~fenics_rockfrac.asdg.numpy_tents.NumpyTents`).
        """
        path = self.compiled if self.kernel == "c" else self.reference
        self.elements += path.solve(batch, self.trace)
