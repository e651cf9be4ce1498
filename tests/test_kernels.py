"""Each fast kernel equals its reference to round-off: bulk C == bulk NumPy == UFL assembly;
reference-mass C == NumPy == blocks of the assembled UFL mass matrix."""

import numpy as np
import pytest
from conftest import deep_update, dg_problem
from dolfinx import fem

from fenics_rockfrac.kernels import BulkOperator
from fenics_rockfrac.kernels.mass import ReferenceMass
from fenics_rockfrac.kernels.massinv import BlockMass

SCENE = {
    "scene": {"t_end": 1.0},
    "geometry": {"h": 0.2, "splits_x": [0.5]},
    "material": {"E": 3.0, "nu": 0.25, "rho": 1.3,
                 "regions": [{"box": [0.5, 0.0, 1.0, 1.0], "E": 1.0, "nu": 0.3, "rho": 2.0}]},
    "boundary": [{"side": "left", "kind": "absorbing"},
                 {"side": "top", "interval": [0.2, 0.7], "kind": "pressure", "pressure": 1.0},
                 {"side": "right", "kind": "symmetry"},
                 {"side": "bottom", "kind": "velocity", "value": [0.1, 0.2]}],
    "source": [{"kind": "explosive", "x": [0.3, 0.3], "radius": 0.1, "moment": 1.0}],
}


def _problem(p, kernel, **upd):
    return dg_problem(deep_update(SCENE, {"numerics": {"degree": p,
                                                                    "kernel": kernel}, **upd}))


@pytest.mark.parametrize("p", [1, 2, 3, 4])
def test_bulk_kernels_equal_ufl(p):
    pb = _problem(p, "ufl")
    y = np.random.default_rng(p).normal(size=pb.space.q.x.array.size)
    pb.space.q.x.array[:] = y
    L = fem.form(pb.system.term_forms["volume"] + pb.system.term_forms["interior-flux:bonded"])
    ref = np.zeros_like(y)
    fem.assemble_vector(ref, L)
    rho, lam, mu = pb.domain.cell_material
    for backend in ("numpy", "c"):
        op = BulkOperator(pb.space.W, np.sqrt(rho * (lam + 2 * mu)), np.sqrt(rho * mu), backend)
        got = np.zeros_like(y)
        op.apply(y, got)
        assert np.max(np.abs(got - ref)) < 1e-13 * np.max(np.abs(ref))


@pytest.mark.parametrize("p", [1, 3])
def test_reference_mass_equals_assembled_blocks(p):
    pb = _problem(p, "ufl")
    dense = pb.space.mass
    assert isinstance(dense, BlockMass)
    rho, lam, mu = pb.domain.cell_material
    op = BulkOperator(pb.space.W, np.ones_like(rho), np.ones_like(rho), "numpy")
    y = np.random.default_rng(1).normal(size=pb.space.q.x.array.size)
    out_ref = pb.space.new_vector()
    dense.solve(y, out_ref)
    e_ref = dense.energies(y, pb.domain.comm)
    for backend in ("numpy", "c"):
        m = ReferenceMass(op.ref, op.dofs, op.geo.nc_owned, op.geo.detJ, rho, lam, mu,
                          pb.domain.comm, backend)
        out = pb.space.new_vector()
        m.solve(y, out)
        np.testing.assert_allclose(out.array, out_ref.array, rtol=1e-11,
                                   atol=1e-12 * np.abs(out_ref.array).max())
        np.testing.assert_allclose(m.energies(y), e_ref, rtol=1e-12)


@pytest.mark.parametrize("p", [1, 2])
def test_full_rhs_identical_for_every_kernel_choice(p):
    outs = {}
    for kernel in ("ufl", "numpy", "c"):
        pb = _problem(p, kernel)
        y = np.random.default_rng(3).normal(size=pb.space.q.x.array.size)
        out = pb.space.new_vector()
        power = pb.system.rhs(0.05, y, out)
        outs[kernel] = (out.array.copy(), power)
    ref, pref = outs["ufl"]
    for kernel in ("numpy", "c"):
        got, pw = outs[kernel]
        assert np.max(np.abs(got - ref)) < 1e-11 * np.max(np.abs(ref))
        assert pw == pytest.approx(pref, rel=1e-11)


def test_rhs_with_an_interface_identical_for_every_kernel_choice():
    upd = {"geometry": {"h": 0.2, "splits_x": []},
           "interface": [{"segment": [0.0, 0.4, 1.0, 0.4], "D": 0.7, "eta": 0.6, "k": 0.4,
                          "pressure": 0.5}]}
    outs = {}
    for kernel in ("ufl", "c"):
        pb = _problem(2, kernel, **upd)
        y = np.random.default_rng(3).normal(size=pb.space.q.x.array.size)
        out = pb.space.new_vector()
        pb.system.rhs(0.05, y, out)
        outs[kernel] = out.array.copy()
    ref = outs["ufl"]
    assert np.max(np.abs(outs["c"] - ref)) < 1e-11 * np.max(np.abs(ref))


@pytest.mark.parametrize("p", [1, 2, 3])
def test_subset_kernels_equal_numpy_and_sum_to_the_whole(p):
    """Cells split into three clusters: C == NumPy on every subset (whole facet terms and the
    flux-register parts), the clusters' whole terms add up to the global operator, and the
    inverse mass on a cell list is the global one on those cells."""
    from fenics_rockfrac.kernels.bulk import FLUX0, FLUX1, FLUX_NEG, FULL0, FULL1

    pb = _problem(p, "c")
    rho, lam, mu = pb.domain.cell_material
    y = np.random.default_rng(p).normal(size=pb.space.q.x.array.size)
    ops = {be: BulkOperator(pb.space.W, np.sqrt(rho * (lam + 2 * mu)), np.sqrt(rho * mu), be)
           for be in ("numpy", "c")}
    whole = np.zeros_like(y)
    ops["c"].apply(y, whole)
    geo = ops["c"].geo
    level = np.random.default_rng(0).integers(0, 3, geo.nc)
    l0, l1 = level[geo.fc[:, 0]], level[geo.fc[:, 1]]
    got = {}
    for be, op in ops.items():
        b, reg = np.zeros_like(y), np.zeros_like(y)
        for k in range(3):
            cells = np.flatnonzero(level[: geo.nc_owned] == k).astype(np.int64)
            sel = np.flatnonzero((l0 == k) | (l1 == k)).astype(np.int64)
            a, c = l0[sel], l1[sel]
            m = (np.where(a == k, FULL0, 0) | np.where(c == k, FULL1, 0)
                 | np.where((a == k) & (c != k), FLUX1, 0)
                 | np.where((c == k) & (a != k), FLUX0 | FLUX_NEG * (k % 2), 0))
            op.apply_subset(y, b, cells, sel, m.astype(np.int32), reg, 0.3 + k, add=k != 1)
        got[be] = (b, reg)
    scale = np.abs(whole).max()
    assert np.abs(got["c"][0] - whole).max() < 1e-13 * scale
    assert np.abs(got["numpy"][0] - whole).max() < 1e-13 * scale
    assert np.abs(got["c"][1]).max() > 0.1 * scale
    assert np.abs(got["c"][1] - got["numpy"][1]).max() < 1e-13 * scale
    full = pb.space.new_vector()
    cells = np.flatnonzero(level[: geo.nc_owned] == 1).astype(np.int64)
    d = ops["c"].dofs[cells]
    for backend in ("c", "numpy"):
        mb = ReferenceMass(ops["c"].ref, ops["c"].dofs, geo.nc_owned, geo.detJ, rho, lam, mu,
                           pb.domain.comm, backend)
        mb.solve(y, full)
        out = np.zeros_like(y)
        mb.solve_cells(y, out, cells)
        assert np.abs(out[d] - full.array[d]).max() < 1e-13 * np.abs(full.array).max()
        out[d] = 0.0
        assert not out.any()


@pytest.mark.parametrize("p", [1, 3])
def test_dg_sub_spaces_without_collapse_equal_dolfinx_collapse(p):
    """collapse_dg (cell by cell) maps every dof as W.sub(i).collapse() does, up to the new
    space's own numbering: the same parent dof at the same point and component."""
    from fenics_rockfrac.diagnostics import collapse_dg

    W = _problem(p, "c").space.W
    for i in (0, 1):
        V, m = collapse_dg(W, i)
        Vc, mc = W.sub(i).collapse()
        mc = np.asarray(mc).ravel()
        assert np.array_equal(np.sort(m), np.sort(mc))
        bs = V.dofmap.bs
        x, xc = V.tabulate_dof_coordinates(), Vc.tabulate_dof_coordinates()
        where = {int(d): k for k, d in enumerate(mc)}
        for k, d in enumerate(m):  # dof k of the new space = dof where[d] of the collapsed
            kc = where[int(d)]
            assert k % bs == kc % bs
            assert np.allclose(x[k // bs], xc[kc // bs])
