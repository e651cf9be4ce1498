"""The bulk right-hand side: volume terms + bonded interior fluxes, without form assembly.

On affine triangles every cell term is a reference operator scaled by the cell's Jacobian, and
every facet term a reference trace table; the flux at the facet Gauss points is
:func:`fenics_rockfrac.interface.riemann.bonded` itself (NumPy backend) or its transcription
in C (``_bulk.c``, compiled once through cffi). Both equal the UFL terms ``volume`` +
``interior-flux:bonded`` of :mod:`fenics_rockfrac.forms` to round-off (tests/test_kernels.py).

Local layout of a cell's dofs: v (nb nodes x 2) then sigma (nb nodes x 3: xx, xy, yy).
"""

from __future__ import annotations

import numpy as np
from dolfinx import fem

from fenics_rockfrac.interface.riemann import Side, bonded
from fenics_rockfrac.kernels.cellmaps import MeshGeometry
from fenics_rockfrac.kernels.reference import ReferenceOperators

__all__ = ["FLUX0", "FLUX1", "FLUX_NEG", "FULL0", "FULL1", "BulkOperator", "check_layout"]

# Facet modes of BulkOperator.apply_subset (the same bits as _bulk.c)
FULL0, FULL1, FLUX0, FLUX1, FLUX_NEG = 1, 2, 4, 8, 16


def check_layout(W: fem.FunctionSpace, nb: int) -> None:
    """Raise unless the mixed space's cell dofs are [v (nb x 2), sigma (nb x 3)] node-major."""
    d = list(W.dofmap.list[0])
    expect = []
    for sub, ncomp, off in ((0, 2, 0), (1, 3, 2 * nb)):
        for c in range(ncomp):
            # the component's dofs of cell 0 in the parent numbering, node by node (a view
            # of the dofmap: collapsing the subspace would renumber the whole mesh's dofs)
            sd = W.sub(sub).sub(c).dofmap.cell_dofs(0)
            pos = np.array([d.index(x) for x in sd])
            expect.append(np.array_equal(pos, off + c + ncomp * np.arange(nb)))
    if not all(expect):
        raise RuntimeError("unexpected dof layout of the mixed (v, sigma) element")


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
        self.ref = ReferenceOperators(int(W.sub(0).element.basix_element.degree))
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

    def apply_subset(self, y: np.ndarray, b: np.ndarray, cells: np.ndarray,
                     facets: np.ndarray, modes: np.ndarray, bf: np.ndarray | None = None,
                     wf: float = 0.0, add: bool = True) -> None:
        """The bulk residual of a subset of owned cells and facets (local time stepping).

        Args:
            y: State (full local array, ghosts current where the subset reads them).
            b: Receives the volume terms of ``cells`` (added, or written when ``add`` is
                False) and the whole facet terms of the sides that ``modes`` selects.
            cells: Owned cells (int64).
            facets: Indices into this operator's interior facets (``geo.fc``), int64.
            modes: Per facet (int32) bits ``FULL0 | FULL1`` (the side's whole facet term into
                b), ``FLUX0 | FLUX1`` (only its numerical-flux part, times ``wf``, into
                ``bf``) and ``FLUX_NEG`` (that part negated).
            bf: The flux register (full local array), or None when no mode asks for it.
            wf: Weight of the flux-register contributions (a stage's share of a time step).
            add: False: b's rows of ``cells`` are overwritten, no zeroing pass needed.
        """
        if self.backend == "c":
            c = self._c
            ffi = c.mod.ffi
            c.apply_subset(ffi.from_buffer("double *", y), ffi.from_buffer("double *", b),
                           ffi.from_buffer("int64_t *", cells), cells.size,
                           ffi.from_buffer("int64_t *", facets),
                           ffi.from_buffer("int32_t *", modes), facets.size,
                           ffi.NULL if bf is None else ffi.from_buffer("double *", bf), wf, add)
            return
        R = self._volume_numpy(y, cells)
        d = self.dofs[cells]
        if add:
            b[d] += R
        else:
            b[d] = R
        self._facets_numpy(y, b, facets, modes, bf, wf)

    # --- NumPy reference --------------------------------------------------------------------
    def _volume_numpy(self, y: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """Volume residual (len(cells), nd) of the listed cells."""
        ref, geo, nb = self.ref, self.geo, self.nb
        yc = y[self.dofs[cells]]
        v = yc[:, : 2 * nb].reshape(-1, nb, 2)
        s = yc[:, 2 * nb:].reshape(-1, nb, 3)  # xx, xy, yy
        Rv = np.zeros_like(v)
        Rs = np.zeros_like(s)
        # volume: int phi_i d_b f = |det J| sum_r Jinv[r, b] (D_r f)_i
        Ds = np.einsum("rij,cjk->rcik", ref.D, s)
        Dv = np.einsum("rij,cjk->rcik", ref.D, v)
        Jw = geo.Jinv[cells] * geo.detJ[cells][:, None, None]
        Sx = np.einsum("cr,rcik->cik", Jw[:, :, 0], Ds)
        Sy = np.einsum("cr,rcik->cik", Jw[:, :, 1], Ds)
        Vx = np.einsum("cr,rcik->cik", Jw[:, :, 0], Dv)
        Vy = np.einsum("cr,rcik->cik", Jw[:, :, 1], Dv)
        Rv[..., 0] += Sx[..., 0] + Sy[..., 1]
        Rv[..., 1] += Sx[..., 1] + Sy[..., 2]
        Rs[..., 0] += Vx[..., 0]
        Rs[..., 1] += Vy[..., 0] + Vx[..., 1]
        Rs[..., 2] += Vy[..., 1]
        return np.concatenate([Rv.reshape(-1, 2 * nb), Rs.reshape(-1, 3 * nb)], axis=1)

    def _facets_numpy(self, y: np.ndarray, b: np.ndarray, sel: np.ndarray, modes: np.ndarray,
                      bf: np.ndarray | None = None, wf: float = 0.0) -> None:
        """Add the selected interior-facet terms to b (whole) and to bf (flux part)."""
        ref, geo, nb = self.ref, self.geo, self.nb
        yc = y[self.dofs]
        v = yc[:, : 2 * nb].reshape(-1, nb, 2)
        s = yc[:, 2 * nb:].reshape(-1, nb, 3)
        c0, c1 = geo.fc[sel, 0], geo.fc[sel, 1]
        T0 = ref.T[geo.flf[sel, 0], geo.fo[sel, 0]]  # (nf, nq, nb)
        T1 = ref.T[geo.flf[sel, 1], geo.fo[sel, 1]]
        n = geo.n[sel].T[:, :, None]  # component-first (2, nf, 1)

        def traces(T: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            vq = np.einsum("fqi,fik->kfq", T, v[c])
            sq = np.einsum("fqi,fik->kfq", T, s[c])
            tr = np.array([sq[0] * n[0] + sq[1] * n[1], sq[1] * n[0] + sq[2] * n[1]])
            return vq, tr

        v0, t0 = traces(T0, c0)
        v1, t1 = traces(T1, c1)
        F = bonded(Side(t0, v0, self.Z1[c0][:, None], self.Z2[c0][:, None]),
                   Side(t1, v1, self.Z1[c1][:, None], self.Z2[c1][:, None]), n)
        w = geo.length[sel][:, None] * ref.qw[None, :]  # (nf, nq)
        no = geo.nc_owned
        sign_f = np.where(modes & FLUX_NEG, -wf, wf)[:, None]
        for side, T, c, fs, tr, fv, vs, sign in (
                (0, T0, c0, F.s, t0, F.v_plus, v0, 1.0),
                (1, T1, c1, -F.s, -t1, F.v_minus, v1, -1.0)):
            nn = sign * n
            for bit, out, dt, dv, ww in ((FULL0 << side, b, fs - tr, fv - vs, w),
                                         (FLUX0 << side, bf, fs, fv, w * sign_f)):
                on = ((modes & bit) != 0) & (c < no)
                if out is None or not on.any():
                    continue
                gv = np.einsum("fqi,kfq->fik", T, dt * ww)
                gs = np.einsum("fqi,kfq->fik", T, np.array(
                    [nn[0] * dv[0], nn[1] * dv[0] + nn[0] * dv[1], nn[1] * dv[1]]) * ww)
                R = np.concatenate([gv.reshape(-1, 2 * nb), gs.reshape(-1, 3 * nb)], axis=1)
                np.add.at(out, self.dofs[c[on]], R[on])

    def _apply_numpy(self, y: np.ndarray, b: np.ndarray) -> None:
        no = self.geo.nc_owned
        cells = np.arange(no)
        b[self.dofs[:no]] += self._volume_numpy(y, cells)
        nf = self.geo.fc.shape[0]
        self._facets_numpy(y, b, np.arange(nf), np.full(nf, FULL0 | FULL1, dtype=np.int32))
