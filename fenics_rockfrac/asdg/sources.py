"""Sources in the tents: int f_h(x) g(t) . w over the spacetime tetrahedra of source cells.

The spatial part is the one DG-RK loads (:func:`fenics_rockfrac.sources.checked_density`: the
Gaussian's L2 projection f_h onto DG P_p, scaled to the exact force or moment), so both methods
see the same load. A tent's tetrahedron (v_old, a, b, v_new) over the triangle K = (v, a, b)
has its vertical edge over the pitched vertex v: above the point of K with barycentric
coordinates (1 - X1 - X2, X1, X2) it spans the times t_old(x) .. t_old(x) + (1 - X1 - X2) H
(H = t_new - t_old(v)), i.e. reference coordinates X3 = s (1 - X1 - X2), s in [0, 1]. The
rule is a triangle rule of degree 2p + 4 in (X1, X2) times p + 2 Gauss-Legendre points in s
along that vertical line (the collapsed rule, weight 1 - X1 - X2): exact on the tetrahedron
for polynomials of degree 2p + 3, so the load f_h g . w is integrated exactly for g a cubic
in t, and for a smooth g the error is the quartic remainder of g over the tent's height.

Only tetrahedra over cells where some f_h is nonzero get the term; the load is added to the
tent's right-hand side before the (compiled or NumPy) solve, so all other tents keep the
compiled path untouched. The work the source does in a tetrahedron is b . c, the load vector
times the solution's coefficients: exactly the source's share of the discrete energy identity
(the equation tested with the solution itself), so the energy balance keeps closing.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import basix
import numpy as np

from fenics_rockfrac.asdg.kernels import tabulate_reference
from fenics_rockfrac.compat import quadrature
from fenics_rockfrac.sources import checked_density
from fenics_rockfrac.symmetry import source_images
from fenics_rockfrac.timefunctions import from_spec

if TYPE_CHECKING:
    from fenics_rockfrac.asdg.energy import Ledger
    from fenics_rockfrac.asdg.tentmesh import TentMesh

__all__ = ["SourceLoad", "Sources", "collapsed_rule"]

SourceLoad = tuple[np.ndarray, np.ndarray]  # tetrahedra of the chunk, their loads (n, nd)


def collapsed_rule(p: int) -> tuple[np.ndarray, np.ndarray]:
    """The collapsed rule on the reference tetrahedron, vertical (X3) lines over (X1, X2).

    Returns:
        Points (nq, 3) and weights (nq,) (summing to 1/6), exact for degree 2p + 3.
    """
    xi, w2 = quadrature(basix.CellType.triangle, 2 * p + 4)
    s, ws = np.polynomial.legendre.leggauss(p + 2)
    s, ws = 0.5 * (s + 1.0), 0.5 * ws
    lv = 1.0 - xi[:, 0] - xi[:, 1]
    X = np.empty((xi.shape[0], s.size, 3))
    X[:, :, :2] = xi[:, None, :]
    X[:, :, 2] = lv[:, None] * s[None, :]
    return X.reshape(-1, 3), (w2[:, None] * ws[None, :] * lv[:, None]).reshape(-1)


class Sources:
    """The scene's sources in the tents: their projections, the collapsed rule, their work.

    Args:
        mesh: The solver's shared state.
        ledger: Where the sources' work is booked (``work``).

    Attributes:
        tets: Tetrahedra that carried a source term.
        seconds: Time spent on source loads and their work.
        work: The sources' share of the ledger's ``work``.
    """

    def __init__(self, mesh: TentMesh, ledger: Ledger) -> None:
        self.mesh, self.ledger = mesh, ledger
        self.tets = 0
        self.seconds = 0.0
        self.work = 0.0
        nc, p, domain = mesh.nc, mesh.p, mesh.domain
        self.cell = np.zeros(nc, dtype=bool)
        # per source: g, f_h nodal (nc, nb, 2), its cells
        self.src: list[tuple[Callable[[np.ndarray], np.ndarray], np.ndarray, np.ndarray]] = []
        specs = domain.scene.source
        if not specs:
            return
        for i, spec in enumerate(specs):
            f = checked_density(spec, domain.msh, p, i, source_images(domain.scene, spec, i)).f
            coef = f.x.array.reshape(-1, 2)[f.function_space.dofmap.list[:nc]]
            on = np.any(coef != 0.0, axis=(1, 2))
            self.src.append((np.vectorize(from_spec(spec.time), otypes=[float]), coef, on))
            self.cell |= on
        X, w = collapsed_rule(p)
        self.rule = (X, w, tabulate_reference("tetrahedron", p, X))  # phi_a(X_q): (nq, nn)
        lam = np.column_stack([1.0 - X[:, 0] - X[:, 1], X[:, 0], X[:, 1]])
        tri = []
        for k in range(3):  # the cell's reference coordinates when v is its local vertex k
            bary = np.empty_like(lam)
            bary[:, k], bary[:, (k + 1) % 3], bary[:, (k + 2) % 3] = lam.T
            tri.append(tabulate_reference("triangle", p, bary[:, 1:]))
        self.tri = np.array(tri)  # (3, nq, nb)

    def load(self, X: np.ndarray, cell: np.ndarray,
                     k: np.ndarray) -> SourceLoad | None:
        """The source loads of the tetrahedra of a chunk over source cells (None: there are none).

        Args:
            X: (ne, 4, 3) tetrahedra (v_old, a, b, v_new) of the chunk.
            cell: (ne,) their triangles.
            k: (ne,) the local index of the pitched vertex in each triangle.
        """
        if not self.src:
            return None
        sel = np.flatnonzero(self.cell[cell])
        if sel.size == 0:
            return None
        t0 = time.perf_counter()
        Xq, w, phi = self.rule
        Xs, cs, ks = X[sel], cell[sel], k[sel]
        J = Xs[:, 1:] - Xs[:, :1]  # (n, 3, 3): edges from v_old
        detJ = np.abs(np.linalg.det(J))
        t = Xs[:, :1, 2] + np.einsum("qj,nj->nq", Xq, J[:, :, 2])  # times of the points
        fq = np.zeros((sel.size, Xq.shape[0], 2))
        for g, coef, on in self.src:
            mine = on[cs]
            if not mine.any():
                continue
            fx = np.einsum("nqb,nbc->nqc", self.tri[ks[mine]], coef[cs[mine]])
            fq[mine] += g(t[mine])[:, :, None] * fx
        load = np.einsum("q,qa,nqc->nac", w, phi, fq) * detJ[:, None, None]  # (n, nn, 2)
        nn = self.mesh.nn
        b = np.zeros((sel.size, nn, 5))
        b[:, :, :2] = load
        self.tets += sel.size
        self.seconds += time.perf_counter() - t0
        return sel, b.reshape(sel.size, 5 * nn)

    def book_work(self, load: SourceLoad | None, sol: np.ndarray) -> None:
        """Book b . c, the sources' work in the tetrahedra (the discrete energy identity's)."""
        if load is None:
            return
        sel, b = load
        e = float(np.sum(b * sol[sel]))
        self.work += e
        self.ledger.work += e
