"""Inputs that crashed or misled are refused before any work, in one line naming the key (issue 20).

Each refusal is ``rockfrac: error: ...`` with exit status 2, before meshing: the output folder
is not even created.
"""

import os

import numpy as np
import pytest
from conftest import rockfrac

from fenics_rockfrac.scene import SceneError, load_scene


def _refused(tmp_path, capsys, *args):
    """``rockfrac run ARGS``: exit 2 and one line, before anything was written.

    In this process with ``capsys`` (refusals before any mesh), else (None) as a command
    (where the old code crashed the process inside gmsh).
    """
    out = tmp_path / "o"
    argv = ["run", *args, "--out", str(out), "--no-progress"]
    if capsys is not None:
        from fenics_rockfrac.cli import main

        code, err = main(argv), capsys.readouterr().err
    else:
        r = rockfrac(*argv)
        code, err = r.returncode, r.stderr
    assert code == 2, (code, err)
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("rockfrac: error: "), err
    assert not out.exists()  # before anything was written, the lock included
    return err


# --- 7: a bore size above the outer size (gmsh aborted); negative coordinates in gmsh fields --
def test_h_bore_above_h_is_refused_before_meshing(tmp_path):
    msg = _refused(tmp_path, None, "wellbore-blast", "--set", "geometry.h_bore=0.12",
                   "--set", "geometry.h=0.1")
    assert "geometry.h_bore = 0.12: allowed <= geometry.h = 0.1" in msg


def test_gmsh_size_fields_take_negative_coordinates(tmp_path):
    """A wellbore centred, and a rectangle graded, at negative coordinates (gmsh's expression
    parser took "x - -1" for an error and aborted the process)."""
    for args in (["wellbore-blast", "--set", "geometry.origin=[-1.0, -0.5]",
                  "--set", "probes.0.x=[-0.8, -0.5]", "--set", "probes.1.x=[-0.78, -0.5]",
                  "--set", "geometry.h=0.06", "--set", "geometry.h_bore=0.03",
                  "--set", "nucleation.enabled=false"],
                 ["plane-wave", "--set", "geometry.origin=[-1.0, -1.0]",
                  "--set", "geometry.width=2", "--set", "geometry.height=2",
                  "--set", "geometry.h=0.5", "--set", "geometry.grading=4",
                  "--set", "geometry.grading_point=[-0.5, -0.5]"]):
        r = rockfrac("run", *args, "--out", str(tmp_path / args[0]), "--no-progress",
                     "--set", "scene.t_end=1e-6", "--set", "output.fields=false",
                     "--set", "output.png=false")
        assert r.returncode == 0, r.stderr


# --- 8: integers beyond 64 bits ----------------------------------------------------------------
def test_seed_beyond_64_bits_is_refused(tmp_path, capsys):
    msg = _refused(tmp_path, capsys, "wellbore-blast", "--set",
                   "nucleation.seed=99999999999999999999999999")
    assert "nucleation.seed = 99999999999999999999999999: allowed an integer 0..2^63 - 1" in msg
    load_scene("wellbore-blast", [f"nucleation.seed={2**63 - 1}"])  # the largest is taken


def test_every_integer_key_is_range_checked():
    with pytest.raises(SceneError, match=r"output.every = 10{30}: outside the 64-bit integers"):
        load_scene("plane-wave", [f"output.every={10**30}"])


# --- 9: degenerate geometry ---------------------------------------------------------------------
@pytest.mark.parametrize("scene, item, message", [
    ("plane-wave", "geometry.width=1e-9", "geometry.width = 1e-09: allowed >= 1e-06 m"),
    ("plane-wave", "interface.0.segment=[0.5, 0.5, 0.5, 0.5000000001]",
     "interface[0].segment = [0.5, 0.5, 0.5, 0.5000000001]: of length 1e-10 m; allowed pieces "
     ">= 1e-06 m"),
    ("wellbore-blast", "geometry.outer_radius=0.15000001",
     "geometry.outer_radius = 0.15000001: allowed >= geometry.radius + 1e-06 m"),
])
def test_degenerate_geometry_is_refused(tmp_path, capsys, scene, item, message):
    assert message in _refused(tmp_path, capsys, scene, "--set", item)


# --- 10: absurd step counts -----------------------------------------------------------------
def test_absurd_step_count_is_refused_before_meshing(tmp_path, capsys):
    msg = _refused(tmp_path, capsys, "plane-wave", "--set", "material.E=1e300")
    assert "scene.t_end = 9e-05 s: the run would take about 3.9" in msg
    assert "material.E = 1e+300 Pa" in msg and "c_d = 2.19e+148 m/s" in msg
    assert "the limit is 1000000000 steps (the default; --max-steps N changes it)" in msg
    msg = _refused(tmp_path, capsys, "plane-wave", "--max-steps", "10")
    assert "the limit is 10 steps (--max-steps)" in msg and "geometry.h = 0.1" in msg
    msg = _refused(tmp_path, capsys, "plane-wave", "--max-steps", "0")
    assert "--max-steps 0: allowed an integer >= 1" in msg


def test_step_estimates_match_the_planned_steps():
    from mpi4py import MPI

    from fenics_rockfrac.dgsystem import stability_limit
    from fenics_rockfrac.domain import Domain
    from fenics_rockfrac.run import StepPlan
    from fenics_rockfrac.run.budget import estimate_steps

    for name, sets in (("plane-wave", []),
                       ("plane-wave", ["geometry.mesh=structured"]),
                       ("plane-wave", ["geometry.mesh=structured", "geometry.diagonal=crossed"]),
                       ("graded-plane-wave", ["geometry.h=0.2"]),
                       ("wellbore-blast", ["geometry.h=0.04", "geometry.h_bore=0.02"])):
        sc = load_scene(name, sets)
        num = sc.numerics
        d = Domain.from_scene(sc, MPI.COMM_WORLD)
        plan = StepPlan(sc.scene.t_end)
        plan.divide(0.0, 0, num.cfl * stability_limit(d.h_min, d.c_max, num.degree,
                                                      num.rk_order))
        assert estimate_steps(sc)[0] == pytest.approx(plan.nsteps, rel=0.35), (name, sets)


def test_planned_steps_are_counted_again_on_the_mesh():
    from fenics_rockfrac.errors import SetupError
    from fenics_rockfrac.run.budget import check_planned_steps

    check_planned_steps(10, 1e-3, 1e-2, max_steps=10)
    with pytest.raises(SetupError, match=r"scene.t_end = 0.01 s: the mesh's smallest cell gives "
                       r"steps of 0.001 s, 11 of them; the limit is 10 steps \(--max-steps\)"):
        check_planned_steps(11, 1e-3, 1e-2, max_steps=10)


# --- 11: --resume with what it would ignore --------------------------------------------------
@pytest.mark.parametrize("extra, message", [
    (["plane-wave"], "a SCENE ('plane-wave') cannot be given with it"),
    (["--out", "elsewhere"], "--out ('elsewhere') cannot be given with it"),
    (["--overwrite"], "--overwrite cannot be given with it"),
])
def test_resume_refuses_a_scene_out_and_overwrite(tmp_path, capsys, extra, message):
    from fenics_rockfrac.cli import main

    run = tmp_path / "run"
    code, err = main(["run", "--resume", str(run), *extra]), capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"rockfrac: error: --resume {run} ") and message in err


# --- 12: the key that makes the mesh too fine -------------------------------------------------
def test_too_fine_mesh_names_the_key_at_fault(tmp_path, capsys):
    msg = _refused(tmp_path, capsys, "wellbore-blast", "--set", "geometry.h_bore=1e-6")
    assert msg.startswith("rockfrac: error: geometry.h_bore = 1e-06: the mesh would have")
    assert "raise geometry.h_bore or pass --max-cells N" in msg
    msg = _refused(tmp_path, capsys, "wellbore-blast", "--set", "geometry.h=1e-5",
                   "--set", "geometry.h_bore=1e-6")  # both small: h is what does not fit
    assert msg.startswith("rockfrac: error: geometry.h = 1e-05: the mesh would have")
    msg = _refused(tmp_path, capsys, "wellbore-blast", "--set", "material.E=1e300",
                   "--set", "nucleation.enabled=false")  # the outer radius from t_end
    assert msg.startswith("rockfrac: error: geometry.outer_radius = 0 (r_b + c_d t_end + 2 h")


# --- 13: a scene file that cannot be read is bad input ------------------------------------------
@pytest.mark.skipif(os.geteuid() == 0, reason="root reads a file of mode 000 (the case below "
                    "reads one that fails for root too)")
def test_unreadable_scene_file_is_bad_input(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text("[scene]\nt_end = 1.0\n")
    f.chmod(0)
    msg = _refused(tmp_path, capsys, str(f))
    assert f"cannot read the scene file {str(f)!r}: Permission denied" in msg


def test_scene_file_failing_to_read_is_bad_input(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.symlink_to("/proc/self/mem")  # a regular file whose first byte cannot be read: EIO
    msg = _refused(tmp_path, capsys, str(f))
    assert f"cannot read the scene file {str(f)!r}: Input/output error" in msg


# --- 14: interfaces that overlap, or leave the domain -------------------------------------------
BASE = {"scene": {"t_end": 1e-6}, "geometry": {"h": 0.2},
        "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0}}


def test_overlapping_interfaces_are_refused(tmp_path, capsys):
    f = tmp_path / "ov.toml"
    f.write_text("[scene]\nname = 'ov'\nt_end = 1e-6\n[geometry]\nh = 0.2\n"
                 "[material]\nE = 65e9\nnu = 0.27\nrho = 2600.0\n"
                 "[[interface]]\nsegment = [0.2, 0.5, 0.6, 0.5]\n"
                 "[[interface]]\nsegment = [0.4, 0.5, 0.8, 0.5]\n")
    msg = _refused(tmp_path, capsys, str(f))
    assert ("interface[1].segment = [0.4, 0.5, 0.8, 0.5]: overlaps interface[0] along "
            "[0.4, 0.5]-[0.6, 0.5] (0.2 m)") in msg and "unstructured" not in msg


@pytest.mark.parametrize("interfaces, message", [
    ([{"polyline": [[0.1, 0.2], [0.5, 0.2], [0.3, 0.2]]}],
     "piece 1 overlaps its own piece 0 along [0.5, 0.2]-[0.3, 0.2] (0.2 m); a polyline may not "
     "run back over itself"),
    ([{"segment": [0.2, 0.5, 0.5, 0.5]}, {"segment": [0.5, 0.5, 0.8, 0.5]},
      {"segment": [0.5, 0.2, 0.5, 0.8]}], None),  # meeting and crossing are fine
])
def test_interfaces_may_meet_and_cross_but_not_overlap(interfaces, message):
    from fenics_rockfrac.scene import validate

    sc = {**BASE, "interface": interfaces}
    if message is None:
        validate(sc)
    else:
        with pytest.raises(SceneError, match=message.replace("[", r"\[").replace("(", r"\(")
                           .replace(")", r"\)")):
            validate(sc)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_many_pieces_find_the_overlap_every_pair_would(seed):
    """A crack run's rebuild validates hundreds of pieces; the box prefilter (scene.validate
    ``_near``) must leave every pair that shares a stretch: 300 random pieces (short ones
    on a grid of directions, so collinear neighbours occur) and one piece laid over piece
    k give the error of the first overlapping pair in placement order, as a check of all
    pairs finds it; without the copy they validate."""
    from fenics_rockfrac.scene import validate
    from fenics_rockfrac.scene.validate import _overlap

    rng = np.random.default_rng(seed)
    segs = []
    while len(segs) < 300:
        x0, y0 = rng.uniform(0.05, 0.95, 2)
        a = rng.integers(0, 8) * np.pi / 8
        L = rng.uniform(0.01, 0.04)
        x1, y1 = x0 + L * np.cos(a), y0 + L * np.sin(a)
        if 0.01 < x1 < 0.99 and 0.01 < y1 < 0.99:
            q = (float(x0), float(y0), float(x1), float(y1))
            if all((o := _overlap(q, r)) is None or o[4] <= 0 for r in segs):
                segs.append(q)
    base = {**BASE, "geometry": {"h": 0.2, "width": 1.0, "height": 1.0}}
    validate({**base, "interface": [{"segment": list(q)} for q in segs]})
    k = int(rng.integers(0, 300))
    x0, y0, x1, y1 = segs[k]
    copy = (x0, y0, 0.5 * (x0 + x1), 0.5 * (y0 + y1))  # half of piece k, on it
    segs.insert(150 + seed, copy)
    first = next(j for j, q in enumerate(segs) for r in segs[:j]
                 if (o := _overlap(q, r)) is not None and o[4] > 0)
    with pytest.raises(SceneError, match=rf"^interface\[{first}\]\.segment"):
        validate({**base, "interface": [{"segment": list(q)} for q in segs]})


@pytest.mark.parametrize("segment, message", [
    ([-0.3, 0.0, 0.3, 0.0], "partly outside the domain: it passes through the bore"),
    ([0.2, 0.0, 0.6, 0.0], "the point [0.6, 0] lies outside the domain, at r = 0.6 m beyond the "
     "outer radius (geometry.outer_radius = 0.4)"),
])
def test_wellbore_interface_outside_the_ring_is_refused(tmp_path, capsys, segment, message):
    msg = _refused(tmp_path, capsys, "wellbore-blast", "--set", "geometry.outer_radius=0.4",
                   "--set", f"interface.0.segment={segment}")
    assert f"interface[0].segment = {[float(c) for c in segment]}: {message}" in msg


def test_wellbore_interface_inside_the_ring_is_meshed():
    from mpi4py import MPI

    from fenics_rockfrac.domain import Domain

    sc = load_scene("wellbore-blast", ["geometry.h=0.06", "geometry.h_bore=0.03",
                                       "geometry.outer_radius=0.4", "nucleation.enabled=false",
                                       "interface.0.segment=[0.15, 0.0, 0.3, 0.0]",
                                       "interface.1.polyline=[[0.0, 0.2], [0.1, 0.3], "
                                       "[0.0, 0.35]]"])
    d = Domain.from_scene(sc, MPI.COMM_WORLD)  # refused before: "use an unstructured mesh"
    assert d.interfaces is not None and len(d.interfaces.facets) == 2
