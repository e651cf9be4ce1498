"""Nucleation in a run: cracks on the critical planes, edges aligned by mesh modification."""

import math

import numpy as np
import pytest

from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate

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
    for itf in pb.scene.interface:
        pts = np.array(itf.polyline)
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            d = b - a
            out.append(abs(90.0 - math.degrees(math.atan2(d[1], d[0])) % 180.0))
    return np.array(out)


@pytest.mark.parametrize("model, want", [("l2", 45.0), ("mc", 36.65)])
def test_cracks_follow_the_predicted_angle(model, want):
    res = run_scene(_scene(model), None, progress=False)
    assert res["nucleations"] >= 3
    ang = _segment_angles(res.method)
    assert abs(np.median(ang) - want) < 2.0
    # the first check sees the uniform state: both edges at its nucleation vertices lie
    # exactly on the closed-form plane
    pb = res.method
    x = pb.domain.msh.geometry.x
    inp = list(np.asarray(pb.domain.msh.geometry.input_global_indices))
    events = res.cracks.nuc.events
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
    pa = [i.polyline for i in a.method.scene.interface]
    assert pa == [i.polyline for i in b.method.scene.interface]
    assert pa != [i.polyline for i in c.method.scene.interface]


def test_same_seed_same_crack_network_serial_and_on_two_ranks(tmp_path):
    """Rank 0 runs the serial test and modification on a serial copy of the mesh and every
    rank applies it: the crack network and its statistics equal the serial run's."""
    import csv
    import json

    from conftest import rockfrac

    args = ["--set", "nucleation.A0=0.001", "--set", "geometry.h=0.01", "--set",
            "scene.t_end=4e-5", "--set", "output.png=false", "--set", "output.fields=false",
            "--no-progress"]
    out = {}
    for n in (1, 2):
        out[n] = tmp_path / f"n{n}"
        r = rockfrac("run", "compression-rectangle", "--out", str(out[n]), *args, nproc=n)
        assert r.returncode == 0, r.stderr
    a, b = (json.loads((out[n] / "summary.json").read_text()) for n in (1, 2))
    assert a["nucleations"] >= 10
    for key in ("nucleations", "crack_growths", "coalescences", "crack_segments", "steps"):
        assert a[key] == b[key], key
    for key in ("crack_length", "fully_damaged_fraction", "sliding_fraction"):
        assert b[key] == pytest.approx(a[key], rel=1e-10, abs=1e-12), key
    rows = [list(csv.reader((out[n] / "cracks.csv").open()))[1:] for n in (1, 2)]
    assert len(rows[0]) == len(rows[1])
    for r1, r2 in zip(*rows, strict=True):
        assert np.allclose(np.array(r1, float), np.array(r2, float), rtol=1e-9, atol=1e-12)
    assert b["energies"]["total"] == pytest.approx(a["energies"]["total"], rel=1e-10)


def test_cracks_grow_from_their_tips_along_the_critical_plane():
    sc = _scene("mc", t_end=1.6e-5, max_per_check=1)
    res = run_scene(sc, None, progress=False)
    assert res["crack_growths"] >= 1
    # no tip runs faster than the Rayleigh speed: each tip's grown length by time t stays
    # below c_R (t - t_nucleation) plus one edge (the test is made before each extension)
    nuc = res.cracks.nuc
    c_R = res.method.domain.materials[0].c_R
    grown: dict = {}
    for t, c, end, length in nuc.growth_log:
        grown[(c, end)] = grown.get((c, end), 0.0) + length
        assert grown[(c, end)] <= c_R * (t - nuc.events[c]["t"]) * (1 + 1e-9)
    ang = _segment_angles(res.method)
    # grown segments follow the local critical plane: near 36.65 deg while the state is nearly
    # the uniform one
    assert abs(np.median(ang) - 36.65) < 2.0
    assert res["crack_segments"] == 2 * res["nucleations"] + res["crack_growths"]
    pts = [np.array(i.polyline) for i in res.method.scene.interface]
    assert all(len(p) >= 3 for p in pts)


def test_an_error_in_rank_0s_serial_check_is_raised_on_every_rank():
    """Under MPI the check runs on rank 0 only; its error reaches every rank (no hang)."""
    import subprocess

    from conftest import BIN, ROOT

    r = subprocess.run([str(BIN / "mpiexec"), "-n", "2", str(BIN / "python"),
                        str(ROOT / "tests" / "_mpi_nucleation_error.py")],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    for rank in (0, 1):
        assert f"rank {rank} raised: injected failure in the serial check" in r.stdout
