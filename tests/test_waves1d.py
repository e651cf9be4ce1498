"""1D wave problems with closed-form answers: material interface, free surface, absorbing
boundary, traction and velocity loads. The strip has symmetry planes top and bottom."""

import numpy as np
import pytest
from conftest import ROCK, strip_scene

from fenics_rockfrac.exact import interface_coefficients
from fenics_rockfrac.material import Material
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate

SOFT = {"E": 8.0e9, "nu": 0.25, "rho": 1800.0}


def _peak(series: np.ndarray, t: np.ndarray, window: tuple[float, float]) -> float:
    m = (t >= window[0]) & (t <= window[1])
    s = series[m]
    return float(s[np.argmax(np.abs(s))])


def test_bimaterial_reflection_transmission():
    hard, soft = Material.from_young(**ROCK), Material.from_young(**SOFT)
    assert hard.Z_1 / soft.Z_1 >= 3.0
    sc = strip_scene(
        length=1.6, scene={"t_end": 1.55e-4},
        geometry={"h": 0.02, "splits_x": [0.8]},
        material={"regions": [{"box": [0.8, 0.0, 1.6, 0.04], **SOFT}]},
        initial={"x0": [0.3, 0.0]},
        probes=[{"name": "a", "x": [0.55, 0.02]}, {"name": "b", "x": [0.9, 0.02]}])
    res = run_scene(validate(sc), None, progress=False)
    pr = res.probes
    t = np.array(pr.times)
    c1, c2 = hard.c_d, soft.c_d
    coef = interface_coefficients(hard.Z_1, soft.Z_1)
    t_inc = 0.25 / c1
    t_ref = (0.5 + 0.25) / c1
    t_tr = 0.5 / c1 + 0.1 / c2
    w = 0.15 / c1
    inc = _peak(pr.series("a", "vx"), t, (t_inc - w, t_inc + w))
    ref = _peak(pr.series("a", "vx"), t, (t_ref - w, t_ref + w))
    tra = _peak(pr.series("b", "vx"), t, (t_tr - w, t_tr + w))
    s_tra = _peak(pr.series("b", "sxx"), t, (t_tr - w, t_tr + w))
    print(inc, ref / inc, coef["v_reflected"], tra / inc, coef["v_transmitted"])
    assert inc == pytest.approx(1.0, rel=0.01)
    assert ref / inc == pytest.approx(coef["v_reflected"], rel=0.01)
    assert tra / inc == pytest.approx(coef["v_transmitted"], rel=0.01)
    # transmitted stress: s = -Z2 v, i.e. s_t / s_i = 2 Z2 / (Z1 + Z2)
    assert s_tra / (-hard.Z_1 * inc) == pytest.approx(coef["s_transmitted"], rel=0.01)


def test_free_surface_doubles_velocity_and_cancels_stress():
    m = Material.from_young(**ROCK)
    sc = strip_scene(
        length=0.6, scene={"t_end": 0.5 / m.c_d}, geometry={"h": 0.02},
        boundary=[{"side": "bottom", "kind": "symmetry"}, {"side": "top", "kind": "symmetry"},
                  {"side": "left", "kind": "absorbing"}, {"side": "right", "kind": "free"}],
        probes=[{"name": "surface", "x": [0.6, 0.02]}])
    res = run_scene(validate(sc), None, progress=False)
    pr = res.probes
    vx = pr.series("surface", "vx")
    sxx = pr.series("surface", "sxx")
    print(vx.max(), np.abs(sxx).max() / m.Z_1)
    assert vx.max() == pytest.approx(2.0, rel=0.01)
    assert np.abs(sxx).max() / (m.Z_1 * 1.0) < 0.01


def test_absorbing_boundary_reflects_little():
    m = Material.from_young(**ROCK)
    sc = strip_scene(length=0.6, scene={"t_end": 0.6 / m.c_d}, geometry={"h": 0.02})
    res = run_scene(validate(sc), None, progress=False)
    e = res["energies"]
    print(e["total"] / e["initial"])
    assert e["total"] / e["initial"] < 0.05
    # the energy left through the absorbing side, not by numerical dissipation
    assert -e["radiated"] / e["initial"] > 0.95


@pytest.mark.parametrize("kind", ["pressure", "velocity"])
def test_load_on_a_side_launches_the_1d_wave(kind):
    m = Material.from_young(**ROCK)
    p, V = 2.5e6, 0.5
    load = ({"kind": "pressure", "pressure": p} if kind == "pressure"
            else {"kind": "velocity", "value": [V, 0.0]})
    sc = strip_scene(
        length=0.4, scene={"t_end": 0.3 / m.c_d}, geometry={"h": 0.02},
        initial={"kind": "rest"},
        boundary=[{"side": "bottom", "kind": "symmetry"}, {"side": "top", "kind": "symmetry"},
                  {"side": "left", "time": {"kind": "ramp", "t_ramp": 0.05 / m.c_d}, **load},
                  {"side": "right", "kind": "absorbing"}],
        probes=[{"name": "mid", "x": [0.2, 0.02]}])
    res = run_scene(validate(sc), None, progress=False)
    pr = res.probes
    vx, sxx = pr.series("mid", "vx")[-1], pr.series("mid", "sxx")[-1]
    if kind == "pressure":  # pushed inward: compressive stress -p, velocity p/Z along +x
        assert sxx == pytest.approx(-p, rel=0.01)
        assert vx == pytest.approx(p / m.Z_1, rel=0.01)
    else:
        assert vx == pytest.approx(V, rel=0.01)
        assert sxx == pytest.approx(-m.Z_1 * V, rel=0.01)
    e = res["energies"]
    # all energy in the strip came in through the loaded side
    assert e["total"] == pytest.approx(e["work"] + e["radiated"] - e["dissipated"], rel=1e-6)
