"""The tents' linear systems on the NumPy path: neighbour couplings and the stacked dense solve.

A tent's system has the tetrahedra's diagonal blocks and, for each vertical facet inside the
tent, the block coupling the tetrahedron to its neighbour: the neighbour form N times the
extension E of the neighbour's basis to this tetrahedron's nodes. The interface store's mode
iteration (:mod:`~fenics_rockfrac.asdg.contact`) solves the same systems.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from fenics_rockfrac.asdg.kernels import tabulate_reference

if TYPE_CHECKING:
    from fenics_rockfrac.asdg.pitch import Batch, TentPitcher
    from fenics_rockfrac.asdg.tentmesh import TentMesh

__all__ = ["Coupling", "batch_tets", "extension", "neighbour_block", "solve_tents"]

Coupling = tuple[np.ndarray, np.ndarray, np.ndarray]  # rows i, their neighbours j, blocks


def neighbour_block(mesh: TentMesh, form: str, ii: np.ndarray, nb_cell: np.ndarray,
                    tent: np.ndarray, key: np.ndarray, srt: np.ndarray, X: np.ndarray,
                    cm: np.ndarray, fa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tetrahedra across facets ii in the same tent and the coupling blocks N E."""
    nd, nn = mesh.nd, mesh.nn
    N = mesh.kern.tabulate(form, X[ii], cm[ii], fa[ii])
    nbkey = tent[ii] * mesh.nc + nb_cell[ii]
    j = srt[np.searchsorted(key[srt], nbkey)]
    if not np.array_equal(key[j], nbkey):
        raise RuntimeError("aSDG: a vertical facet's neighbour is not in its tent")
    E = extension(mesh, X[ii], X[j])
    # NE[x, b, c] = sum_a N[x, a, c] E[a, b], as one batched matmul
    Nt = N.reshape(-1, nd, nn, 5).transpose(0, 1, 3, 2)  # (e, x, c, a)
    NE = (Nt @ E[:, None]).transpose(0, 1, 3, 2).reshape(-1, nd, nd)
    return j, NE


def extension(mesh: TentMesh, Xi: np.ndarray, Xj: np.ndarray) -> np.ndarray:
    """Values of tetrahedron j's basis at tetrahedron i's nodes: (n, nn_i, nn_j)."""
    Ji = np.transpose(Xi[:, 1:] - Xi[:, :1], (0, 2, 1))  # (n, 3, 3) columns edges
    Jj = np.transpose(Xj[:, 1:] - Xj[:, :1], (0, 2, 1))
    phys = Xi[:, :1, :] + np.einsum("nij,aj->nai", Ji, mesh.X_tet)
    ref = np.linalg.solve(Jj[:, None], (phys - Xj[:, :1, :])[..., None])[..., 0]
    tab = tabulate_reference("tetrahedron", mesh.p, ref.reshape(-1, 3))
    return tab.reshape(Xi.shape[0], mesh.nn, mesh.nn)


def solve_tents(nd: int, tent: np.ndarray, A: np.ndarray, rhs: np.ndarray,
                couple: list[Coupling]) -> np.ndarray:
    """Solve every tent's dense system (diagonal blocks A, couplings, rhs) as a stack.

    Args:
        nd: Unknowns per tetrahedron.
        tent: (ne,) the tent of each tetrahedron (ascending).
        A: (ne, nd, nd) diagonal blocks.
        rhs: (ne, nd) right-hand sides.
        couple: Coupling blocks (rows, their neighbours, (n, nd, nd)).

    Returns:
        (ne, nd) the solutions.
    """
    ne = tent.size
    start = np.searchsorted(tent, np.arange(tent.max() + 2))
    size = np.diff(start)
    pos = np.arange(ne) - start[tent]  # position of a tetrahedron in its tent
    sol = np.empty((ne, nd))
    for m in np.unique(size):
        tents = np.flatnonzero(size == m)
        rows = start[tents][:, None] + np.arange(m)[None, :]  # (nt, m)
        nt = tents.size
        where = np.full(ne, -1, dtype=np.int64)
        where[rows.ravel()] = np.repeat(np.arange(nt), m)
        S = np.zeros((nt, m, nd, m, nd))
        for j in range(m):
            S[:, j, :, j, :] = A[rows[:, j]]
        for ii, jj, NE in couple:
            sel = np.flatnonzero(where[ii] >= 0)
            S[where[ii[sel]], pos[ii[sel]], :, pos[jj[sel]], :] += NE[sel]
        b = rhs[rows].reshape(nt, m * nd)
        x = np.linalg.solve(S.reshape(nt, m * nd, m * nd), b[..., None])[..., 0]
        sol[rows.ravel()] = x.reshape(nt * m, nd)
    return sol


def batch_tets(x: np.ndarray, cells: np.ndarray, pt: TentPitcher,
               batch: Batch) -> dict[str, np.ndarray]:
    """The spacetime tetrahedra of a batch of tents, for both tent paths.

    One tetrahedron per cell of each tent's patch (tents in batch order, each patch in the
    pitcher's order): its cell, the tent vertex's local index k in it, the tent's index in the
    batch, the coordinates (v_old, a, b, v_new) in (x, y, t) and ``ptr`` (tent i's rows are
    ``ptr[i]:ptr[i + 1]``).
    """
    v = batch.vertices
    start = pt.patch_ptr[v]
    cnt = pt.patch_ptr[v + 1] - start
    ptr = np.zeros(v.size + 1, dtype=np.int64)
    np.cumsum(cnt, out=ptr[1:])
    idx = np.arange(ptr[-1]) + np.repeat(start - ptr[:-1], cnt)
    cell, k = pt.patch_cell[idx], pt.patch_local[idx]
    tent = np.repeat(np.arange(v.size), cnt)
    c = cells[cell]
    r = np.arange(cell.size)
    vv, a, b = c[r, k], c[r, (k + 1) % 3], c[r, (k + 2) % 3]
    t = pt.t
    coords = np.empty((cell.size, 4, 3))
    for j, (node, tt) in enumerate(((vv, t[vv]), (a, t[a]), (b, t[b]),
                                    (vv, batch.t_new[tent]))):
        coords[:, j, :2] = x[node]
        coords[:, j, 2] = tt
    return {"cell": cell, "k": k, "tent": tent, "coords": coords, "ptr": ptr}
