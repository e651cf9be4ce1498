"""Tent pitching: causality (cone condition), the final time, independence of a batch."""

import numpy as np
import pytest

import fenics_rockfrac  # noqa: F401
from fenics_rockfrac.asdg.pitch import TentPitcher, front_gradient


def _mesh(kind: str):
    from dolfinx import mesh as dmesh
    from mpi4py import MPI

    if kind == "graded":  # a structured mesh squeezed toward a corner: small next to large
        msh = dmesh.create_unit_square(MPI.COMM_SELF, 12, 12, dmesh.CellType.triangle)
        x = msh.geometry.x[:, :2] ** 3
    else:
        msh = dmesh.create_unit_square(MPI.COMM_SELF, 9, 7, dmesh.CellType.triangle,
                                       diagonal=dmesh.DiagonalType.crossed)
        x = msh.geometry.x[:, :2].copy()
        rng = np.random.default_rng(3)  # perturbed interior vertices: obtuse triangles
        inner = np.all((x > 1e-9) & (x < 1 - 1e-9), axis=1)
        x[inner] += rng.uniform(-0.03, 0.03, size=(inner.sum(), 2))
    return x, np.asarray(msh.geometry.dofmaps[0])


@pytest.mark.parametrize("kind", ["perturbed", "graded"])
def test_pitching_causal_and_complete(kind):
    x, cells = _mesh(kind)
    c_max, safety = 2.0, 0.9
    tp = TentPitcher(x, cells, c_max, safety)
    edges = {tuple(e) for e in tp.edges}
    outputs = [0.05, 0.125, 0.2]
    ntents = 0
    for target in outputs:
        while (b := tp.pitch(target)) is not None:
            vs = set(b.vertices.tolist())
            # independent: no two pitched vertices share an edge (so no triangle)
            assert not any((i, j) in edges for i in vs for j in vs if i < j)
            assert np.all(b.t_new > b.t_old) and np.all(b.t_new <= target)
            tp.commit(b)
            ntents += b.vertices.size
            # cone condition on every triangle of the new front (hence on every tent top)
            g = front_gradient(x, cells, tp.t[cells])
            assert g.max() <= safety / c_max * (1 + 1e-12)
            assert tp.t.max() <= target
        assert np.all(tp.t == target)  # flat at the output time: every triangle got there
    assert ntents == tp.tents > x.shape[0]


def test_pitcher_rejects_bad_input():
    x, cells = _mesh("perturbed")
    with pytest.raises(ValueError, match="safety"):
        TentPitcher(x, cells, 1.0, safety=1.2)
    with pytest.raises(ValueError, match="c_max"):
        TentPitcher(x, cells, 0.0)
    with pytest.raises(ValueError, match="max_height"):
        TentPitcher(x, cells, 1.0, max_height=0.0)


def test_max_height_caps_every_tent_and_keeps_the_cone_condition():
    """With max_height (a pulse's period over 20, set by the aSDG method) no tent rises by
    more than it, the front stays causal and still reaches the target flat; the same mesh
    without the cap takes fewer, taller tents."""
    x, cells = _mesh("graded")
    c_max, safety, cap = 2.0, 0.9, 0.004
    free = TentPitcher(x, cells, c_max, safety)
    assert (free.slope * free.H).max() > 5 * cap  # the cap binds on the large cells
    tp = TentPitcher(x, cells, c_max, safety, max_height=cap)
    for t in (tp, free):
        while (b := t.pitch(0.05)) is not None:
            assert np.all(b.t_new - b.t_old <= (cap if t is tp else np.inf) * (1 + 1e-12))
            t.commit(b)
            assert front_gradient(x, cells, t.t[cells]).max() <= safety / c_max * (1 + 1e-12)
        assert np.all(t.t == 0.05)
    assert tp.tents > free.tents
