"""Between the run's distributed DOLFINx mesh and rank 0's serial mesh of the crack network.

Rank 0 keeps the whole mesh as a :class:`~fenics_rockfrac.remesh.TriMesh` whose cell rows are
the DOLFINx mesh's original (input) cell indices and whose vertex rows are its input node
indices, so that a state gathered by original cell index is the TriMesh's cell order. When the
network changes the mesh, the new DOLFINx mesh is created from the TriMesh's arrays on rank 0
and distributed (:func:`build_mesh`); its original indices are again the TriMesh rows.
Interface facet fields are matched by the coordinates of their Gauss points.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from mpi4py import MPI

if TYPE_CHECKING:
    from fenics_rockfrac.dgspace import DGSpace
    from fenics_rockfrac.domain import Domain
    from fenics_rockfrac.interface_set import InterfaceSet

__all__ = ["build_mesh", "gather_cells", "gather_mesh", "gather_points", "gauss_points",
           "scatter_cells", "set_points"]


def gather_mesh(domain: Domain) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Rank 0: (x, cells, region per cell, interface edges with labels) in input numbering."""
    msh, comm = domain.msh, domain.comm
    inp = np.asarray(msh.geometry.input_global_indices, dtype=np.int64)
    nc = domain.num_cells_owned
    orig = np.asarray(msh.topology.original_cell_index[:nc], dtype=np.int64)
    g = msh.geometry.dofmaps[0][:nc]
    edges = np.zeros((0, 3), dtype=np.int64)
    if domain.interfaces is not None:
        from dolfinx import mesh as dmesh

        fmap = msh.topology.index_map(1)
        rows = []
        for label, facets in enumerate(domain.interfaces.facets):
            f = facets[facets < fmap.size_local]
            if f.size:
                nodes = dmesh.entities_to_geometry(msh, 1, f.astype(np.int32))
                rows.append(np.column_stack([inp[nodes], np.full(len(f), label)]))
        if rows:
            edges = np.concatenate(rows)
    parts = comm.gather((inp, msh.geometry.x[:, :2].copy(), orig, inp[g],
                         domain.cell_region[:nc], edges), root=0)
    if comm.rank != 0:
        return None
    assert parts is not None
    ids = np.concatenate([p[0] for p in parts])
    x = np.zeros((int(ids.max()) + 1, 2))
    x[ids] = np.concatenate([p[1] for p in parts])
    o = np.concatenate([p[2] for p in parts])
    cells = np.zeros((o.size, 3), dtype=np.int64)
    cells[o] = np.concatenate([p[3] for p in parts])
    region = np.zeros(o.size, dtype=np.int64)
    region[o] = np.concatenate([p[4] for p in parts])
    return x, cells, region, np.concatenate([p[5] for p in parts])


def gather_cells(space: DGSpace, y: np.ndarray) -> np.ndarray | None:
    """Rank 0: the DG coefficients of every cell (rows: original cell index)."""
    d = space.domain
    nc = d.num_cells_owned
    orig = np.asarray(space.msh.topology.original_cell_index[:nc], dtype=np.int64)
    parts = d.comm.gather((orig, y[space.W.dofmap.list[:nc]]), root=0)
    if d.comm.rank != 0 or parts is None:
        return None
    o = np.concatenate([p[0] for p in parts])
    out = np.zeros((o.size, parts[0][1].shape[1]))
    out[o] = np.concatenate([p[1] for p in parts])
    return out


def scatter_cells(space: DGSpace, coeffs: np.ndarray) -> np.ndarray:
    """The DG state vector of every local cell (owned and ghost) from rows by original index."""
    d = space.domain
    orig = np.asarray(space.msh.topology.original_cell_index[: d.num_cells_local],
                      dtype=np.int64)
    y = space.new_vector().array.copy()
    y[space.W.dofmap.list[: d.num_cells_local]] = coeffs[orig]
    return y


def gather_points(itf: InterfaceSet) -> tuple[np.ndarray, dict[str, np.ndarray]] | None:
    """Rank 0: coordinates and facet-field values (D, eta, gap, s_bar, slip) of every point."""
    n = itf.n_owned
    xy = itf.point_coordinates()[:n]
    vals = {k: getattr(itf, k).x.array[:n].copy() for k in ("D", "eta", "gap", "s_bar", "slip")}
    parts = itf.comm.gather((xy, vals), root=0)
    if itf.comm.rank != 0:
        return None
    return (np.concatenate([p[0] for p in parts]),
            {k: np.concatenate([p[1][k] for p in parts]) for k in vals})


def gauss_points(mesh: Any, degree: int) -> np.ndarray:
    """(k, p + 1, 2) Gauss points of every crack edge (``crack_edges()`` order, a to b)."""
    import basix

    from fenics_rockfrac.compat import quadrature

    s, _ = quadrature(basix.CellType.interval, 2 * degree + 1)
    ce, _ = mesh.crack_edges()
    a, b = mesh.x[ce[:, 0]], mesh.x[ce[:, 1]]
    return a[:, None, :] + s[None, :, 0, None] * (b - a)[:, None, :]


def match(points: np.ndarray, at: np.ndarray, scale: float) -> np.ndarray:
    """Index into ``points`` of the point nearest each of ``at`` (all within 1e-8 scale)."""
    from scipy.spatial import cKDTree

    if not len(at):
        return np.zeros(0, dtype=np.int64)
    d, j = cKDTree(points).query(at)
    if np.any(d > 1e-8 * scale):
        raise RuntimeError(f"crack facet points do not match (off by {d.max():.3g})")
    return np.asarray(j, dtype=np.int64)


def set_points(itf: InterfaceSet, coords: np.ndarray, values: dict[str, np.ndarray],
               scale: float) -> None:
    """Facet fields of the interface set from values at coordinates (every local point)."""
    j = match(coords, itf.point_coordinates(), scale)
    for k, v in values.items():
        getattr(itf, k).x.array[:] = v[j]
    itf.update_friction()  # k of the moved slip


def build_mesh(comm: MPI.Comm, x: np.ndarray | None, cells: np.ndarray | None) -> Any:
    """The distributed DOLFINx mesh of arrays given on rank 0 (rows = original indices)."""
    import basix.ufl
    import ufl
    from dolfinx import mesh as dmesh

    e = ufl.Mesh(basix.ufl.element("Lagrange", "triangle", 1, shape=(2,)))
    if comm.rank != 0 or x is None or cells is None:
        x, cells = np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64)
    part = dmesh.create_cell_partitioner(dmesh.GhostMode.shared_facet, 2)  # type: ignore[call-arg, unused-ignore]
    return dmesh.create_mesh(comm, np.asarray(cells, dtype=np.int64), e,
                             np.asarray(x, dtype=float), part)
