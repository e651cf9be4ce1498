"""The bulk right-hand side: volume terms + bonded interior fluxes, without form assembly.

On affine triangles every cell term is a reference operator scaled by the cell's Jacobian, and
every facet term a reference trace table; the flux at the facet Gauss points is
:func:`fenics_rockfrac.interface.riemann.bonded` itself (NumPy backend) or its transcription
in C (``_bulk.c``, compiled once through cffi). Both equal the UFL terms ``volume`` +
``interior-flux:bonded`` of :mod:`fenics_rockfrac.forms` to round-off (tests/test_kernels.py).

Local layout of a cell's dofs: v (nb nodes x 2) then sigma (nb nodes x 3: xx, xy, yy).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from dolfinx import fem

from fenics_rockfrac.interface.riemann import bonded
from fenics_rockfrac.kernels.geometry import MeshGeometry
from fenics_rockfrac.kernels.reference import ReferenceOperators

__all__ = ["BulkOperator", "check_layout", "split_maps"]


_LAYOUT_OK: set[str] = set()  # mixed elements whose layout was checked (it is per element)


def check_layout(W: fem.FunctionSpace, nb: int) -> None:
    """Raise unless the mixed space's cell dofs are [v (nb x 2), sigma (nb x 3)] node-major.

    The layout belongs to the element, not the mesh: it is checked (by collapsing every
    component, which is slow) once per element and process.
    """
    key = str(W.ufl_element())
    if key in _LAYOUT_OK or W.dofmap.list.shape[0] == 0:
        return
    d = W.dofmap.list[0]
    expect = []
    for sub, ncomp, off in ((0, 2, 0), (1, 3, 2 * nb)):
        for c in range(ncomp):
            pos = np.flatnonzero(np.isin(d, W.sub(sub).sub(c).collapse()[1]))
            expect.append(np.array_equal(pos, off + c + ncomp * np.arange(nb)))
    if not all(expect):
        raise RuntimeError("unexpected dof layout of the mixed (v, sigma) element")
    _LAYOUT_OK.add(key)


def split_maps(W: fem.FunctionSpace) -> tuple[fem.FunctionSpace, np.ndarray,
                                              fem.FunctionSpace, np.ndarray]:
    """The velocity and stress spaces of a mixed DG (v, sigma) space and their dof maps.

    Same result as ``W.sub(i).collapse()`` (a space and, per dof of it, the mixed dof), read
    from the checked node-major layout instead of collapsing (which dominates a remesh).
    Ghost cells included, so every local dof is mapped.
    """
    wl = W.dofmap.list
    nb = wl.shape[1] // 5
    check_layout(W, nb)
    sub = W.ufl_element().sub_elements
    out: list[Any] = []
    for k, (ncomp, off) in enumerate(((2, 0), (3, 2 * nb))):
        S = fem.functionspace(W.mesh, sub[k])
        sl = S.dofmap.list
        n = (S.dofmap.index_map.size_local + S.dofmap.index_map.num_ghosts) * ncomp
        m = np.empty(n, dtype=np.int32)
        for c in range(ncomp):
            m[ncomp * sl + c] = wl[:, off + c + ncomp * np.arange(nb)]
        out += [S, m]
    return out[0], out[1], out[2], out[3]


class BulkOperator:
    """Adds the volume and bonded interior-flux residual of the state to a vector.

    Args:
        W: The mixed DG space (v, sigma) on affine triangles.
        Z1: Normal impedance per local cell (owned and ghost).
        Z2: Tangential impedance per local cell.
        backend: ``"numpy"`` (reference) or ``"c"``.
        exclude: Interior facets left to other terms (interfaces).
    """

    def __init__(self, W: fem.FunctionSpace, Z1: np.ndarray, Z2: np.ndarray,
                 backend: str = "c", exclude: np.ndarray | None = None) -> None:
        msh = W.mesh
        self.W, self.exclude = W, exclude
        self.ref = ReferenceOperators(int(W.ufl_element().sub_elements[0].embedded_superdegree))
        self.geo = MeshGeometry(msh, exclude=exclude)
        nb = self.ref.nb
        check_layout(W, nb)
        self.nb, self.nd = nb, 5 * nb
        self.dofs = np.ascontiguousarray(W.dofmap.list[: self.geo.nc]).astype(np.int64)
        self.Z1 = np.ascontiguousarray(Z1, dtype=float)
        self.Z2 = np.ascontiguousarray(Z2, dtype=float)
        self.backend = backend
        if backend == "c":
            from fenics_rockfrac.kernels._cbulk import CBulk

            self._c = CBulk(self)
        elif backend != "numpy":
            raise ValueError(f"bulk kernel backend {backend!r}; allowed: 'numpy', 'c'")

    def update_geometry(self) -> None:
        """Re-read the cell geometry after vertices moved (same topology and dofs)."""
        self.geo = MeshGeometry(self.W.mesh, exclude=self.exclude)
        if self.backend == "c":
            from fenics_rockfrac.kernels._cbulk import CBulk

            self._c = CBulk(self)

    def apply(self, y: np.ndarray, b: np.ndarray) -> None:
        """b[owned-cell dofs] += bulk residual of state y (full local array, ghosts current)."""
        if self.backend == "c":
            self._c.apply(y, b)
        else:
            self._apply_numpy(y, b)

    # --- NumPy reference --------------------------------------------------------------------
    def _apply_numpy(self, y: np.ndarray, b: np.ndarray) -> None:
        ref, geo, nb = self.ref, self.geo, self.nb
        yc = y[self.dofs]
        v = yc[:, : 2 * nb].reshape(-1, nb, 2)
        s = yc[:, 2 * nb:].reshape(-1, nb, 3)  # xx, xy, yy
        Rv = np.zeros_like(v)
        Rs = np.zeros_like(s)
        # volume: int phi_i d_b f = |det J| sum_r Jinv[r, b] (D_r f)_i
        Ds = np.einsum("rij,cjk->rcik", ref.D, s)
        Dv = np.einsum("rij,cjk->rcik", ref.D, v)
        Jw = geo.Jinv * geo.detJ[:, None, None]
        Sx = np.einsum("cr,rcik->cik", Jw[:, :, 0], Ds)
        Sy = np.einsum("cr,rcik->cik", Jw[:, :, 1], Ds)
        Vx = np.einsum("cr,rcik->cik", Jw[:, :, 0], Dv)
        Vy = np.einsum("cr,rcik->cik", Jw[:, :, 1], Dv)
        Rv[..., 0] += Sx[..., 0] + Sy[..., 1]
        Rv[..., 1] += Sx[..., 1] + Sy[..., 2]
        Rs[..., 0] += Vx[..., 0]
        Rs[..., 1] += Vy[..., 0] + Vx[..., 1]
        Rs[..., 2] += Vy[..., 1]
        # interior facets: traces at the Gauss points of each side
        c0, c1 = geo.fc[:, 0], geo.fc[:, 1]
        T0 = ref.T[geo.flf[:, 0], geo.fo[:, 0]]  # (nf, nq, nb)
        T1 = ref.T[geo.flf[:, 1], geo.fo[:, 1]]
        n = geo.n.T[:, :, None]  # component-first (2, nf, 1)

        def traces(T: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            vq = np.einsum("fqi,fik->kfq", T, v[c])
            sq = np.einsum("fqi,fik->kfq", T, s[c])
            tr = np.array([sq[0] * n[0] + sq[1] * n[1], sq[1] * n[0] + sq[2] * n[1]])
            return vq, tr

        v0, t0 = traces(T0, c0)
        v1, t1 = traces(T1, c1)
        F = bonded(t0, t1, v0, v1, self.Z1[c0][:, None], self.Z2[c0][:, None],
                   self.Z1[c1][:, None], self.Z2[c1][:, None], n)
        w = geo.length[:, None] * ref.qw[None, :]  # (nf, nq)
        for T, c, dt, dv, sign in ((T0, c0, F.s - t0, F.v_plus - v0, 1.0),
                                   (T1, c1, -(F.s - t1), F.v_minus - v1, -1.0)):
            gv = np.einsum("fqi,kfq->fik", T, dt * w)
            nn = sign * n
            gs = np.einsum("fqi,kfq->fik", T, np.array(
                [nn[0] * dv[0], nn[1] * dv[0] + nn[0] * dv[1], nn[1] * dv[1]]) * w)
            np.add.at(Rv, c, gv)
            np.add.at(Rs, c, gs)
        no = geo.nc_owned
        R = np.concatenate([Rv.reshape(-1, 2 * nb), Rs.reshape(-1, 3 * nb)], axis=1)
        b[self.dofs[:no]] += R[:no]

