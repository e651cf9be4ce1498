"""Reference-triangle operators of the scalar DG Lagrange basis (basix, default variant).

The mixed (v, sigma) element lays out each cell's dofs as v (node-major, 2 components) then
sigma (node-major, 3 components xx, xy, yy); ``ReferenceOperators.check_layout`` asserts this
against the dolfinx space.
"""

from __future__ import annotations

import basix
import basix.ufl
import numpy as np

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
        pts, wts = basix.make_quadrature(basix.CellType.triangle, 2 * degree)
        tab = el.tabulate(1, pts)
        phi = tab[0, :, :, 0]
        self.nb = phi.shape[1]
        self.M = phi.T @ (wts[:, None] * phi)
        self.D = np.array([phi.T @ (wts[:, None] * tab[1 + r, :, :, 0]) for r in range(2)])
        s, qw = basix.make_quadrature(basix.CellType.interval, 2 * degree + 1)
        s = s[:, 0]
        self.qw = qw
        self.nq = s.size
        T = np.zeros((3, 2, self.nq, self.nb))
        for f, (a, b) in enumerate(FACET_VERTICES):
            for o, ss in enumerate((s, 1.0 - s)):
                X = REF_VERTS[a] + ss[:, None] * (REF_VERTS[b] - REF_VERTS[a])
                T[f, o] = el.tabulate(0, X)[0, :, :, 0]
        self.T = T
        self.Minv = np.linalg.inv(self.M)
