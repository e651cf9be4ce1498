"""The NumPy tent path, the reference the compiled tents are tested against.

The element matrices of every tetrahedron of a chunk are tabulated together
(:class:`~fenics_rockfrac.asdg.kernels.ElementKernels`), the boundary facets take their self
form and data from the solver's one dispatch
(:class:`~fenics_rockfrac.asdg.dispatch.BoundaryDispatch`), and the tents are solved as a stack
of dense systems (:func:`~fenics_rockfrac.asdg.systems.solve_tents`); interface facets go
through the store's mode iteration (:mod:`~fenics_rockfrac.asdg.contact`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from fenics_rockfrac.asdg.systems import Coupling, batch_tets, neighbour_block, solve_tents
from fenics_rockfrac.forms.boundary import boundary_kind

if TYPE_CHECKING:
    from fenics_rockfrac.asdg.contact import InterfaceStore
    from fenics_rockfrac.asdg.dispatch import BoundaryDispatch
    from fenics_rockfrac.asdg.energy import BoundaryEnergy
    from fenics_rockfrac.asdg.pitch import Batch, TentPitcher
    from fenics_rockfrac.asdg.probes import TentProbes
    from fenics_rockfrac.asdg.sources import Sources
    from fenics_rockfrac.asdg.tentmesh import TentMesh

__all__ = ["NumpyTents"]


class NumpyTents:
    """The tents of a chunk assembled and solved with NumPy.

    Args:
        mesh: The solver's shared state.
        dispatch: The boundary dispatch (self forms, data terms).
        pitcher: The tent pitcher (patches of the pitched vertices, the front's times).
        interfaces: The interface store (mode iteration, point fields).
        sources: The sources (loads of chunks over source cells).
        energy: The boundary energy.

    Attributes:
        probes: Where the solved tetrahedra's probe samples go (None: no probes).
    """

    def __init__(self, mesh: TentMesh, dispatch: BoundaryDispatch, pitcher: TentPitcher,
                 interfaces: InterfaceStore, sources: Sources, energy: BoundaryEnergy) -> None:
        self.mesh, self.dispatch, self.pitcher = mesh, dispatch, pitcher
        self.interfaces, self.sources, self.energy = interfaces, sources, energy
        self.probes: TentProbes | None = None  # the solver's probe samples (read only)

    def tets(self, batch: Batch) -> dict[str, np.ndarray]:
        """Tetrahedra of a batch of tents: cell, local vertex, tent, coordinates."""
        return batch_tets(self.mesh.x, self.mesh.cells, self.pitcher, batch)

    def solve(self, batch: Batch, trace: np.ndarray) -> int:
        """Assemble and solve every tent of an independent batch.

        Updates ``trace`` (nc, nb, 5) in place; returns the number of tetrahedra solved.
        """
        mesh, kern = self.mesh, self.mesh.kern
        T = self.tets(batch)
        cell, k, tent, X = T["cell"], T["k"], T["tent"], T["coords"]
        ne, nd = cell.size, mesh.nd
        mat = mesh.material[cell]
        const = np.column_stack([mat, mat, np.zeros((ne, 2))])
        A = kern.tabulate("volume", X, const)
        B = kern.tabulate("front", X, const, np.full(ne, 3))
        cprev = (mesh.P[k] @ trace[cell]).reshape(ne, nd)
        rhs = -(B @ cprev[:, :, None])[:, :, 0]
        A -= B
        src = self.sources.load(X, cell, k)
        if src is not None:
            rhs[src[0]] += src[1]
        couple: list[Coupling] = []
        itf: list[dict[str, Any]] = []
        bnd: list[tuple[int, str, np.ndarray, np.ndarray]] = []
        self._vertical(T, const, A, rhs, couple, itf, bnd)
        if not itf:
            sol = solve_tents(nd, tent, A, rhs, couple)
        else:
            sol, modes = self.interfaces.solve_with_modes(tent, A, rhs, couple, itf, X, cell,
                                                          cprev)
            self.interfaces.advance(itf, modes, X, sol, cell)
        c = sol.reshape(ne, mesh.nn, 5)
        trace[cell] = mesh.Q[k] @ c
        if self.probes is not None:
            self.probes.sample(cell, k, X, sol)
        self.sources.book_work(src, sol)
        for f, name, sel, parts in bnd:
            self.energy.book(X[sel], sol[sel], cell[sel], f, name, parts)
        return int(ne)

    def _vertical(self, T: dict[str, np.ndarray], const: np.ndarray, A: np.ndarray,
                  rhs: np.ndarray, couple: list[Coupling], itf: list[dict[str, Any]],
                  bnd: list[tuple[int, str, np.ndarray, np.ndarray]]) -> None:
        """Add the vertical facets' terms of the tetrahedra T to A, rhs, couple, itf and bnd.

        A and rhs in place; the couplings inside tents, the interface blocks and the boundary
        facets whose energy is booked appended. Vertical facets: 1 = over edge (v, b)
        (opposite a), 2 = over edge (v, a).
        """
        mesh, kern = self.mesh, self.mesh.kern
        cell, k, tent, X = T["cell"], T["k"], T["tent"], T["coords"]
        ne = cell.size
        key = tent * mesh.nc + cell
        srt = np.argsort(key)
        for f, lf in ((1, (k + 1) % 3), (2, (k + 2) % 3)):
            nb_cell = mesh.across[cell, lf]
            kind = mesh.kind[cell, lf]
            on_itf = mesh.iface[cell, lf]
            inner = nb_cell >= 0
            ii = np.flatnonzero(inner & (on_itf < 0))
            cm = const.copy()
            inn = np.flatnonzero(inner)
            cm[inn, 3:6] = mesh.material[nb_cell[inn]]
            fa = np.full(ne, f)
            if ii.size:
                A[ii] += kern.tabulate("vertical:bonded", X[ii], cm[ii], fa[ii])
            for name in mesh.boundary_names:
                sel = np.flatnonzero(~inner & (kind == name))
                if sel.size == 0:
                    continue
                parts = mesh.part[cell[sel], lf[sel]]
                kd = boundary_kind(name)
                A[sel] += kern.tabulate(f"vertical:{kd.self_kind}", X[sel],
                                        self.dispatch.self_constants(cm[sel], kd, parts), fa[sel])
                load = self.dispatch.data(X[sel], cm[sel], f, kd, parts)
                if load is not None:
                    rhs[sel] -= load
                if kd.energy != "none":
                    bnd.append((f, name, sel, parts))
            if ii.size:
                j, NE = neighbour_block(mesh, "vertical:neighbour", ii, nb_cell, tent, key, srt,
                                        X, cm, fa)
                couple.append((ii, j, NE))
            isel = np.flatnonzero(inner & (on_itf >= 0))
            if isel.size:
                itf.append(self.interfaces.blocks(isel, f, on_itf, nb_cell, tent, key, srt, X,
                                                  cm, fa, cell, lf))
