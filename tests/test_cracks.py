"""Nucleation and growth in a run, with the mesh refined and its topology changed around the
cracks: straight cracks on the predicted planes at any mesh orientation, limits reported,
the same network on one and two ranks."""

import math

import numpy as np
import pytest

from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate

P = 2.5e6
ANGLE = {"l2": 45.0, "mc": 36.65}


def _scene(model, t_end=1e-6, mesh="unstructured", diagonal="right", **nuc):
    """The paper's compressed rectangle, started in its uniform loaded state (it stays
    uniform away from the cracks), with weak rock: cracks nucleate at the first check."""
    return validate({
        "scene": {"t_end": t_end},
        "geometry": {"width": 0.08, "height": 0.16, "h": 0.02, "mesh": mesh,
                     "diagonal": diagonal},
        "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
        "initial": {"kind": "uniform", "sigma": [0.0, -P, 0.0]},
        "boundary": [{"side": "top", "kind": "pressure", "pressure": P},
                     {"side": "bottom", "kind": "pressure", "pressure": P}],
        # a process zone the tip cells resolve (two of them across its radius)
        "nucleation": {"enabled": True, "m": 4, "s0": 1e5, "s_min": 1e3, "A0": 1.0,
                       "model": model, "k": 0.3, "zone": 0.02, **nuc},
        "adapt": {"h_tip": 0.01, "tip_radius": 0.02},
        "numerics": {"degree": 1},
        "output": {"fields": False, "png": False},
    })


MESHES = [("l2", "unstructured", "right"), ("l2", "structured", "right"),
          ("l2", "structured", "left"), ("l2", "structured", "crossed"),
          ("mc", "unstructured", "right"), ("mc", "structured", "crossed")]


@pytest.mark.parametrize("model, mesh, diagonal", MESHES, ids=["-".join(m) for m in MESHES])
def test_cracks_grown_over_several_checks_are_straight_on_the_predicted_plane(model, mesh,
                                                                              diagonal):
    """Uniform compression: the cracks of the first check, grown through several checks, are
    each one straight line at 45 deg (l2) / 36.65 deg (MC) from the load within 1 deg end to
    end, on unstructured and structured meshes of either diagonal; every segment inserted in
    the run lies on the plane the criterion gave (to round-off; joins to a vertex within
    2 deg)."""
    res = run_scene(_scene(model, t_end=7e-6, mesh=mesh, diagonal=diagonal, max_per_check=1,
                           branch_margin=1e6), None, progress=False)
    want = ANGLE[model]
    assert res["predicted_angle_deg"] == pytest.approx(want, abs=0.005)
    for seg in res.cracks.segment_log:
        assert seg["deviation_deg"] < (2.0 if seg["stop"] in ("coalescence", "boundary")
                                       else 1e-6)
    first = [k for k, e in enumerate(res.cracks.events) if e["t"] == res.cracks.events[0]["t"]]
    n_scene = len(res.method.scene.interface) - len(res.cracks.net.cracks)
    for k in first:
        pts = np.asarray(res.method.scene.interface[n_scene + k].polyline)
        assert len(pts) >= 5  # nucleated, then grown at both ends over several checks
        line = np.linalg.svd(pts - pts.mean(axis=0))[2][0]
        assert math.degrees(math.acos(abs(line[1]))) == pytest.approx(want, abs=1.0)
    e = res["energies"]
    assert e["remesh"] <= 0.0
    assert e["total"] <= e["initial"] + e["work"] + 1e-9 * e["initial"]
    assert all(0.0 <= s["mean_D"] <= 1.0 for s in res["interfaces"])
    assert res["limits_hit"].get("max_per_check", 0) >= 1  # the cap bound, and is reported


def test_strong_rock_does_not_nucleate():
    res = run_scene(_scene("mc", t_end=2e-6, s_min=1e9), None, progress=False)
    assert res["nucleations"] == 0 and res["crack_segments"] == 0


def test_same_seed_same_cracks_and_another_seed_differs():
    a = run_scene(_scene("mc", t_end=2e-6, seed=1, max_per_check=3), None, progress=False)
    b = run_scene(_scene("mc", t_end=2e-6, seed=1, max_per_check=3), None, progress=False)
    c = run_scene(_scene("mc", t_end=2e-6, seed=2, max_per_check=3), None, progress=False)
    pa = [i.polyline for i in a.method.scene.interface]
    assert pa == [i.polyline for i in b.method.scene.interface]
    assert pa != [i.polyline for i in c.method.scene.interface]


def test_tips_run_no_faster_than_the_speed_limit_and_branch_past_the_margin():
    """Each crack's length stays within what its tips could run at the speed limit since it
    nucleated, plus per side the initial length and twice the end tolerance of a segment (a
    segment may end at an edge crossing that much past what the speed allows; the tip's clock
    takes it from its next step); with branch_margin 0 a tip branches at every growth step."""
    from fenics_rockfrac.cracks.network import END_SNAP, MIN_EDGE

    sc = _scene("mc", t_end=6e-6, max_per_check=1, branch_margin=0.0)
    res = run_scene(sc, None, progress=False)
    net = res.cracks.net
    assert res["crack_growths"] >= 2 and res["branchings"] >= 1
    c_R = res.method.domain.materials[0].c_R
    t = res["t"]
    m = net.mesh
    edges = m.x[m.cells[: m.nc]] - m.x[np.roll(m.cells[: m.nc], 1, axis=1)]
    tol = max(END_SNAP * float(np.linalg.norm(edges, axis=2).max()), MIN_EDGE * net.h_tip)
    for crack, itf in zip(net.cracks, res.method.scene.interface, strict=True):
        pts = np.asarray(itf.polyline)
        length = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
        sides = 1 if crack.parent is not None else 2
        assert length <= sides * (net.length + c_R * (t - crack.t) + 2 * tol)
    assert res["limits_hit"]["speed"] >= res["crack_growths"]


def test_same_seed_same_crack_network_serial_and_on_two_ranks(tmp_path):
    """Rank 0 runs the test and the mesh changes on its serial mesh and every rank builds the
    new distributed mesh from it: the network and its statistics equal the serial run's."""
    import csv
    import json

    from conftest import rockfrac

    args = ["--set", "nucleation.A0=0.001", "--set", "geometry.h=0.01", "--set",
            "scene.t_end=3e-5", "--set", "output.png=false", "--set", "output.fields=false",
            "--no-progress"]
    out = {}
    for n in (1, 2):
        out[n] = tmp_path / f"n{n}"
        r = rockfrac("run", "compression-rectangle", "--out", str(out[n]), *args, nproc=n)
        assert r.returncode == 0, r.stderr
    a, b = (json.loads((out[n] / "summary.json").read_text()) for n in (1, 2))
    assert a["nucleations"] >= 5 and a["cells"] > 322  # refined around the tips
    for key in ("nucleations", "crack_growths", "coalescences", "branchings", "crack_segments",
                "steps", "cells"):
        assert a[key] == b[key], key
    for key in ("crack_length", "fully_damaged_fraction", "sliding_fraction"):
        assert b[key] == pytest.approx(a[key], rel=1e-10, abs=1e-12), key
    rows = [list(csv.reader((out[n] / "cracks.csv").open()))[1:] for n in (1, 2)]
    assert len(rows[0]) == len(rows[1])
    for r1, r2 in zip(*rows, strict=True):
        assert np.allclose(np.array(r1, float), np.array(r2, float), rtol=1e-9, atol=1e-12)
    assert b["energies"]["total"] == pytest.approx(a["energies"]["total"], rel=1e-10)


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


def test_the_command_line_prints_the_limits_that_bound(tmp_path):
    """A binding cap is printed at the end of the run (and stored in summary.json)."""
    import json

    from conftest import rockfrac

    from fenics_rockfrac.scene import scene_to_toml

    f = tmp_path / "weak.toml"
    f.write_text(scene_to_toml(_scene("mc", t_end=2e-6, max_per_check=1)))
    out = tmp_path / "o"
    r = rockfrac("run", str(f), "--out", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    hit = json.loads((out / "summary.json").read_text())["limits_hit"]
    assert hit["max_per_check"] >= 1
    assert f"max_per_check {hit['max_per_check']}" in r.stdout.splitlines()[-2]


def test_damage_profile_against_the_radius_of_a_synthetic_network():
    """Radial segments from r = 0.15 to 0.45 m in 0.05 m pieces: D = 1 inside r = 0.3 m, 0.2
    beyond. Two bins over the midpoints: the inner all fully damaged (mean D 1), the outer
    mean D 0.2; the fully damaged zone ends at the inner bin's outer edge, the cracked zone at
    the farthest end, 0.45 m."""
    from fenics_rockfrac.cracks.stats import damage_profile

    r0 = np.arange(0.15, 0.45 - 1e-9, 0.05)
    r1 = r0 + 0.05
    ang = np.linspace(0, 2 * np.pi, r0.size, endpoint=False)  # any direction: radial is radial
    D = np.where(r1 <= 0.3 + 1e-12, 1.0, 0.2)
    table = {"x0": r0 * np.cos(ang), "y0": r0 * np.sin(ang), "x1": r1 * np.cos(ang),
             "y1": r1 * np.sin(ang), "length": r1 - r0, "D": D}
    prof = damage_profile(table, (0.0, 0.0), bins=2)
    assert prof["mean_D"] == pytest.approx([1.0, 0.2], abs=1e-12)
    assert prof["fully_damaged"] == pytest.approx([1.0, 0.0], abs=1e-12)
    assert prof["length"] == pytest.approx([0.15, 0.15], abs=1e-12)
    assert prof["fully_damaged_radius"] == pytest.approx(0.3, abs=1e-9)
    assert prof["cracked_radius"] == pytest.approx(0.45, abs=1e-12)
    # the fringe: the three 0.05 m pieces beyond r = 0.3 m, D = 0.2 on all of them
    fr = prof["fringe"]
    assert fr["inner_radius"] == pytest.approx(0.3, abs=1e-9)
    assert fr["width"] == pytest.approx(0.15, abs=1e-9)
    assert fr["length_fraction"] == pytest.approx(0.5, abs=1e-12)
    assert fr["mean_D"] == pytest.approx(0.2, abs=1e-12)


def _random_network(seed: int, slivers: bool, n: int = 30, h: float = 0.05, memo=None,
                    coarse: bool = False, coarse_memo=None):
    """n segments at random angles and lengths, from random free vertices or from earlier
    tips, on a unit square of cells h = h_tip, inserted with the network's options (its
    joins and, with ``slivers``, its acute rules), each followed by the repair and (with
    ``slivers``) the sliver removal of the network's _adapt (with ``coarse``, the coarsening
    toward h before it). Returns the mesh and the smallest inscribed diameter over h_tip
    after each step."""
    from test_remesh import assert_valid, gmsh_square

    from fenics_rockfrac.cracks.network import insert_options
    from fenics_rockfrac.remesh import coarsen, insert_segment, remove_slivers, repair

    rng = np.random.default_rng(seed)
    m, h_tip = gmsh_square(h), h
    tips: list[int] = []
    smallest = []
    for k in range(n):
        if tips and rng.uniform() < 0.5:  # a crack grows on from one of its tips
            index = {int(v): i for i, v in enumerate(m.vid)}
            v = index[tips.pop(int(rng.integers(len(tips))))]
        else:
            v = int(np.argmin(np.linalg.norm(m.x - rng.uniform(0.1, 0.9, 2), axis=1)))
            if not m.is_free_vertex(v):
                continue
        res = insert_segment(m, v, rng.uniform(0, 2 * math.pi), rng.uniform(0.05, 0.3), k + 1,
                             **insert_options(h_tip, sliver_rules=slivers))
        if len(res.vertices) > 1 and res.stop == "length":
            tips.append(int(m.vid[res.vertices[-1]]))
        repair(m, 20.0, region=np.array(res.vertices))
        if coarse:
            coarsen(m, lambda T: np.full(len(T), h), 20.0, memo=coarse_memo)
        if slivers:
            before = m.copy()
            remove_slivers(m, h_tip, min_angle_floor=20.0, keep=tips, memo=memo)
            assert_valid(before, m)  # every crack (and the square) the same point set
        smallest.append(float(m.inscribed_diameters().min()) / h_tip)
    m.check()
    return m, smallest


def test_the_edit_memos_skip_failed_tries_and_change_no_edit():
    """The memos' skipped tries are tries that would fail again: each dense network built
    with them (sliver removal; on two of the four also coarsening) is the network built
    without them, vertex for vertex, cell for cell, tag for tag, and both skipped tries (the
    slivers no edit can fix, the vertices no collapse may remove, met again at every step)."""
    from fenics_rockfrac.remesh import EditMemo

    skipped = {"cell": 0, "vertex": 0}
    for seed in range(4):
        memo, coarse_memo = EditMemo("cell"), EditMemo("vertex")
        coarse = seed % 2 == 1  # with the coarsening (and its memo of vertices) too
        a, da = _random_network(seed, True, memo=memo, coarse=coarse, coarse_memo=coarse_memo)
        b, db = _random_network(seed, True, coarse=coarse)
        skipped["cell"] += memo.skipped
        skipped["vertex"] += coarse_memo.skipped
        assert da == db
        for name in ("x", "cells", "vid", "cid", "edge_kind", "edge_label", "locked"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    print(skipped)
    assert min(skipped.values()) > 0


def test_a_crack_run_with_the_edit_memos_is_bitwise_the_run_without(monkeypatch):
    """The compressed rectangle (l2, h = 10 mm, to 40 us, the crack network's sliver and
    coarsening memos skipping tries): state, energies, cracks and point fields the same bits
    as with every try made (remesh.quality.MEMO_ENABLED = False)."""
    import fenics_rockfrac.remesh.quality as q
    from fenics_rockfrac.run import run_scene
    from fenics_rockfrac.scene import load_scene

    sets = ["scene.t_end=4e-5", "geometry.h=0.01", "nucleation.model=l2", "nucleation.A0=0.01",
            "output.png=false", "output.fields=false"]
    runs = {}
    for on in (True, False):
        monkeypatch.setattr(q, "MEMO_ENABLED", on)
        runs[on] = run_scene(load_scene("compression-rectangle", sets), None, progress=False)
    a, b = runs[True], runs[False]
    net = a.cracks.net
    assert net._sliver_memo.skipped + net._coarsen_memo.skipped > 0
    assert a["crack_timings"]["rebuilds"] >= 10
    assert np.array_equal(a.method.y, b.method.y)
    assert a["energies"] == b["energies"]
    assert a["nucleations"] == b["nucleations"] and a["crack_length"] == b["crack_length"]
    for name in ("D", "eta", "gap", "slip"):
        assert np.array_equal(getattr(a.method.interfaces, name).x.array,
                              getattr(b.method.interfaces, name).x.array), name


def test_dense_random_crack_networks_leave_no_cell_below_a_twentieth_of_h_tip():
    """Four dense networks (30 random segments, many crossing at small angles or passing
    close to crack vertices): with the acute joins and the sliver removal the smallest
    inscribed diameter stays >= SLIVER_LIMIT h_tip after every step, the mesh valid and every
    crack's geometry kept by each removal; without them the same draws leave cells below it
    (so the bound is not the mesh's anyway)."""
    from fenics_rockfrac.cracks.network import SLIVER_LIMIT

    with_, without = [], []
    for seed in range(4):
        m, d = _random_network(seed, True)
        assert len(m.crack_edges()[0]) > 60  # dense: many crack edges
        with_.append(min(d))
        without.append(min(_random_network(seed, False)[1]))
    assert min(with_) >= SLIVER_LIMIT, with_
    assert min(without) < SLIVER_LIMIT, without
