"""Mesh modification: clipping, quadrature, and the conservative transfer of a vertex move."""

import numpy as np
import pytest
from conftest import dg_problem

from fenics_rockfrac.cracks.adapt import (
    clip,
    min_angles,
    move_vertex,
    polygon_area,
    polygon_quadrature,
)


def test_clip_and_quadrature():
    A = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    B = np.array([[0.5, -0.5], [1.0, 1.0], [-0.5, 0.5]])
    P = clip(A, B)
    assert polygon_area(P) == pytest.approx(polygon_area(clip(B, A)))
    assert 0 < polygon_area(P) < 0.5
    X, w = polygon_quadrature(P, 4)
    assert w.sum() == pytest.approx(abs(polygon_area(P)))
    # exact for a degree-4 polynomial: compare with a fine sampling by clipping sub-triangles
    f = lambda x: x[:, 0] ** 3 * x[:, 1] + x[:, 1] ** 2  # noqa: E731
    Xr, wr = polygon_quadrature(P, 12)
    assert np.dot(w, f(X)) == pytest.approx(np.dot(wr, f(Xr)), rel=1e-12)
    # the pieces of B cut by the two halves of a square add up to B's part in the square
    sq1 = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]) * [0.5, 1]
    sq2 = sq1 + [0.5, 0]
    whole = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    assert (polygon_area(clip(B, sq1)) + polygon_area(clip(B, sq2))
            == pytest.approx(polygon_area(clip(B, whole))))
    assert min_angles(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]),
                      np.array([[0, 1, 2]]))[0] == pytest.approx(45.0)


def _problem(initial, p=2):
    return dg_problem({
        "scene": {"t_end": 1.0}, "geometry": {"h": 0.2, "mesh": "unstructured"},
        "material": {"E": 1.0, "nu": 0.25, "rho": 2.0}, "initial": initial,
        "numerics": {"degree": p}})


def _interior_vertex(pb):
    x = pb.domain.msh.geometry.x
    d = np.linalg.norm(x[:, :2] - 0.5, axis=1)
    return int(np.argmin(d))


@pytest.mark.parametrize("p", [1, 3])
def test_uniform_state_is_kept_exactly(p):
    sig = [1.0, -2.0, 0.5]
    pb = _problem({"kind": "uniform", "v": [0.3, -0.4], "sigma": sig}, p)
    y = pb.space.initial_state()
    y0 = y.copy()
    v = _interior_vertex(pb)
    info = move_vertex(pb.space, y, v, tuple(pb.domain.msh.geometry.x[v, :2] + [0.02, -0.015]))
    np.testing.assert_allclose(y, y0, rtol=1e-12, atol=1e-13)
    assert info["energy_after"] == pytest.approx(info["energy_before"], rel=1e-12)
    out = pb.space.new_vector()
    pb.refresh_geometry()  # what the pipeline does after a crack check
    pb.system.rhs(0.0, y, out)  # the rebuilt kernels see the moved geometry
    assert np.all(np.isfinite(out.array))


def test_momentum_of_a_smooth_field_is_conserved_and_energy_change_reported():
    pb = _problem({"kind": "plane-wave", "angle": 30.0, "wavelength": 0.8})
    y = pb.space.initial_state()
    v = _interior_vertex(pb)
    info = move_vertex(pb.space, y, v, tuple(pb.domain.msh.geometry.x[v, :2] + [0.03, 0.02]))
    m0, m1 = info["momentum_before"], info["momentum_after"]
    assert np.max(np.abs(m1 - m0)) < 1e-12 * np.max(np.abs(m0))
    # a projection loses (never gains) energy, and only a little for a resolved field
    assert info["energy_after"] <= info["energy_before"] * (1 + 1e-12)
    assert info["energy_after"] > 0.99 * info["energy_before"]


def test_refuses_a_move_below_the_quality_floor_and_changes_nothing():
    pb = _problem({"kind": "plane-wave"})
    y = pb.space.initial_state()
    y0, x0 = y.copy(), pb.domain.msh.geometry.x.copy()
    v = _interior_vertex(pb)
    far = tuple(pb.domain.msh.geometry.x[v, :2] + [0.15, 0.0])
    with pytest.raises(ValueError, match="minimum angle|invert"):
        move_vertex(pb.space, y, v, far, min_angle_floor=20.0)
    np.testing.assert_array_equal(y, y0)
    np.testing.assert_array_equal(pb.domain.msh.geometry.x, x0)


@pytest.mark.parametrize("model, want_deg", [("l2", 45.0), ("mc", 36.65)])
def test_nucleation_plane_under_uniaxial_compression_gets_an_aligned_edge(model, want_deg):
    """Uniform compression along y: the critical plane from the vertex stress, then an edge
    moved onto it; the edge's direction matches within 2 deg (here: to round-off)."""
    import math

    from fenics_rockfrac.cracks.adapt import align_edge
    from fenics_rockfrac.cracks.nucleation import critical_planes, vertex_stresses
    from fenics_rockfrac.interface.strength import model_parameters

    pb = _problem({"kind": "uniform", "sigma": [0.0, -1.0, 0.0]})
    y = pb.space.initial_state()
    ids, s = vertex_stresses(pb.space, y)
    th, _, conj = critical_planes(s[:, 0], s[:, 1], s[:, 2], model, model_parameters(model, 0.3))
    node = _interior_vertex(pb)  # uniform state: every vertex has the same critical plane
    from_axis = math.degrees(abs(th[0] - math.pi / 2))
    assert from_axis == pytest.approx(want_deg, abs=0.1)
    res = align_edge(pb.space, y, node, float(th[0]), min_angle_floor=10.0)
    err = abs((res["direction"] - th[0] + math.pi / 2) % math.pi - math.pi / 2)
    assert math.degrees(err) < 2.0
    assert math.degrees(err) < 1e-9
    np.testing.assert_allclose(y, pb.space.initial_state(), atol=1e-12)  # uniform: exactly kept
    msh = pb.domain.msh
    assert float(min_angles(msh.geometry.x, msh.geometry.dofmaps[0]).min()) >= 10.0 - 1e-9
