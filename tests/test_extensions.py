"""Terms added to the form from Python: exact responses, their energy booked right."""

import math

import numpy as np
import pytest
import ufl
from conftest import deep_update
from fenics_rockfrac.forms import bonded_flux
from fenics_rockfrac.forms.user import Extensions, Term

from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate

RHO, G = 2.0, (3.0, -4.0)
FREE = {  # a free square of uniform material, at rest
    "scene": {"t_end": 0.5},
    "geometry": {"h": 0.25, "mesh": "unstructured"},
    "material": {"E": 1.0, "nu": 0.25, "rho": RHO},
    "numerics": {"degree": 2, "cfl": 0.5},
    "output": {"fields": False, "png": False},
}


def _gravity(ctx):
    return ctx.mat.rho * ufl.dot(ufl.as_vector(G), ctx.w) * ctx.dx


def test_uniform_body_force_on_a_free_body_accelerates_it_uniformly():
    """rho dv/dt = div sigma + rho g with free sides: v = g t, sigma = 0 exactly (a state the
    space holds and RK integrates exactly), and the work equals the kinetic energy."""
    ext = Extensions(terms=(Term("gravity", _gravity, energy="work"),))
    res = run_scene(validate(FREE), None, progress=False, extensions=ext)
    t = res["t"]
    views = res.method.views()
    v = views.v.x.array.reshape(-1, 2)
    np.testing.assert_allclose(v, np.tile(np.array(G) * t, (v.shape[0], 1)), rtol=0,
                               atol=1e-12 * math.hypot(*G) * t)
    assert np.abs(views.sigma.x.array).max() < 1e-11 * RHO * math.hypot(*G) * t
    e = res["energies"]
    kinetic = 0.5 * RHO * (G[0] ** 2 + G[1] ** 2) * t ** 2  # unit area
    assert e["kinetic"] == pytest.approx(kinetic, rel=1e-12)
    assert e["work"] == pytest.approx(kinetic, rel=1e-12)
    assert abs(e["dissipated"]) < 1e-12 * kinetic
    assert "user:gravity" in res["model"]


def test_damping_term_decays_a_rigid_motion_and_books_its_dissipation():
    """-c rho v . w on a uniform motion v0 with free sides: v = v0 exp(-c t) (RK4 error) and
    the booked dissipation is the kinetic energy lost."""
    c, v0 = 1.5, np.array([0.4, -0.3])
    sc = deep_update(FREE, {"initial": {"kind": "uniform", "v": v0.tolist()}})
    ext = Extensions(terms=(Term("damping", lambda ctx: -c * ctx.mat.rho
                                 * ufl.dot(ctx.v, ctx.w) * ctx.dx, energy="dissipation"),))
    res = run_scene(validate(sc), None, progress=False, extensions=ext)
    t, dt = res["t"], res["dt"]
    v = res.method.views().v.x.array.reshape(-1, 2)
    exact = v0 * math.exp(-c * t)
    assert np.abs(v - exact).max() < 10 * (c * dt) ** 4 * np.abs(v0).max()  # RK4: (c dt)^4
    e = res["energies"]
    lost = 0.5 * RHO * (v0 @ v0) * (1 - math.exp(-2 * c * t))
    assert e["terms"]["damping"] == pytest.approx(lost, rel=1e-6)
    assert e["dissipated"] == pytest.approx(lost, rel=1e-6)  # the damping is all that is lost
    assert abs(e["balance_residual"]) < 1e-6 * e["initial"]


def test_user_interior_flux_replaces_the_bonded_one():
    """The bonded flux passed as a user flux gives the compiled kernels' result to round-off."""
    sc = validate(deep_update(FREE, {"initial": {"kind": "plane-wave", "wavelength": 0.7,
                                                 "angle": 20.0}, "scene": {"t_end": 0.2}}))
    ref = run_scene(sc, None, progress=False)
    res = run_scene(sc, None, progress=False, extensions=Extensions(interior_flux=bonded_flux))
    assert "interior-flux:user" in res["model"]
    np.testing.assert_allclose(res.state, ref.state, atol=1e-12 * np.abs(ref.state).max())


def test_user_terms_need_a_method_that_takes_them():
    sc = validate(deep_update(FREE, {"numerics": {"method": "cg-newmark", "degree": 1}}))
    ext = Extensions(terms=(Term("gravity", _gravity),))
    with pytest.raises(SetupError, match="'cg-newmark' does not take user terms"):
        run_scene(sc, None, progress=False, extensions=ext)
    with pytest.raises(ValueError, match="energy = 'heat'"):
        Term("x", _gravity, energy="heat")
