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


def _half_model(half, kind, x=(0.0, 0.0)):
    """The full square [-0.5, 0.5]^2 (absorbing) or its right half with a symmetry side at
    x = 0, on mirror-symmetric meshes (structured, crossed), a Ricker source at x."""
    g = {"width": 0.5 if half else 1.0, "height": 1.0, "origin": [0.0 if half else -0.5, -0.5],
         "h": 0.1, "mesh": "structured", "diagonal": "crossed"}
    sides = [{"side": s, "kind": "absorbing"} for s in ("right", "bottom", "top")]
    sides.append({"side": "left", "kind": "symmetry" if half else "absorbing"})
    return {"scene": {"name": "half" if half else "full", "t_end": 0.5}, "geometry": g,
            "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
            "source": [{"kind": kind, "x": list(x), "radius": 0.1, "moment": 1.0,
                        "force": [0.0, 1.0], "time": {"kind": "ricker", "f0": 3.0, "t0": 0.3}}],
            "boundary": sides, "numerics": {"degree": 2},
            "probes": [{"name": "a", "x": [0.25, 0.0]}, {"name": "b", "x": [0.15, 0.2]},
                       {"name": "c", "x": [0.05, -0.3]}],
            "output": {"fields": False, "png": False}}


@pytest.mark.parametrize("kind", ["explosive", "point-force"])
def test_source_on_a_symmetry_side_gives_the_full_models_solution_on_the_kept_half(kind):
    """Issue 20.1: the half model carries half the source (it was rescaled: 2x the amplitude).

    Both meshes are mirror-symmetric about x = 0 and the symmetry flux is the exact Riemann
    solution against the mirrored state, so the half model is the full one restricted to
    x >= 0 up to round-off, at every probe and every time.
    """
    from fenics_rockfrac.run import run_scene

    seis = {}
    for half in (False, True):
        with warnings.catch_warnings():
            warnings.simplefilter("error", SourceWarning)  # no cut is reported: none is scaled
            r = run_scene(validate(_half_model(half, kind)), None, progress=False)
        seis[half] = np.asarray(r.probes.table()[1])[:, 1:]
    full, halfm = seis[False], seis[True]
    scale = np.max(np.abs(full), axis=0)
    assert full.shape == halfm.shape and np.all(scale[::5] > 0)
    live = scale > 1e-6 * scale.max()  # components the symmetry does not make zero
    rel = np.max(np.abs(halfm - full), axis=0)[live] / scale[live]
    assert np.all(rel < 1e-9), rel


def test_symmetry_sides_keep_the_share_of_the_source_the_domain_holds():
    """Half of a source on one symmetry side, a quarter at a corner of two, all of it away."""
    def load(x, sym, kind):
        sc = _scene(0.3, kind, x=x, degree=1)
        sc["source"][0]["force"] = [3.0, 0.0]
        sc["boundary"] = [{"side": s, "kind": "symmetry"} for s in sym]
        return _dg_load(sc)

    with warnings.catch_warnings():
        warnings.simplefilter("error", SourceWarning)
        half = load([-3.0, 0.0], ["left"], "explosive")
        quarter = load([-3.0, -3.0], ["left", "bottom"], "explosive")
        tangential = load([0.0, -3.0], ["bottom"], "point-force")
    # _moments takes them about XS: about the source x_s, int (x - x_s) f = M + (XS - x_s) F
    np.testing.assert_allclose(half[2] + (XS[0] + 3.0) * half[0], 2.5, rtol=1e-8)
    np.testing.assert_allclose(quarter[2] + (XS[0] + 3.0) * quarter[0], 1.25, rtol=1e-8)
    np.testing.assert_allclose(quarter[3] + (XS[1] + 3.0) * quarter[1], 1.25, rtol=1e-8)
    np.testing.assert_allclose(tangential[:2], [1.5, 0.0], atol=1e-8)  # half of F = (3, 0)
    # a free side is no mirror: the cut is scaled back to the asked force, with a warning
    with pytest.warns(SourceWarning, match="scaled to the asked one"):
        free = load([-3.0, 0.0], [], "point-force")
    np.testing.assert_allclose(free[:2], [3.0, 0.0], atol=1e-10)


def test_source_near_a_symmetry_side_carries_its_mirrors_tail_and_says_so():
    sc = _scene(0.3, "point-force", x=[-2.9, 0.0], degree=1)
    sc["source"][0]["force"] = [0.0, 1.0]
    sc["boundary"] = [{"side": "left", "kind": "symmetry"}]
    with pytest.warns(SourceWarning, match="symmetry side left.*mirror source"):
        F = _dg_load(sc)
    np.testing.assert_allclose(F[:2], [0.0, 1.0], atol=1e-10)  # its own force, whole


def test_point_force_across_a_symmetry_side_is_refused():
    sc = _scene(0.3, "point-force", x=[-3.0, 0.0])
    sc["boundary"] = [{"side": "left", "kind": "symmetry"}]
    with pytest.raises(SceneError, match=r"source\[0\].force = \[3.0, -2.0\]: a point force "
                       r"centred on the symmetry side left must lie along it"):
        validate(sc)
