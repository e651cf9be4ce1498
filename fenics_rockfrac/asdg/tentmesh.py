"""What every part of the tent solver reads: mesh arrays, facet kinds, material, reference data.

One :class:`TentMesh` is built per solver from the domain and the degree and then only read:
the triangles and their neighbours across each local edge, the boundary kind and part of each
boundary edge, the interface of each interface edge, the material per cell, the element
kernels and the reference tabulations mapping a tetrahedron's P_p state to the traces on its
bottom (``P``) and top (``Q``) facets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fenics_rockfrac.asdg.kernels import ElementKernels, reference_points, tabulate_reference

if TYPE_CHECKING:
    from fenics_rockfrac.domain import Domain

__all__ = ["TentMesh"]


@dataclass(frozen=True)
class TentMesh:
    """The shared, read-only state of the tent solver's parts.

    Attributes:
        domain: The domain (mesh, material, boundary parts, interfaces, scene).
        p: Polynomial degree.
        x: (nv, 2) vertex coordinates.
        cells: (nc, 3) triangles.
        material: (nc, 3) rho, lambda, mu per cell.
        kern: The spacetime element kernels of degree p.
        X_tet: (nn, 3) nodes of the reference tetrahedron (degree p).
        X_data: Nodes of degree p + 1 (where boundary data are given).
        P: (3, nn, nb) the trace on a triangle (pitched vertex k) at the tetrahedron's nodes.
        Q: (3, nb, nn) the tetrahedron's basis at the top facet's triangle nodes.
        across: (nc, 3) the cell across local edge f (opposite vertex f); -1 on the boundary.
        kind: (nc, 3) the boundary kind's name of each boundary edge ("" inside).
        part: (nc, 3) the boundary part index of each boundary edge (-1: free or inside).
        boundary_names: The boundary kinds present, sorted.
        iface: (nc, 3) the interface of each edge (-1: none).
    """

    domain: Domain
    p: int
    x: np.ndarray
    cells: np.ndarray
    material: np.ndarray
    kern: ElementKernels
    X_tet: np.ndarray
    X_data: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    across: np.ndarray
    kind: np.ndarray
    part: np.ndarray
    boundary_names: tuple[str, ...]
    iface: np.ndarray

    @property
    def nc(self) -> int:
        """Number of triangles."""
        return int(self.cells.shape[0])

    @property
    def nn(self) -> int:
        """Nodes of a spacetime tetrahedron (degree p)."""
        return self.kern.nn

    @property
    def nd(self) -> int:
        """Unknowns of a spacetime tetrahedron (5 nn)."""
        return self.kern.nd

    @property
    def nb(self) -> int:
        """Nodes of a triangle (degree p): the trace's."""
        return int(self.Q.shape[1])

    @classmethod
    def build(cls, domain: Domain, p: int) -> TentMesh:
        """The shared state of a domain's triangle mesh at degree p."""
        x = np.asarray(domain.msh.geometry.x[:, :2], dtype=float)
        cells = np.asarray(domain.msh.geometry.dofmaps[0], dtype=np.int64)
        nc = cells.shape[0]
        rho, lam, mu = domain.cell_material
        P, Q = _trace_maps(p)
        across = _across(cells)
        kind, part = _boundary_edges(domain, nc)
        bnd = across < 0
        if np.any(kind[bnd] == ""):
            raise RuntimeError("aSDG: a boundary edge has no boundary kind")
        return cls(domain=domain, p=p, x=x, cells=cells,
                   material=np.column_stack([rho, lam, mu])[:nc], kern=ElementKernels(p),
                   X_tet=reference_points("tetrahedron", p),
                   X_data=reference_points("tetrahedron", p + 1), P=P, Q=Q, across=across,
                   kind=kind, part=part,
                   boundary_names=tuple(sorted(set(kind[bnd].tolist()))),
                   iface=_interface_edges(domain, nc))


def _trace_maps(p: int) -> tuple[np.ndarray, np.ndarray]:
    """P (3, nn, nb) and Q (3, nb, nn) for the pitched vertex at local index k = 0, 1, 2."""
    Xt = reference_points("tetrahedron", p)
    xi = reference_points("triangle", p)
    P, Q = [], []
    for k in range(3):
        lam = np.zeros((Xt.shape[0], 3))
        lam[:, k] = 1 - Xt[:, 0] - Xt[:, 1]
        lam[:, (k + 1) % 3], lam[:, (k + 2) % 3] = Xt[:, 0], Xt[:, 1]
        P.append(tabulate_reference("triangle", p, lam[:, 1:]))  # (nn, nb)
        lt = np.column_stack([1 - xi[:, 0] - xi[:, 1], xi[:, 0], xi[:, 1]])
        Xtop = np.column_stack([lt[:, (k + 1) % 3], lt[:, (k + 2) % 3], lt[:, k]])
        Q.append(tabulate_reference("tetrahedron", p, Xtop))  # (nb, nn)
    return np.array(P), np.array(Q)


def _across(c: np.ndarray) -> np.ndarray:
    """Per (cell, local edge opposite vertex f): the cell across it (-1: boundary)."""
    nc = c.shape[0]
    e = np.stack([np.sort(c[:, [(f + 1) % 3, (f + 2) % 3]], axis=1) for f in range(3)],
                 axis=1).reshape(-1, 2)
    _, inv, counts = np.unique(e, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    across = np.full(3 * nc, -1, dtype=np.int64)
    order = np.argsort(inv, kind="stable")
    pair = order.reshape(-1)
    first = np.ones(inv.size, dtype=bool)
    first[1:] = inv[pair[1:]] != inv[pair[:-1]]
    for i in np.flatnonzero(~first):  # consecutive rows of one edge: the two sides
        a, b = pair[i - 1], pair[i]
        across[a], across[b] = b // 3, a // 3
    if np.any(counts > 2):
        raise ValueError("aSDG: an edge is shared by more than two triangles")
    return across.reshape(nc, 3)


def _boundary_edges(domain: Domain, nc: int) -> tuple[np.ndarray, np.ndarray]:
    """Boundary kind names and part indices per (cell, local edge), from the facet tags."""
    from fenics_rockfrac.domain import FREE_TAG

    kinds = {FREE_TAG: "free"}
    kinds.update({part.tag: part.kind for part in domain.parts})
    msh = domain.msh
    msh.topology.create_connectivity(1, 2)
    msh.topology.create_connectivity(2, 1)
    f2c, c2f = msh.topology.connectivity(1, 2), msh.topology.connectivity(2, 1)
    kind = np.full((nc, 3), "", dtype=object)
    part = np.full((nc, 3), -1, dtype=np.int64)  # boundary part index (-1: free)
    tags = domain.facet_tags
    for facet, tag in zip(tags.indices, tags.values, strict=True):
        cs = f2c.links(facet)
        if cs.size != 1:
            continue
        cell = int(cs[0])
        lf = int(np.flatnonzero(c2f.links(cell) == facet)[0])
        kind[cell, lf] = kinds[int(tag)]
        if int(tag) != FREE_TAG:
            part[cell, lf] = int(tag) - 1
    return kind, part


def _interface_edges(domain: Domain, nc: int) -> np.ndarray:
    """Per (cell, local edge): the interface it lies on (-1: none)."""
    iface = np.full((nc, 3), -1, dtype=np.int64)
    if not domain.scene.interface:
        return iface
    assert domain.interfaces is not None  # a scene with interfaces has their facets
    msh = domain.msh
    f2c, c2f = msh.topology.connectivity(1, 2), msh.topology.connectivity(2, 1)
    for i, facets in enumerate(domain.interfaces.facets):
        for facet in facets:
            for cell in f2c.links(int(facet)):
                lf = int(np.flatnonzero(c2f.links(cell) == facet)[0])
                iface[cell, lf] = i
    return iface
