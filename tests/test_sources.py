"""Gaussian sources apply exactly the asked force and moment, whatever the radius (issue 15.1).

On a [-3, 3]^2 mesh at h = 0.1 with p = 2 the fixed-degree source integral applied 6.5x the
asked force at radius 0.005, 1.93x at 0.01 and 1.02x at 0.02.
"""

import warnings

import numpy as np
import pytest
from conftest import ROCK, dg_problem

from fenics_rockfrac.scene import SceneError, validate
from fenics_rockfrac.sources import SourceWarning

XS = [0.013, -0.021]  # off the vertices: no symmetry helps the quadrature


def _scene(radius, kind="point-force", method="dg-rk", x=XS, degree=2):
    return {"scene": {"t_end": 1e-4},
            "geometry": {"width": 6.0, "height": 6.0, "origin": [-3.0, -3.0], "h": 0.1},
            "material": dict(ROCK),
            "source": [{"kind": kind, "x": x, "radius": radius, "force": [3.0, -2.0],
                        "moment": 5.0}],
            "numerics": {"degree": degree, "method": method},
            "output": {"fields": False, "png": False}}


def _moments(space_fn, load):
    """(Fx, Fy, Mxx, Myy, Mxy) of a load vector: its products with interpolated fields."""
    out = []
    fields = [lambda x: (1 + 0 * x[0], 0 * x[0]), lambda x: (0 * x[0], 1 + 0 * x[0]),
              lambda x: (x[0] - XS[0], 0 * x[0]), lambda x: (0 * x[0], x[1] - XS[1]),
              lambda x: (x[1] - XS[1], 0 * x[0])]
    for fn in fields:
        out.append(float(space_fn(lambda x, fn=fn: np.vstack(fn(x)))[: load.size] @ load))
    return np.array(out)


def _dg_load(sc):
    pb = dg_problem(sc)
    out = pb.space.new_vector().array
    pb.system.load(0.0, out)
    from dolfinx import fem

    q = fem.Function(pb.space.W)

    def interp(fn):
        q.x.array[:] = 0.0
        q.sub(0).interpolate(fn)
        return q.x.array

    return _moments(interp, out)


@pytest.mark.parametrize("radius", [0.005, 0.01, 0.02])
def test_total_force_and_moment_are_the_asked_ones_for_any_radius(radius):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        F = _dg_load(_scene(radius))
        M = _dg_load(_scene(radius, "explosive"))
    np.testing.assert_allclose(F[:2], [3.0, -2.0], rtol=1e-6)
    np.testing.assert_allclose(M[2:4], [5.0, 5.0], rtol=1e-6)  # isotropic moment M0 I
    assert np.all(np.abs(M[:2]) < 1e-6 * 5.0) and abs(M[4]) < 1e-6 * 5.0  # no net force
    # the mesh (h = 0.1) cannot resolve these Gaussians: the user is told, in one line
    msgs = [str(w.message) for w in caught if issubclass(w.category, SourceWarning)]
    assert msgs and all("\n" not in m for m in msgs)
    assert "does not resolve the Gaussian" in msgs[0] and "exact" in msgs[0]


def test_resolved_source_gives_no_warning_and_cg_newmark_applies_the_same_force():
    from dolfinx import fem
    from mpi4py import MPI

    from fenics_rockfrac.domain import Domain
    from fenics_rockfrac.methods.cg_newmark import CGNewmark

    with warnings.catch_warnings():
        warnings.simplefilter("error", SourceWarning)
        m = CGNewmark(Domain.from_scene(validate(_scene(0.3, method="cg-newmark")),
                                        MPI.COMM_WORLD))
    F = m._loads(0.0).array
    u = fem.Function(m.V)

    def interp(fn):
        u.interpolate(fn)
        return u.x.array

    np.testing.assert_allclose(_moments(interp, F)[:2], [3.0, -2.0], rtol=1e-10)


def test_source_cut_by_the_boundary_is_scaled_to_the_asked_force_with_a_warning():
    with pytest.warns(SourceWarning, match=r"the domain cuts \d+% of its Gaussian"):
        F = _dg_load(_scene(0.3, x=[-3.0, 0.0], degree=1))
    np.testing.assert_allclose(F[:2], [3.0, -2.0], rtol=1e-10)


@pytest.mark.parametrize("upd, message", [
    ({"x": [4.0, 0.0]}, r"source\[0\].x = \[4.0, 0.0\]: must lie in the domain"),
    ({"radius": 1e-12}, r"source\[0\].radius = 1e-12: allowed >= 1e-9 of the domain size"),
])
def test_sources_outside_or_below_any_resolution_are_refused(upd, message):
    sc = _scene(0.01)
    sc["source"][0].update(upd)
    with pytest.raises(SceneError, match=message):
        validate(sc)
