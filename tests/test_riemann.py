"""The Riemann solutions of MODEL.md section 2, checked in NumPy against closed forms."""

import numpy as np
import pytest

from fenics_rockfrac.interface import riemann as R

rng = np.random.default_rng(7)


def test_bonded_satisfies_both_characteristics():
    s_p, s_m, v_p, v_m = rng.normal(size=(4, 50))
    Zp, Zm = rng.uniform(0.5, 5.0, size=(2, 50))
    s, v = R.bonded_scalar(s_p, s_m, v_p, v_m, Zp, Zm)
    # wave leaving '+' (outward normal n): s - Z+ v invariant; leaving '-': s + Z- v invariant
    np.testing.assert_allclose(s - Zp * v, s_p - Zp * v_p, atol=1e-12)
    np.testing.assert_allclose(s + Zm * v, s_m + Zm * v_m, atol=1e-12)


def test_bonded_impact_is_compressive():
    # '+' side moves along n toward '-' at V, '-' moves back at V: equal bars, s = -Z V, v = 0
    Z, V = 3.0, 2.0
    s, v = R.bonded_scalar(0.0, 0.0, V, -V, Z, Z)
    assert s == pytest.approx(-Z * V)
    assert v == pytest.approx(0.0)


def test_bonded_pull_moves_interface_toward_pull():
    # '-' bar pulled along +n (tension on the '-' side, s- > 0): interface velocity along +n
    s, v = R.bonded_scalar(0.0, 1.0, 0.0, 0.0, 2.0, 2.0)
    assert v > 0
    assert s == pytest.approx(0.5)


def test_bimaterial_transmission_closed_form():
    # incident right-going wave in '+' (v_i, s_i = -Z1 v_i) hits a '-' medium at rest
    Z1, Z2, vi = 3.0, 1.0, 1.0
    s, v = R.bonded_scalar(-Z1 * vi, 0.0, vi, 0.0, Z1, Z2)
    assert v == pytest.approx(2 * Z1 / (Z1 + Z2) * vi)  # transmitted particle velocity
    assert s == pytest.approx(-Z2 * v)                   # transmitted wave: s = -Z2 v


def test_uniform_state_is_reproduced():
    s0, v0 = rng.normal(size=(2, 20))
    Zp, Zm = rng.uniform(1, 3, size=(2, 20))
    s, v = R.bonded_scalar(s0, s0, v0, v0, Zp, Zm)
    np.testing.assert_allclose(s, s0, atol=1e-13)
    np.testing.assert_allclose(v, v0, atol=1e-13)


def test_vector_split_uses_each_impedance():
    th = rng.uniform(0, 2 * np.pi, 30)
    n = np.array([np.cos(th), np.sin(th)])
    t = np.array([-n[1], n[0]])
    s_p, s_m, v_p, v_m = rng.normal(size=(4, 2, 30))
    Z1p, Z2p, Z1m, Z2m = rng.uniform(1, 4, size=(4, 30))
    F = R.bonded(R.Side(s_p, v_p, Z1p, Z2p), R.Side(s_m, v_m, Z1m, Z2m), n)
    for e, Zp, Zm in ((n, Z1p, Z1m), (t, Z2p, Z2m)):
        comp = [np.sum(a * e, axis=0) for a in (s_p, s_m, v_p, v_m)]
        s, v = R.bonded_scalar(*comp, Zp, Zm)
        np.testing.assert_allclose(np.sum(F.s * e, axis=0), s, atol=1e-12)
        np.testing.assert_allclose(np.sum(F.v_plus * e, axis=0), v, atol=1e-12)


def test_boundary_fluxes():
    n = np.array([[0.6], [0.8]])
    s, v = rng.normal(size=(2, 2, 1))
    Z1, Z2 = 3.0, 1.5
    S = np.array([[0.3], [-0.2]])
    F = R.traction(s, v, Z1, Z2, S, n)
    np.testing.assert_allclose(F.s, S)
    # the outgoing characteristic is kept: (S - s) = Z (v* - v), per component
    d = F.v_plus - v
    t = np.array([-n[1], n[0]])
    assert np.sum((S - s) * n) == pytest.approx(Z1 * np.sum(d * n))
    assert np.sum((S - s) * t) == pytest.approx(Z2 * np.sum(d * t))
    V = np.array([[1.0], [2.0]])
    F = R.velocity(s, v, Z1, Z2, V, n)
    np.testing.assert_allclose(F.v_plus, V)
    assert np.sum((F.s - s) * n) == pytest.approx(Z1 * np.sum((V - v) * n))
    F = R.absorbing(s, v, Z1, Z2, n)  # no incoming wave: s* = -Z v* per component
    assert np.sum(F.s * n) == pytest.approx(-Z1 * np.sum(F.v_plus * n))
    assert np.sum(F.s * t) == pytest.approx(-Z2 * np.sum(F.v_plus * t))
    F = R.symmetry(s, v, Z1, Z2, n)
    assert np.sum(F.v_plus * n) == pytest.approx(0.0, abs=1e-14)
    assert np.sum(F.s * t) == pytest.approx(0.0, abs=1e-14)


def test_free_surface_doubles_velocity():
    # incident wave arriving at a free surface (outward n): v_i, s_i = -Z v_i
    Z, vi = 2.0, 0.7
    S, v = R.traction_scalar(-Z * vi, vi, Z, 0.0)
    assert S == 0.0
    assert v == pytest.approx(2 * vi)


def test_same_function_builds_ufl():
    """The UFL flux assembled on a facet equals the NumPy evaluation of the same function."""
    import ufl
    from dolfinx import fem, mesh
    from mpi4py import MPI

    msh = mesh.create_unit_square(MPI.COMM_SELF, 2, 2)
    n = ufl.FacetNormal(msh)
    vals = {k: rng.normal(size=2) for k in ("s_p", "s_m", "v_p", "v_m")}
    c = {k: fem.Constant(msh, v) for k, v in vals.items()}
    Z = (2.0, 1.0, 3.0, 1.5)
    Fu = R.bonded(R.Side(c["s_p"], c["v_p"], *Z[:2]), R.Side(c["s_m"], c["v_m"], *Z[2:]), n)
    left = mesh.locate_entities_boundary(msh, 1, lambda x: np.isclose(x[0], 0.0))
    tags = mesh.meshtags(msh, 1, np.sort(left), np.ones(left.size, dtype=np.int32))
    ds = ufl.Measure("ds", msh, subdomain_data=tags)
    nn = np.array([[-1.0], [0.0]])
    s_p, s_m, v_p, v_m = (vals[k][:, None] for k in ("s_p", "s_m", "v_p", "v_m"))
    Fn = R.bonded(R.Side(s_p, v_p, *Z[:2]), R.Side(s_m, v_m, *Z[2:]), nn)
    for comp in range(2):
        for fu, fn in ((Fu.s, Fn.s), (Fu.v_plus, Fn.v_plus)):
            got = fem.assemble_scalar(fem.form(fu[comp] * ds(1)))
            assert got == pytest.approx(fn[comp, 0], rel=1e-12, abs=1e-12)
