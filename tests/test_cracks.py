"""Nucleation in a run: cracks on the critical planes, edges aligned by mesh modification."""

import math

import numpy as np
import pytest

from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import SceneError, validate

P = 2.5e6


def _scene(model, t_end=1e-6, **nuc):
    return validate({
        "scene": {"t_end": t_end},  # 1e-6: four steps, one nucleation check (step 2)
        "geometry": {"width": 0.08, "height": 0.16, "h": 0.02},
        "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
        # the compressed rectangle of the paper, started in its uniform loaded state
        "initial": {"kind": "uniform", "sigma": [0.0, -P, 0.0]},
        "boundary": [{"side": "top", "kind": "pressure", "pressure": P},
                     {"side": "bottom", "kind": "pressure", "pressure": P}],
        "nucleation": {"enabled": True, "every": 2, "m": 4, "s0": 1e5, "s_min": 1e3,
                       "A0": 1.0, "model": model, "k": 0.3, "max_per_check": 3, **nuc},
        "numerics": {"degree": 1},
        "output": {"fields": False, "png": False},
    })


def _segment_angles(pb):
    out = []
    for itf in pb.scene["interface"]:
        pts = np.array(itf["polyline"])
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            d = b - a
            out.append(abs(90.0 - math.degrees(math.atan2(d[1], d[0])) % 180.0))
    return np.array(out)


@pytest.mark.parametrize("model, want", [("l2", 45.0), ("mc", 36.65)])
def test_cracks_follow_the_predicted_angle(model, want):
    res = run_scene(_scene(model), None, progress=False)
    assert res["nucleations"] >= 3
    ang = _segment_angles(res["_problem"])
    assert abs(np.median(ang) - want) < 2.0
    # the first check sees the uniform state: both edges at its nucleation vertices lie
    # exactly on the closed-form plane
    pb = res["_problem"]
    x = pb.msh.geometry.x
    inp = list(np.asarray(pb.msh.geometry.input_global_indices))
    events = res["_nucleation"].events
    t_first = min(e["t"] for e in events)
    for e in (e for e in events if e["t"] == t_first):
        node_id = inp.index(e["vertex"])
        pts = np.array(e["interface"]["polyline"])
        k = int(np.argmin(np.linalg.norm(pts - x[node_id, :2], axis=1)))
        for a, b in ((pts[k - 1], pts[k]), (pts[k], pts[k + 1])):
            d = b - a
            got = abs(90.0 - math.degrees(math.atan2(d[1], d[0])) % 180.0)
            assert got == pytest.approx(want, abs=0.01)
    e = res["energies"]
    assert e["total"] <= e["initial"] + e["work"] + 1e-9 * e["initial"]
    assert res["crack_segments"] == 2 * res["nucleations"] + res["crack_growths"]
    assert all(0.0 <= s["mean_D"] <= 1.0 for s in res["interfaces"])


def test_strong_rock_does_not_nucleate():
    res = run_scene(_scene("mc", s_min=1e9), None, progress=False)
    assert res["nucleations"] == 0


def test_same_seed_same_cracks_and_another_seed_differs():
    a = run_scene(_scene("mc", seed=1), None, progress=False)
    b = run_scene(_scene("mc", seed=1), None, progress=False)
    c = run_scene(_scene("mc", seed=2), None, progress=False)
    pa = [i["polyline"] for i in a["_problem"].scene["interface"]]
    assert pa == [i["polyline"] for i in b["_problem"].scene["interface"]]
    assert pa != [i["polyline"] for i in c["_problem"].scene["interface"]]


def test_nucleation_refuses_parallel_runs_clearly():
    from conftest import rockfrac

    r = rockfrac("run", "plane-wave", "--set", "nucleation.enabled=true", "--set",
                 "scene.t_end=1e-6", "--no-progress", nproc=2)
    assert r.returncode == 2
    assert "nucleation.enabled: crack nucleation runs in serial only" in r.stderr
    _ = SceneError


def test_cracks_grow_from_their_tips_along_the_critical_plane():
    sc = _scene("mc", t_end=1.6e-5, max_per_check=1)
    res = run_scene(sc, None, progress=False)
    assert res["crack_growths"] >= 1
    # no tip runs faster than the Rayleigh speed: each tip's grown length by time t stays
    # below c_R (t - t_nucleation) plus one edge (the test is made before each extension)
    nuc = res["_nucleation"]
    c_R = res["_problem"].materials[0].c_R
    grown: dict = {}
    for t, c, end, length in nuc.growth_log:
        grown[(c, end)] = grown.get((c, end), 0.0) + length
        assert grown[(c, end)] <= c_R * (t - nuc.events[c]["t"]) * (1 + 1e-9)
    ang = _segment_angles(res["_problem"])
    # grown segments follow the local critical plane: near 36.65 deg while the state is nearly
    # the uniform one
    assert abs(np.median(ang) - 36.65) < 2.0
    assert res["crack_segments"] == 2 * res["nucleations"] + res["crack_growths"]
    pts = [np.array(i["polyline"]) for i in res["_problem"].scene["interface"]]
    assert all(len(p) >= 3 for p in pts)
