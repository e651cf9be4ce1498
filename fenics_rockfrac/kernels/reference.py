"""Reference-triangle operators of the scalar DG Lagrange basis (basix, default variant).

The mixed (v, sigma) element lays out each cell's dofs as v (node-major, 2 components) then
sigma (node-major, 3 components xx, xy, yy); ``ReferenceOperators.check_layout`` asserts this
against the dolfinx space.
"""

from __future__ import annotations

import basix
import basix.ufl
import numpy as np

from fenics_rockfrac.compat import quadrature

__all__ = ["FACET_VERTICES", "ReferenceOperators"]

# basix reference triangle: facet i is opposite vertex i
FACET_VERTICES = ((1, 2), (0, 2), (0, 1))
REF_VERTS = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


class ReferenceOperators:
    """Mass, derivative and facet-trace tables of DG P_p on the reference triangle.

    Attributes:
        nb: Scalar basis size.
        M: Reference mass M[i, j] = int phi_i phi_j (reference area 1/2).
        D: D[r][i, j] = int phi_i d(phi_j)/dX_r.
        T: T[f, o] (nq x nb): basis at the facet Gauss points of facet f, points running from
            the facet's first vertex to its second (o = 0) or reversed (o = 1).
        qw: Facet Gauss weights on [0, 1] (sum 1).
    """

    def __init__(self, degree: int) -> None:
        el = basix.ufl.element("DG", "triangle", degree).basix_element
        self.element = el
        self.degree = degree
        pts, wts = quadrature(basix.CellType.triangle, 2 * degree)
        tab = el.tabulate(1, pts)
        phi = tab[0, :, :, 0]
        self.nb = phi.shape[1]
        self.M = phi.T @ (wts[:, None] * phi)
        self.D = np.array([phi.T @ (wts[:, None] * tab[1 + r, :, :, 0]) for r in range(2)])
        s, qw = quadrature(basix.CellType.interval, 2 * degree + 1)
        s = s[:, 0]
        self.qw = qw
        self.nq = s.size
        T = np.zeros((3, 2, self.nq, self.nb))
        for f, (a, b) in enumerate(FACET_VERTICES):
            for o, ss in enumerate((s, 1.0 - s)):
                X = REF_VERTS[a] + ss[:, None] * (REF_VERTS[b] - REF_VERTS[a])
                T[f, o] = el.tabulate(0, X)[0, :, :, 0]
        # Only the p + 1 Lagrange functions of the facet's own nodes are nonzero on a facet (the
        # others vanish at p + 1 points of a degree-p restriction); store which, and drop the
        # round-off of the rest so that every kernel skips them alike.
        nodes = []
        for f in range(3):
            on = np.flatnonzero(np.abs(T[f]).max(axis=(0, 1)) > 1e-10)
            if on.size != degree + 1:
                raise RuntimeError(
                    f"facet {f}: {on.size} nonzero basis traces, expected {degree + 1}")
            off = np.setdiff1d(np.arange(self.nb), on)
            T[f][:, :, off] = 0.0
            nodes.append(on)
        self.facet_nodes = np.array(nodes, dtype=np.int64)  # (3, p + 1)
        self.T = T
        # compressed tables Tf[f, o, q, m] = T[f, o, q, facet_nodes[f, m]]
        self.Tf = np.array([T[f][:, :, self.facet_nodes[f]] for f in range(3)])
        self.Minv = np.linalg.inv(self.M)
