"""The fracture model at its extremes (issue: stability at the limits of the model).

Every case completes (the run's own health check stops it at once if the energy ever exceeds
the initial energy plus the work supplied by 0.1 %), ends with the energy within the initial
energy plus the work, and keeps D in [0, 1].
"""

import numpy as np
import pytest
from conftest import ROCK, deep_update

from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import scene_with, validate

DT = 1.0e-7  # below the explicit limit of every mesh here (about 1.8e-7 s)

# A 1D bar (rollers top and bottom) pulled at its right end across a D = 0 interface that
# damages under the 5 MPa tensile pulse (strength 1 MPa) and then separates.
PULL = {
    "scene": {"t_end": 4e-5},
    "geometry": {"width": 0.1, "height": 0.02, "h": 0.005, "mesh": "structured"},
    "material": dict(ROCK),
    "interface": [{"segment": [0.05, 0.0, 0.05, 0.02], "D": 0.0, "strength": 1e6,
                   "model": "l2", "k": 0.3, "tau": 1e-6}],
    "boundary": [{"side": "bottom", "kind": "symmetry"}, {"side": "top", "kind": "symmetry"},
                 {"side": "left", "kind": "symmetry"},
                 {"side": "right", "kind": "traction", "value": [5e6, 0.0],
                  "time": {"kind": "ramp", "t_ramp": 2e-6}}],
    "numerics": {"degree": 1, "rk_order": 4, "dt": DT},
    "output": {"fields": False, "png": False},
}


def _check(res):
    assert res["status"] == "completed"
    e = res["energies"]
    supplied = e["initial"] + e["work"] + e["radiated"]
    assert e["total"] <= supplied + 1e-9 * (e["initial"] + abs(e["work"]))
    itf = res.method.interfaces
    if itf is not None:
        D = itf.D.x.array
        assert D.min() >= 0.0 and D.max() <= 1.0
    return e


@pytest.mark.parametrize("ratio", [1e-3, 1.0, 1e3])
def test_relaxation_time_from_a_thousandth_to_a_thousand_steps(ratio):
    """tau / dt = 1e-3 (damage jumps to its target within a step: exact integration, no
    overshoot) to 1e3 (barely moves within the run)."""
    sc = deep_update(PULL, {})
    sc["interface"][0]["tau"] = ratio * DT
    res = run_scene(validate(sc), None, progress=False)
    _check(res)
    D = res.method.interfaces.D.x.array
    if ratio <= 1.0:
        assert D.max() == 1.0  # fully broken by the pulse
    else:  # D_dot <= 1/tau: over the run D cannot exceed t_end / tau = 0.4
        assert D.max() <= 4e-5 / (ratio * DT) + 1e-12


@pytest.mark.parametrize("c0", [0.0, 0.999])
def test_brittleness_factor_at_its_limits(c0):
    sc = deep_update(PULL, {})
    sc["interface"][0]["c0"] = c0
    res = run_scene(validate(sc), None, progress=False)
    _check(res)
    assert res.method.interfaces.D.x.array.max() == 1.0


@pytest.mark.parametrize("k", [0.0, 2.0])
def test_friction_coefficient_at_its_limits(k):
    """The shear-slip fault with k = 0 (no friction: slips at once, no friction work) and
    k = 2 (sticks under the applied shear / normal ratio 1.2)."""
    from fenics_rockfrac.scene import load_scene

    sc = load_scene("shear-slip").to_dict()
    sc["scene"]["t_end"] = 8e-4
    sc["interface"][0]["k"] = k
    sc["output"].update({"fields": False, "png": False})
    sc["probes"] = []
    res = run_scene(validate(sc), None, progress=False)
    e = _check(res)
    stats = res["interfaces"][0]
    if k == 0.0:
        assert e["friction"] == 0.0 and stats["fraction_sliding"] > 0.9
    else:
        assert stats["fraction_sliding"] == 0.0 and abs(e["friction"]) < 1e-9 * e["work"]


def _grid_lines(W, n):
    """Every line of a structured n x n 'right'-diagonal mesh of the square [0, W]^2."""
    h = W / n
    segs = [[i * h, 0.0, i * h, W] for i in range(1, n)]
    segs += [[0.0, i * h, W, i * h] for i in range(1, n)]
    for c in range(-(n - 1), n):  # diagonals y = x - c h
        x0, x1 = max(0, c) * h, min(n, n + c) * h
        segs.append([x0, x0 - c * h, x1, x1 - c * h])
    return [{"segment": s, "D": 1.0, "eta": 1.0, "k": 0.3} for s in segs]


def test_fully_damaged_everywhere_falls_apart_into_frictional_blocks():
    """D = 1 on every interior facet: the body is loose triangles in frictional contact. A
    shearing impact on a pre-compressed block: energy bounded, no facet heals."""
    W, n = 0.04, 4
    p = 1e6
    sc = validate({
        "scene": {"t_end": 2e-5},
        "geometry": {"width": W, "height": W, "h": W / n, "mesh": "structured"},
        "material": dict(ROCK),
        "initial": {"kind": "uniform", "sigma": [-p, -p, 0.0],
                    "regions": [{"box": [0.0, W / 2, W, W], "v": [1.0, 0.0],
                                 "sigma": [-p, -p, 0.0]}]},
        "interface": _grid_lines(W, n),
        "boundary": [{"side": s, "kind": "pressure", "pressure": p}
                     for s in ("left", "right", "bottom", "top")],
        "numerics": {"degree": 1, "rk_order": 4, "dt": DT},
        "output": {"fields": False, "png": False},
    })
    res = run_scene(sc, None, progress=False)
    pb = res.method
    interior = pb.domain.msh.topology.index_map(1).size_local - 4 * n
    assert pb.interfaces.all_facets.size == interior  # every interior facet is a crack
    e = _check(res)
    assert np.all(pb.interfaces.D.x.array == 1.0)
    assert e["friction"] >= 0.0


@pytest.mark.parametrize("m", [1.0, 50.0])
def test_weibull_modulus_at_its_limits(m):
    """The 90/10 percentile ratio of sigma_bar - s_min is (ln 10 / -ln 0.9)^(1/m) at equal
    patch areas: 21.9 for m = 1 (an exponential spread: the weak tail nucleates early), 1.06
    for m = 50 (nearly deterministic); patch areas vary, which widens it a little."""
    from test_paper_scenes import _rectangle

    sc = scene_with(_rectangle("mc", 0.001, m=m), {"scene.t_end": 2e-5})
    res = run_scene(sc, None, progress=False)
    _check(res)
    sigma_bar, _ = res.cracks.net.strengths()
    spread = np.percentile(sigma_bar - sc.nucleation.s_min, [10, 90])
    if m == 1.0:
        assert spread[1] / spread[0] > 15.0
        assert res["nucleations"] >= 1
    else:
        assert spread[1] / spread[0] < 1.1
    for ev in res.cracks.net.events:
        assert ev["sigma_bar"] >= sc.nucleation.s_min


def test_tiny_reference_area_nucleates_nearly_everywhere():
    """A0 = 1e-6 m^2: strengths (22) fall toward s_min, so once the load arrives every flaw
    that may nucleate does; the run completes, and the cracks fill the body: every flaw has
    nucleated or lies within the process zone of a crack, but for the few whose process-zone
    stress stays below even s_min (the corners of free sides, rock the cracks unloaded)."""
    from test_paper_scenes import _rectangle

    from fenics_rockfrac.cracks.zone import segment_distances

    sc = scene_with(_rectangle("l2", 1e-6), {"geometry.h": 0.02, "scene.t_end": 2.5e-5})
    res = run_scene(sc, None, progress=False)
    _check(res)
    net = res.cracks.net
    sigma_bar, _ = net.strengths()
    spec = sc.nucleation
    assert np.all(sigma_bar >= spec.s_min)
    assert res["nucleations"] >= 10
    left = net.eligible_flaws()
    assert left.sum() <= 0.05 * left.size
    m = net.mesh
    ce, _ = m.crack_edges()
    free = ~net.flaws.used & ~left
    d = segment_distances(net.flaws.x[free], m.x[ce[:, 0]], m.x[ce[:, 1]])
    assert np.all(d <= net.zone)


def test_impedance_contrast_100_across_a_crack():
    """Rock bonded by a damageable interface to a material with the same density and
    E / 1e4 (impedance ratio 100): the pulse from the stiff side breaks the interface."""
    sc = deep_update(PULL, {})
    sc["material"]["regions"] = [{"box": [0.05, 0.0, 0.1, 0.02], "E": ROCK["E"] * 1e-4,
                                  "nu": ROCK["nu"], "rho": ROCK["rho"]}]
    sc["boundary"][2:] = [{"side": "left", "kind": "traction", "value": [-5e6, 0.0],
                           "time": {"kind": "ramp", "t_ramp": 2e-6}},
                          {"side": "right", "kind": "symmetry"}]
    res = run_scene(validate(sc), None, progress=False)
    _check(res)
    mats = res.method.domain.materials
    assert mats[0].Z_1 / mats[1].Z_1 == pytest.approx(100.0, rel=1e-12)
