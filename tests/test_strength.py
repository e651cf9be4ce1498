"""Effective stresses and compressive strength (MODEL.md §6), and `rockfrac strength`."""

import json
import math

import numpy as np
import pytest
from conftest import rockfrac

from fenics_rockfrac.interface.strength import (
    compressive_strength,
    critical_plane,
    fracture_angle,
    l2,
    matched_mc,
    model_parameters,
    mohr_coulomb,
    mohr_coulomb_cutoff,
    register_effective_stress,
    traction_on_plane,
)

KS = np.linspace(0.05, 1.0, 20)


def test_strength_identities():
    k, s_bar = 0.3, 5.0
    beta = 1.0 / k
    # (15): l2 fails in tension at s_bar and in shear at s_bar / beta
    assert l2(s_bar, 0.0, beta) == pytest.approx(s_bar)
    assert l2(0.0, s_bar / beta, beta) == pytest.approx(s_bar)
    assert l2(-3.0, 0.0, beta) == 0.0  # compression alone does not damage
    # (18): MC with strength s_mc fails in tension at s_mc / k, in shear at s_mc
    m = matched_mc(k, s_bar)
    assert m["beta"] == pytest.approx(beta)
    s_mc = m["s_bar_mc"]
    assert mohr_coulomb(s_mc / k, 0.0, k) == pytest.approx(s_mc)
    assert mohr_coulomb(0.0, s_mc, k) == pytest.approx(s_mc)
    # (19): matched, both reach their strengths at the same tension and the same shear
    assert s_mc / k == pytest.approx(s_bar)
    assert s_mc == pytest.approx(s_bar / beta)
    # the cut-off model: tensile strength t_cut whatever k, MC in compression
    assert mohr_coulomb_cutoff(0.2, 0.0, k, s_bar=s_mc, t_cut=0.2) == pytest.approx(s_mc)
    assert mohr_coulomb_cutoff(-1.0, 2.0, k, s_bar=s_mc, t_cut=0.2) == mohr_coulomb(-1, 2, k)


def test_paper_numbers_at_k_03():
    assert compressive_strength("l2", 0.3) == pytest.approx(0.6)
    assert compressive_strength("mc", 0.3) == pytest.approx(0.8064, abs=5e-5)
    assert math.degrees(fracture_angle("mc", 0.3)) == pytest.approx(36.65, abs=0.005)
    assert math.degrees(fracture_angle("l2", 0.3)) == 45.0


@pytest.mark.parametrize("k", KS)
def test_mc_matches_rock_mechanics_form(k):
    phi = math.atan(k)
    c = k * 1.0  # cohesion = shear strength tau_bar
    assert compressive_strength("mc", k) == pytest.approx(2 * c * math.cos(phi) /
                                                          (1 - math.sin(phi)), rel=1e-12)
    assert compressive_strength("l2", k) / (k * 1.0) == pytest.approx(2.0)


@pytest.mark.parametrize("model", ["l2", "mc", "mc-cutoff"])
@pytest.mark.parametrize("k", [0.1, 0.3, 0.6, 1.0])
def test_numerical_critical_plane_under_uniaxial_compression(model, k):
    p = 1.0
    sigma = np.array([[0.0, 0.0], [0.0, -p]])  # compression along y
    params = model_parameters(model, k)
    th, smax = critical_plane(sigma, model, **params)
    from_axis = math.degrees(min(abs(th - math.pi / 2), abs(th - math.pi / 2) % math.pi))
    from_axis = min(from_axis, 180 - from_axis)
    assert from_axis == pytest.approx(math.degrees(fracture_angle(model, k)), abs=0.5)
    # and the load at which the maximum reaches the strength is the closed-form p_bar
    strength = {"l2": 1.0, "mc": k, "mc-cutoff": k}[model]
    assert strength / smax * p == pytest.approx(compressive_strength(model, k), rel=1e-6)


def test_user_defined_effective_stress_plugs_in():
    def hyperbolic(s1, tau, k=0.3, a=0.5):
        from fenics_rockfrac.ops import ops_for

        ops = ops_for(s1, tau)
        return ops.sqrt(tau * tau + (a * k) ** 2) + k * s1 - a * k

    register_effective_stress("hyperbolic", hyperbolic)
    sigma = np.array([[0.0, 0.0], [0.0, -1.0]])
    th, smax = critical_plane(sigma, "hyperbolic", k=0.3)
    s1, tau = traction_on_plane(sigma, th)
    assert smax == pytest.approx(hyperbolic(s1, tau))
    assert 0 < th < math.pi


def test_strength_command(tmp_path):
    r = rockfrac("strength", "--k", "0.3", "--json", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    rows = {m["model"]: m for m in data["models"]}
    assert rows["l2"]["p_bar/s_bar"] == pytest.approx(0.6)
    assert rows["mc"]["p_bar/s_bar"] == pytest.approx(0.8064, abs=5e-5)
    assert rows["mc"]["theta_deg"] == pytest.approx(36.65, abs=0.005)
    curve = np.loadtxt(tmp_path / "fig5.csv", delimiter=",", skiprows=1)
    assert curve[0, 1:] == pytest.approx([2.0, 2.0])          # k = 0: both 2
    assert curve[-1, 2] == pytest.approx(2 * (1 + math.sqrt(2)))  # k = 1: MC 2(1 + sqrt 2)
    assert np.all(curve[:, 1] == 2.0)
    assert (tmp_path / "fig5.png").stat().st_size > 5000
    bad = rockfrac("strength", "--k", "1.5", "--out", str(tmp_path))
    assert bad.returncode == 2 and "--k = 1.5: allowed 0 <= k <= 1" in bad.stderr


def _reference_critical_plane(sigma, f, params):
    """The search the package had before: a 721-point grid refined by a bounded scalar
    minimisation (scipy), kept here as an independent reference."""
    from scipy.optimize import minimize_scalar

    def seff(th):
        s1, tau = traction_on_plane(sigma, th)
        return float(f(s1, tau, **params))

    grid = np.linspace(0.0, np.pi, 721, endpoint=False)
    s1, tau = traction_on_plane(sigma, grid)
    i = int(np.argmax(np.asarray(f(s1, tau, **params), dtype=float)))
    h = grid[1] - grid[0]
    res = minimize_scalar(lambda th: -seff(th), bounds=(grid[i] - h, grid[i] + h),
                          method="bounded", options={"xatol": 1e-10})
    return float(res.x) % np.pi, -float(res.fun)


@pytest.mark.parametrize("model", ["l2", "mc", "mc-cutoff"])
def test_vectorised_critical_planes_equal_the_scalar_search(model):
    from fenics_rockfrac.interface.strength import critical_planes, effective_stress

    rng = np.random.default_rng(3)
    S = rng.normal(size=(40, 3))
    params = model_parameters(model, 0.3)
    th, smax, _ = critical_planes(S[:, 0], S[:, 1], S[:, 2], model, params)
    f = effective_stress(model)
    for i, (sxx, syy, sxy) in enumerate(S):
        sigma = np.array([[sxx, sxy], [sxy, syy]])
        _, ref = _reference_critical_plane(sigma, f, params)
        assert smax[i] == pytest.approx(ref, rel=1e-9, abs=1e-12)
        s1, tau = traction_on_plane(sigma, th[i])  # the plane found carries that maximum
        assert float(f(s1, tau, **params)) == pytest.approx(ref, rel=1e-9, abs=1e-12)
