"""The paper's two scenes (MODEL.md §8) at reduced size, and the pieces they are made of."""

import math

import numpy as np
import pytest

from fenics_rockfrac.cracks.stats import segment_angles
from fenics_rockfrac.domain import outer_radius
from fenics_rockfrac.material import Material
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import SceneError, load_scene, validate


def _rectangle(model, A0, **nuc):
    sc = load_scene("compression-rectangle").to_dict()
    sc["geometry"]["h"] = 0.01  # 322 cells instead of 1206
    sc["scene"]["t_end"] = 4e-5  # well past the meeting of the two fronts (14.3 us)
    sc["nucleation"].update({"model": model, "A0": A0, **nuc})
    sc["output"].update({"png": False, "fields": False})
    return validate(sc)


@pytest.mark.parametrize("model, want", [("l2", 45.0), ("mc", 36.65)])
def test_rectangle_crack_angles_follow_the_criterion(model, want):
    """Paper Fig. 7: the median absolute crack angle from the vertical (loading) axis is the
    closed-form fracture angle, 45 deg (l2) and pi/4 - atan(k)/2 = 36.65 deg (MC, k = 0.3)."""
    res = run_scene(_rectangle(model, 0.001), None, progress=False)
    assert res["nucleations"] >= 10
    assert res["predicted_angle_deg"] == pytest.approx(want, abs=0.005)
    assert abs(res["crack_angle_deg"]["median_abs"] - want) < 5.0
    # mesh quality: held at the floor, or the checks that could not are counted; the
    # balance closes with the transfer losses counted
    if res["min_angle_deg"] < res["min_angle_floor_deg"]:
        assert res["limits_hit"]["quality"] >= 1
    e = res["energies"]
    assert e["remesh"] <= 0.0
    assert abs(e["balance_residual"]) < 1e-3 * e["work"]
    assert 0.0 <= res["fully_damaged_fraction"] <= 1.0
    assert 0.0 <= res["sliding_fraction"] <= 1.0
    tab = res.crack_table
    assert np.all((tab["D"] >= 0) & (tab["D"] <= 1))
    # every nucleation inserts a chain on each side that is not blocked, every growth step one
    # more (refinement and coalescences only split crack edges)
    blocked = res["limits_hit"].get("blocked", 0)
    assert res["crack_segments"] >= 2 * res["nucleations"] + res["crack_growths"] - blocked
    assert res["crack_length"] == pytest.approx(float(tab["length"].sum()), rel=1e-12)


def test_rectangle_size_effect_more_nucleations_as_A0_falls():
    """Lower A0 -> lower Weibull strengths (22) -> more nucleations (paper §5.2)."""
    strong = run_scene(_rectangle("mc", 1.0), None, progress=False)
    weak = run_scene(_rectangle("mc", 0.001), None, progress=False)
    assert weak["nucleations"] > strong["nucleations"]
    assert weak["nucleations"] >= 10


@pytest.mark.parametrize("model, factor", [("mc", 0.8064), ("l2", 0.6)])
def test_nucleation_threshold_is_the_compressive_strength(model, factor):
    """A uniform uniaxial compression p nucleates iff p >= p_bar: 0.8064 sigma_bar (MC) or
    0.6 sigma_bar (l2) at k = 0.3, sigma_bar the sampled strength (here s0 -> 0: all equal
    s_min) - the Weibull draw is the tensile strength of (19) for both models."""
    sbar = 2.0e6
    counts = []
    for f in (0.98, 1.02):
        p = f * factor * sbar
        sc = validate({
            "scene": {"t_end": 4e-7},
            "geometry": {"width": 0.08, "height": 0.16, "h": 0.02},
            "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
            "initial": {"kind": "uniform", "sigma": [0.0, -p, 0.0]},
            "boundary": [{"side": "top", "kind": "pressure", "pressure": p},
                         {"side": "bottom", "kind": "pressure", "pressure": p}],
            "nucleation": {"enabled": True, "every": 1, "m": 4, "s0": 1e-3, "s_min": sbar,
                           "A0": 1.0, "model": model, "k": 0.3},
            "numerics": {"degree": 1},
            "output": {"fields": False, "png": False},
        })
        counts.append(run_scene(sc, None, progress=False)["nucleations"])
    assert counts[0] == 0 and counts[1] > 0


@pytest.mark.parametrize("method", ["dg-rk", "asdg"])
def test_wellbore_in_situ_equilibrium_is_kept(method):
    """Uniform in-situ compression, wall pressure = the in-situ stress, outer boundary
    absorbing against it: the state is exactly at rest (the far-field flux and the wall load
    reproduce it), so no wave and no nucleation; in DG-RK's steps and in aSDG's tents."""
    sc = load_scene("wellbore-blast", [f"numerics.method={method}"]).to_dict()
    sc["geometry"].update({"h": 0.05, "h_bore": 0.03})
    sc["scene"]["t_end"] = 5e-6
    sc["boundary"][0]["time"] = {"kind": "constant"}
    sc["boundary"][0]["pressure"] = 2.425e6
    sc["output"].update({"png": False, "fields": False})
    sc["probes"] = []
    res = run_scene(validate(sc), None, progress=False)
    e = res["energies"]
    assert e["kinetic"] < 1e-20 * e["initial"]
    assert e["total"] == pytest.approx(e["initial"], rel=1e-12)
    assert res["nucleations"] == 0
    pb = res.method
    R = outer_radius(pb.scene)
    assert R == pytest.approx(0.15 + pb.domain.c_max * 5e-6 + 2 * 0.05, rel=1e-12)
    r = np.hypot(*pb.domain.msh.geometry.x[:, :2].T)
    assert r.min() == pytest.approx(0.15, rel=1e-9) and r.max() == pytest.approx(R, rel=1e-9)


def test_wellbore_sides_are_checked():
    sc = load_scene("wellbore-blast").to_dict()
    sc["boundary"][0]["side"] = "left"
    with pytest.raises(SceneError, match=r"boundary\[0\].side = 'left': a wellbore has sides"):
        validate(sc)


def test_rayleigh_speed_closed_form():
    """nu = 0.25 (lam = mu, plane strain): c_R = c_s sqrt(2 - 2/sqrt(3)) = 0.919402 c_s."""
    m = Material.from_young(1.0, 0.25, 1.0)
    assert m.c_R / m.c_s == pytest.approx(math.sqrt(2 - 2 / math.sqrt(3)), rel=1e-12)


def test_segment_angles_against_references():
    x0 = np.array([0.0, 0.0, 1.0, 0.0])
    y0 = np.array([0.0, 0.0, 0.0, 1.0])
    x1 = np.array([0.0, 1.0, 2.0, 1.0])
    y1 = np.array([1.0, 1.0, 0.0, 2.0])
    v = segment_angles(x0, y0, x1, y1, "vertical")
    assert v == pytest.approx([0.0, -45.0, -90.0, -45.0])
    r = segment_angles(x0, y0, x1, y1, "radial", (0.0, 0.0))
    # radial direction at the midpoints: (0, .5) along +y; (.5, .5) at 45; (1.5, 0); (.5, 1.5)
    assert r[0] == pytest.approx(0.0) and r[1] == pytest.approx(0.0)
    assert r[2] == pytest.approx(0.0)
    assert r[3] == pytest.approx(45.0 - math.degrees(math.atan2(1.5, 0.5)))


def test_a_crack_ending_on_the_polygonal_bore_wall_is_an_interface_of_the_ring():
    """The mesh's bore is a polygon of chords about h_bore long; a crack ends on a boundary
    vertex of a chord, up to its sagitta inside the circle: accepted as in the ring. A
    segment through the bore itself is still refused."""
    sc = load_scene("wellbore-blast").to_dict()
    r_b, hb = sc["geometry"]["radius"], sc["geometry"]["h_bore"]
    a = 2 * math.asin(hb / (2 * r_b))  # a chord of length h_bore
    mid = r_b * math.cos(a / 2)  # its midpoint, the sagitta inside the circle
    sc["interface"] = [{"polyline": [[mid, 0.0], [r_b + 0.05, 0.0]]}]
    validate(sc)
    sc["interface"] = [{"polyline": [[0.9 * r_b, 0.0], [r_b + 0.05, 0.0]]}]
    with pytest.raises(SceneError, match="passes through the bore"):
        validate(sc)
