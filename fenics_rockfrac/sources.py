"""Gaussian sources as exact loads on any mesh: the force and the moment asked, for any radius.

A ``[[source]]`` spreads a point force F or an isotropic moment M0 by the Gaussian
G = exp(-r^2 / R^2) / (pi R^2): the body force is F G (point force) or -M0 grad G
(explosive). Integrating G with a fixed quadrature degree fails once R is small against the
cells (the total force was 6.5x the asked one at R = h/20). Here the density is integrated by
an adaptive composite rule instead (cells are split until the pieces are smaller than R / 2,
pieces beyond 7 R are dropped, where G < 1e-21 of its peak) and L2-projected onto the
discontinuous P_p vector space of the mesh, once per run. The projection f_h carries every
moment up to degree p of the density exactly, so

- the load ``f_h . w dx`` of a DG or CG test function w of degree <= p equals that of the
  continuous density (to the accuracy of the adaptive rule, about 1e-12), and
- after scaling by the discrete integral (of G for a point force, of (x - x_s) . (-grad G) / 2
  for an explosive) the total force (int f_h = F) and the isotropic moment
  (int (x - x_s) . f_h / 2 = M0) are exact to round-off, also where the domain cuts the
  Gaussian.

Where the domain cuts the Gaussian, the side that cuts decides (:mod:`fenics_rockfrac.symmetry`):

- a **symmetry** side is a mirror: the discrete integral is taken over the domain unfolded
  across it (the sum over the mirror images), so a source centred on a symmetry side loads
  the half model with half the full source (the mirror half carries the other half) and is
  not rescaled; a source near the side also carries its mirror source's tail;
- a **free, absorbing or loaded** side is no mirror: the load is scaled back to the asked force
  or moment (a force at a free surface acts on the body whole, as in Lamb's problem), with a
  one-line warning.

Where the mesh is too coarse to represent the Gaussian (the projection's relative L2 error
exceeds :data:`RESOLVED_ERROR`), a one-line warning says so: the load is still the asked force
and moment, but the source acts as a point source of the cells' size.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from dolfinx import fem
from dolfinx import mesh as dmesh
from mpi4py import MPI

from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.symmetry import CUTOFF, SourceImages

__all__ = ["RESOLVED_ERROR", "SourceDensity", "checked_density", "source_density",
           "source_force"]

RESOLVED_ERROR = 0.2  # relative L2 error of the projected Gaussian above which we warn
FINE = 0.5  # pieces are split until their diameter is at most FINE R
MAX_LEVELS = 80  # splits halve a piece: 80 levels reach 1e-24 of a cell
CHUNK = 20000  # pieces integrated at a time (bounds the memory of the tabulation)


@dataclass
class SourceDensity:
    """The projected force density of one source and what the projection measured.

    Attributes:
        f: The DG P_p vector Function f_h (scaled to the exact force / moment).
        integral: The discrete integral before scaling over the domain unfolded across its
            symmetry sides (1 where only symmetry sides cut the Gaussian; less where another
            side cuts it).
        error: Relative L2 error of the projection (how well the mesh resolves the Gaussian).
        share: The part of the source the domain carries: 1, 1/2 for a source centred on a
            symmetry side, 1/4 at a corner of two (its mirrors carry the rest).
        mirrored: The fraction of the load that comes from mirror sources off the source
            (0 unless a source near a symmetry side overlaps its mirror image).
    """

    f: fem.Function
    integral: float
    error: float
    share: float = 1.0
    mirrored: float = 0.0


def _pieces(xc: np.ndarray, centres: np.ndarray, R: float) -> tuple[np.ndarray, np.ndarray]:
    """Reference sub-triangles (cell, 3 x 2 reference vertices) where G matters, each <= FINE R.

    ``xc`` holds the physical vertices of the cells (ncells, 3, 2), ``centres`` (n, 2) those of
    the source and its mirror images. A piece is split into four while its physical diameter
    exceeds FINE R; pieces that lie beyond CUTOFF R of every centre are dropped.
    """
    ref = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    cells = np.arange(xc.shape[0])
    tri = np.broadcast_to(ref, (cells.size, 3, 2)).copy()
    done_c, done_t = [], []
    for _ in range(MAX_LEVELS):
        if cells.size == 0:
            break
        x0 = xc[cells, 0]
        J = np.stack([xc[cells, 1] - x0, xc[cells, 2] - x0], axis=2)  # (n, 2, 2)
        P = x0[:, None, :] + np.einsum("nij,nkj->nki", J, tri)  # physical vertices (n, 3, 2)
        cen = P.mean(axis=1)
        rad = np.linalg.norm(P - cen[:, None, :], axis=2).max(axis=1)
        dist = np.min(np.linalg.norm(cen[:, None, :] - centres[None, :, :], axis=2), axis=1)
        near = dist - rad < CUTOFF * R
        diam = np.max(np.linalg.norm(P - np.roll(P, 1, axis=1), axis=2), axis=1)
        fine = near & (diam <= FINE * R)
        done_c.append(cells[fine])
        done_t.append(tri[fine])
        split = near & ~fine
        cells, tri = cells[split], tri[split]
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
        ab, bc, ca = 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)
        kids = [np.stack(k, axis=1) for k in ((a, ab, ca), (ab, b, bc), (ca, bc, c),
                                              (ab, bc, ca))]
        cells = np.tile(cells, 4)
        tri = np.concatenate(kids)
    else:
        raise SetupError("source: the Gaussian radius is too small for the adaptive "
                         "quadrature (more than 80 halvings of a cell); raise source.radius")
    return np.concatenate(done_c), np.concatenate(done_t)


def _density(src: Any, x: np.ndarray, images: SourceImages
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unscaled density at points x (n, 2) and the integrands of its discrete integral.

    The density is the share times the sum over the images of F' G (point force, F' the
    image's mirrored force) or of -M0 grad G (explosive). The integrand is G (point force) or
    (x - c) . (-grad G) / 2 (explosive), summed over every image (``w``) and over the images
    centred on the source (``w_self``). G is taken without its 1 / (pi R^2): the discrete
    integral scales it anyway, and so radii that would underflow pi R^2 do not divide by zero.
    """
    R = float(src.radius)
    xs = np.asarray(src.x, dtype=float)
    val = np.zeros_like(x)
    w, w_self = np.zeros(x.shape[0]), np.zeros(x.shape[0])
    for c, sg in zip(images.centres, images.signs, strict=True):
        d = x - c
        e = np.exp(-np.sum(d * d, axis=1) / (R * R))
        if src.kind == "point-force":
            val += e[:, None] * (sg * np.asarray(src.force, dtype=float))[None, :]
            wi = e
        else:
            g = (2.0 / (R * R)) * e[:, None] * d  # -grad exp(-r^2/R^2)
            val += float(src.moment) * g
            wi = 0.5 * np.sum(d * g, axis=1)
        w += wi
        if np.array_equal(c, xs):
            w_self += wi
    return images.share * val, w, w_self


def source_density(src: Any, msh: dmesh.Mesh, degree: int, index: int = 0,
                   images: SourceImages | None = None) -> SourceDensity:
    """The L2 projection of a source's force density onto DG P_degree (vector), scaled exact.

    Args:
        src: The scene's source table (kind, x, radius, force, moment).
        msh: The mesh (affine triangles).
        degree: Polynomial degree p of the projection (the method's degree, >= 1).
        index: The source's position in ``[[source]]`` (for messages).
        images: The source's mirror images across symmetry sides
            (:func:`fenics_rockfrac.symmetry.source_images`; None: no symmetry side mirrors
            it, every cut is scaled back).

    Returns:
        The density Function and what the projection measured (see :class:`SourceDensity`).

    Raises:
        SetupError: if no part of the Gaussian lies in the domain.
    """
    import basix
    import basix.ufl

    p = max(1, int(degree))
    V = fem.functionspace(msh, basix.ufl.element("DG", "triangle", p, shape=(2,)))
    f = fem.Function(V, name=f"source[{index}]")
    comm = msh.comm
    tdim = msh.topology.dim
    ncl = msh.topology.index_map(tdim).size_local + msh.topology.index_map(tdim).num_ghosts
    n_own = msh.topology.index_map(tdim).size_local
    gdofs = msh.geometry.dofmaps[0][:ncl]
    xc = msh.geometry.x[gdofs][:, :, :2]
    if images is None:
        images = SourceImages(np.asarray(src.x, dtype=float)[None, :], np.ones((1, 2)), 1.0, ())
    R = float(src.radius)
    pc, pt = _pieces(xc, images.centres, R)
    bel = V.element.basix_element  # the scalar element DOLFINx built (its exact basis)
    qp, qw = basix.make_quadrature(basix.CellType.triangle, 2 * p + 8)
    qp, qw = np.asarray(qp), np.asarray(qw)
    mp, mw = basix.make_quadrature(basix.CellType.triangle, 2 * p)
    phi_m = np.asarray(bel.tabulate(0, np.asarray(mp)))[0, :, :, 0]  # (nq, nb)
    Minv = np.linalg.inv(phi_m.T @ (np.asarray(mw)[:, None] * phi_m))
    nb = phi_m.shape[1]
    e1, e2 = xc[:, 1] - xc[:, 0], xc[:, 2] - xc[:, 0]
    detJ = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])  # 2 |K|
    used, pos = np.unique(pc, return_inverse=True)  # the cells the Gaussian reaches
    b = np.zeros((used.size, nb, 2))  # sum_q w f phi on the reference cell (no |det J|)
    # owned: discrete integral over the unfolded domain (of G, or of the trace moment), the
    # same of the images centred on the source, and |f|^2
    sums = np.zeros(3)
    for lo in range(0, pc.size, CHUNK):
        c, t = pc[lo:lo + CHUNK], pt[lo:lo + CHUNK]
        X, w = _map_rule(t, qp, qw)  # reference points of the cells (n, nq, 2), weights
        x0 = xc[c, 0]
        J = np.stack([xc[c, 1] - x0, xc[c, 2] - x0], axis=2)
        x = x0[:, None, :] + np.einsum("nij,nqj->nqi", J, X)
        val, wint, wself = _density(src, x.reshape(-1, 2), images)
        val = val.reshape(x.shape)  # (n, nq, 2)
        wint, wself = wint.reshape(x.shape[:2]), wself.reshape(x.shape[:2])
        phi = np.asarray(bel.tabulate(0, X.reshape(-1, 2)))[0, :, :, 0].reshape(
            X.shape[0], X.shape[1], nb)
        np.add.at(b, pos[lo:lo + CHUNK], np.einsum("nq,nqi,nqk->nik", w, phi, val))
        own = c < n_own
        wd = w[own] * detJ[c[own], None]
        sums[0] += float(np.sum(wd * wint[own]))
        sums[1] += float(np.sum(wd * wself[own]))
        sums[2] += float(np.sum(wd * np.sum(val[own] ** 2, axis=2)))
    total, total_self, norm2 = comm.allreduce(sums, op=MPI.SUM)
    if not total > 0.0:
        raise SetupError(f"source[{index}].x = {list(src.x)!r}: no part of its Gaussian "
                         f"(radius {R:g} m) lies in the domain")
    coef = np.einsum("ij,cjk->cik", Minv, b)  # per cell: M_ref^-1 b
    arr = f.x.array.reshape(-1, 2)
    arr[V.dofmap.list[used]] = coef / total
    # projection error: ||f - f_h||^2 = ||f||^2 - ||f_h||^2 (f_h is the L2 projection)
    own = used < n_own
    Mref = phi_m.T @ (np.asarray(mw)[:, None] * phi_m)
    proj2 = comm.allreduce(float(np.einsum("c,cik,ij,cjk->", detJ[used[own]], coef[own], Mref,
                                           coef[own])), op=MPI.SUM)
    err = math.sqrt(max(norm2 - proj2, 0.0) / norm2) if norm2 > 0 else 0.0
    f.x.scatter_forward()
    # both discrete integrals equal int G dx = 1 for a Gaussian inside the unfolded domain
    return SourceDensity(f=f, integral=total / (math.pi * R * R), error=err, share=images.share,
                         mirrored=1.0 - total_self / total)


def _map_rule(tri: np.ndarray, qp: np.ndarray, qw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rule (qp, qw) of the reference triangle on each reference sub-triangle."""
    a = tri[:, 0]
    e1, e2 = tri[:, 1] - a, tri[:, 2] - a
    X = a[:, None, :] + qp[None, :, :1] * e1[:, None, :] + qp[None, :, 1:] * e2[:, None, :]
    area2 = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])  # ratio to the reference area
    return X, area2[:, None] * qw[None, :]


def checked_density(src: Any, msh: dmesh.Mesh, degree: int, index: int = 0,
                    images: SourceImages | None = None) -> SourceDensity:
    """:func:`source_density`, with a one-line warning where it is not resolved or is cut.

    The warning says where the mesh does not resolve the Gaussian, where a side other than a
    symmetry side cuts it (the load is scaled back to the asked one) and where the source
    lies near a symmetry side but off it (its mirror source overlaps it). Every method loads a
    source through this function.
    """
    dens = source_density(src, msh, degree, index, images)
    if msh.comm.rank == 0:
        what = "force" if src.kind == "point-force" else "moment"
        if dens.error > RESOLVED_ERROR:
            warnings.warn(f"source[{index}].radius = {src.radius:g} m: the mesh does not "
                          f"resolve the Gaussian (its projection onto the cells has a "
                          f"{100 * dens.error:.0f}% L2 error); the applied {what} is exact, "
                          "the source acts as a point source of the cells' size (refine h "
                          "there or raise the radius)", SourceWarning, stacklevel=3)
        if abs(dens.integral - 1.0) > 0.01:
            warnings.warn(f"source[{index}].x = {list(src.x)!r}: the domain cuts "
                          f"{100 * (1 - dens.integral):.0f}% of its Gaussian; the applied "
                          f"{what} is scaled to the asked one", SourceWarning, stacklevel=3)
        if dens.mirrored > 0.01:
            sides = ", ".join(side for side, on in (images.sides if images else ()) if not on)
            warnings.warn(f"source[{index}].x = {list(src.x)!r}: its Gaussian crosses the "
                          f"symmetry side {sides}, so the full model holds it and its mirror "
                          f"source, which overlap ({100 * dens.mirrored:.0f}% of the load here "
                          "is the mirror's); for one source on the symmetry plane put x on "
                          "the side", SourceWarning, stacklevel=3)
    return dens


def source_force(src: Any, msh: dmesh.Mesh, degree: int, g: Any, index: int = 0,
                 images: SourceImages | None = None) -> Any:
    """The body force of a source as a UFL expression: g(t) times its exact projection f_h.

    Warns (one line) where the mesh does not resolve the Gaussian or the domain cuts it.
    """
    return g * checked_density(src, msh, degree, index, images).f


class SourceWarning(UserWarning):
    """A source the mesh resolves poorly or the domain cuts (the load is exact all the same)."""
