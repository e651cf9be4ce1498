"""Compiled aSDG tents (asdg/ctents.py) against the NumPy reference (ASDGSolver.solve).

The two paths pitch the same tents from the same mesh, so their traces, boundary energies and
interface states agree to round-off: each tent's solve is an LU of a well-conditioned system
(~1e-15 per tent), and a point's history crosses tens of tents.
"""

import numpy as np
import pytest
from conftest import deep_update, dg_problem, plane_wave_scene

from fenics_rockfrac.asdg.ctents import TentReference, coefficient_matrices
from fenics_rockfrac.asdg.kernels import ElementKernels
from fenics_rockfrac.asdg.solver import ASDGSolver
from fenics_rockfrac.scene import load_scene, validate

ROUND_OFF = 1e-12  # relative, as in test_asdg.py: far below any discretisation error

# every boundary kind on one unit square (intervals along the sides), top right free, and a
# second material in a box (neighbour material across facets)
MIXED = plane_wave_scene(
    geometry={"h": 0.2, "mesh": "unstructured"},
    material={"E": 1.0, "nu": 0.25, "rho": 1.0,
              "regions": [{"box": [0.5, 0.0, 1.0, 0.5], "E": 2.0, "nu": 0.3, "rho": 1.5}]},
    boundary=[
        {"side": "left", "interval": [0.0, 0.5], "kind": "exact"},
        {"side": "left", "interval": [0.5, 1.0], "kind": "traction", "value": [0.02, -0.01],
         "time": {"kind": "smooth", "t_ramp": 0.05}},
        {"side": "bottom", "interval": [0.0, 0.5], "kind": "absorbing"},
        {"side": "bottom", "interval": [0.5, 1.0], "kind": "symmetry"},
        {"side": "right", "interval": [0.0, 0.5], "kind": "velocity", "value": [0.0, 0.01]},
        {"side": "right", "interval": [0.5, 1.0], "kind": "pressure", "pressure": 0.01},
        {"side": "top", "interval": [0.0, 0.5], "kind": "free"},
    ],
    numerics={"method": "asdg", "cfl": 0.9})


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


def _both(sc, target):
    pb = dg_problem(sc).space
    out = {}
    for kernel in ("numpy", "c"):
        s = ASDGSolver(pb, kernel=kernel)
        s.advance(target)
        out[kernel] = s
    return out["numpy"], out["c"]


def _energy_scale(s):
    """Boundary work and radiation are net sums of fluxes in and out, each a fraction of the
    state's energy: their round-off is relative to that energy, not to the net value."""
    kin, strain = s.space.energies(s.space.initial_state())
    return kin + strain + abs(s.work) + abs(s.radiated)


@pytest.mark.parametrize("p", [1, 2])
def test_coefficient_forms_reproduce_the_degree_p_kernels(p):
    """K0 (x) Mh_f and |det J| sum_d (sum_k Jinv A_k) (x) S_d are FFCx's degree-p matrices."""
    ker, ref = ElementKernels(p), TentReference(p)
    n = 4
    rng = np.random.default_rng(2)
    X = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0.5]]) + 0.3 * rng.uniform(
        size=(n, 4, 3))
    const = np.column_stack([rng.uniform(1, 2, (n, 6)), rng.uniform(0, 1, n),
                             np.where(rng.uniform(size=n) > 0.5, 1.0, -1.0)])
    unit = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    A = coefficient_matrices("volume", np.tile(unit, (n, 1, 1)), const).reshape(n, 5, 4, 5)
    Ak = 6 * A[:, :, 1:, :].transpose(0, 2, 1, 3)  # d/dX_k of P1 basis k + 1, |K_ref| = 1/6
    J = np.transpose(X[:, 1:] - X[:, :1], (0, 2, 1))
    C = np.einsum("ndk,nkce->ndce", np.linalg.inv(J), Ak)
    vol = np.abs(np.linalg.det(J))[:, None, None, None, None] * np.einsum(
        "ndce,dab->nacbe", C, ref.S)
    nd = ker.nd
    expect = ker.tabulate("volume", X, const)
    assert _rel(vol.reshape(n, nd, nd), expect) < 1e-14 * 20
    for name, f in [("front", 3), ("vertical:bonded", 1), ("vertical:free", 2),
                    ("vertical:absorbing", 1), ("vertical:symmetry", 2), ("vertical:clamped", 1),
                    ("vertical:neighbour", 2), ("interface:slip", 1),
                    ("interface:slip-neighbour", 2)]:
        K0 = coefficient_matrices(name, X, const, np.full(n, f))
        got = np.einsum("nce,ab->nacbe", K0, ref.Mh[f]).reshape(n, nd, nd)
        assert _rel(got, ker.tabulate(name, X, const, np.full(n, f))) < 1e-14 * 20, name


def test_reference_basis_is_the_basix_basis():
    """The monomial representation evaluated in C is the Lagrange basis of the forms."""
    from fenics_rockfrac.asdg.kernels import tabulate_reference

    for p in (1, 2, 3):
        ref = TentReference(p)
        pts = np.random.default_rng(p).uniform(0, 0.3, size=(7, 3))
        mono = np.prod(pts[:, None, :] ** ref.mexp[None], axis=2)
        assert np.allclose(mono @ ref.coef.T, tabulate_reference("tetrahedron", p, pts),
                           rtol=0, atol=1e-13)
        for f in range(4):  # the facet nodes span the facet's mass matrix
            off = np.setdiff1d(np.arange(ref.Xt.shape[0]), ref.fnodes[f])
            assert np.abs(ref.Mh[f][off]).max() < 1e-15


@pytest.mark.parametrize("p", [1, 2])
def test_compiled_tents_match_numpy_on_the_plane_wave(p):
    sc = plane_wave_scene(geometry={"h": 0.2}, numerics={"method": "asdg", "cfl": 0.9,
                                                         "degree": p})
    ref, got = _both(sc, 0.15)
    assert got.elements == ref.elements > 0
    assert _rel(got.trace, ref.trace) < ROUND_OFF
    assert got.radiated == pytest.approx(ref.radiated, rel=0, abs=ROUND_OFF * _energy_scale(ref))
    s = got.kernel_seconds
    assert s["tabulation"] > 0 and s["assembly"] > 0 and s["solve"] > 0


@pytest.mark.parametrize("p", [1, 2])
def test_compiled_tents_match_numpy_with_every_boundary_kind(p):
    ref, got = _both(deep_update(MIXED, {"numerics": {"degree": p}}), 0.2)
    assert _rel(got.trace, ref.trace) < ROUND_OFF
    assert got.work != 0 and got.radiated != 0
    scale = _energy_scale(ref)
    assert got.work == pytest.approx(ref.work, rel=0, abs=ROUND_OFF * scale)
    assert got.radiated == pytest.approx(ref.radiated, rel=0, abs=ROUND_OFF * scale)


@pytest.mark.parametrize("solver", ["lapack", "dense"])
def test_tent_solvers_agree(solver):
    """The ring/chain block LU, its LAPACK variant and the dense solve of each tent."""
    sc = deep_update(MIXED, {"numerics": {"degree": 2}})
    pb = dg_problem(sc).space
    runs = []
    for ts in ("structured", solver):
        s = ASDGSolver(pb, kernel="c")
        s.tent_solver = ts
        s.advance(0.1)
        runs.append(s.trace)
    assert _rel(runs[1], runs[0]) < ROUND_OFF


def test_compiled_tents_match_numpy_at_an_impact_interface():
    """The bar impact (D = 1 interface: contact, then separation) through the mode iteration."""
    sc = load_scene("bar-impact", ["numerics.method='asdg'", "numerics.degree=1",
                                   "numerics.cfl=0.9", "output.png=false",
                                   "output.fields=false"])
    from fenics_rockfrac.material import Material

    c_d = Material.from_young(65e9, 0.27, 2600.0).c_d
    ref, got = _both(sc, 2.4 * 0.1 / c_d)  # past the separation at 2 L / c_d
    # the iteration counts may differ by one: a mode test at s_B,1 = 0 (at rest) can fall
    # either way at round-off, and both choices converge to the same state
    assert got.mode_iterations > 0 and ref.mode_iterations > 0
    assert got.mode_unconverged == ref.mode_unconverged == 0
    assert _rel(got.trace, ref.trace) < ROUND_OFF
    assert np.abs(got.gap - ref.gap).max() <= ROUND_OFF * np.abs(ref.gap).max()
    assert ref.gap.max() > 0  # separated
    assert np.array_equal(got.eta, ref.eta) or _rel(got.eta, ref.eta) < ROUND_OFF
    assert np.abs(got.D - ref.D).max() <= ROUND_OFF


def test_compiled_tents_match_numpy_at_a_damaging_interface():
    """A bonded interface (D = 0) pulled past its strength: damage growing (exact integrator
    per point, mixed bonded/slip/separation weights).

    Compared while D grows (0.05): once the interface opens (D -> 1, t > 3e-5 here) the
    separation switch amplifies round-off, and the reference run in another tent order
    (batched vs sequential) differs from itself by ~1e-11.
    """
    import test_interfaces

    sc = deep_update(test_interfaces.BAR, {
        "boundary": test_interfaces.BAR["boundary"][:3] + [
            {"side": "right", "kind": "traction", "value": [3.0e6, 0.0],
             "time": {"kind": "smooth", "t_ramp": 2e-5}}],
        "geometry": {"h": 0.01},
        "numerics": {"method": "asdg", "degree": 1, "cfl": 0.9}})
    ref, got = _both(sc, 2.6e-5)
    assert 0.01 < ref.D.max() < 0.5
    assert _rel(got.trace, ref.trace) < ROUND_OFF
    assert np.abs(got.D - ref.D).max() <= ROUND_OFF
    assert got.work == pytest.approx(ref.work, rel=0, abs=ROUND_OFF * _energy_scale(ref))


@pytest.mark.parametrize("p", [1, 2])
def test_compiled_tents_match_numpy_at_a_pressurised_crack(p):
    """An oblique open crack (D = 1) on an unstructured mesh, its faces under a ramped
    pressure: the pressure load enters every mode iteration, the gap rate and the work."""
    sc = validate({
        "scene": {"t_end": 0.3},
        "geometry": {"h": 0.2, "mesh": "unstructured"},
        "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
        "boundary": [{"side": s, "kind": "absorbing"} for s in ("left", "right", "bottom")],
        "interface": [{"segment": [0.2, 0.3, 0.8, 0.7], "D": 1.0, "eta": 0.0,
                       "pressure": 0.01, "time": {"kind": "smooth", "t_ramp": 0.1}}],
        "numerics": {"method": "asdg", "degree": p, "cfl": 0.9}})
    ref, got = _both(sc, 0.25)
    assert ref.gap.min() > 0 and ref.crack_work > 0  # opened by the pressure
    assert _rel(got.trace, ref.trace) < ROUND_OFF
    assert np.abs(got.gap - ref.gap).max() <= ROUND_OFF * np.abs(ref.gap).max()
    assert got.crack_work == pytest.approx(ref.crack_work, rel=ROUND_OFF)
    assert got.work == pytest.approx(ref.work, rel=0, abs=ROUND_OFF * _energy_scale(ref))


def test_scene_kernel_key_selects_the_tent_path():
    """numerics.kernel = "c" (default): compiled tents; "numpy" or "ufl": the reference."""
    for key, expect in (("c", "c"), ("numpy", "numpy"), ("ufl", "numpy")):
        sc = plane_wave_scene(geometry={"h": 0.5}, numerics={"method": "asdg", "cfl": 0.9,
                                                             "kernel": key})
        assert ASDGSolver(dg_problem(sc).space).kernel == expect
    with pytest.raises(ValueError, match="kernel"):
        ASDGSolver(dg_problem(plane_wave_scene(
            geometry={"h": 0.5}, numerics={"method": "asdg", "cfl": 0.9})).space, kernel="fast")
