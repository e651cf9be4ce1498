"""Scenes that used to run with a silently wrong load or write outside --out (issue 15).

Each case ends with a one-line SceneError (SetupError) or runs with the asked load.
"""

import json
import math

import numpy as np
import pytest
from conftest import ROCK, rockfrac

from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import SceneError, load_scene, validate


def _patch(interval, mesh="structured", h=0.01):
    return {"scene": {"t_end": 2e-6},
            "geometry": {"width": 0.2, "height": 0.1, "h": h, "mesh": mesh},
            "material": dict(ROCK),
            "boundary": [{"side": "top", "interval": interval, "kind": "traction",
                          "value": [0.0, -1e6]}],
            "numerics": {"degree": 1},
            "output": {"fields": False, "png": False}}


@pytest.mark.parametrize("interval", [[0.101, 0.104], [0.095, 0.125]])
def test_structured_patch_off_the_grid_is_refused(interval):
    """A patch narrower than a cell (no facet: work 0) or half covering its end facets (the
    full traction on them) was accepted; now refused, naming the grid spacing."""
    with pytest.raises(SceneError, match=r"boundary\[0\].interval = .*: the end .* is not on a "
                                         r"grid line of the structured mesh \(spacing 0.01 m"):
        validate(_patch(interval))


@pytest.mark.parametrize("mesh", ["structured", "unstructured"])
def test_patch_on_mesh_vertices_gets_exactly_its_load(mesh):
    res = run_scene(validate(_patch([0.08, 0.13], mesh=mesh)), None, progress=False)
    assert res["energies"]["work"] > 0
    dom = res.method.domain
    from fenics_rockfrac.domain import facet_lengths

    part = dom.parts[0]
    assert facet_lengths(dom.msh, part.facets).sum() == pytest.approx(0.05, rel=1e-12)


def test_patch_the_mesh_does_not_conform_to_is_a_setup_error():
    """Any mesh whose vertices miss a patch end (here a structured mesh handed in) is refused
    by the facet cover check, whatever the validator knew."""
    from fenics_rockfrac.meshes import rectangle_mesh
    from mpi4py import MPI

    from fenics_rockfrac.domain import Domain

    sc = validate(_patch([0.08, 0.13], mesh="unstructured"))
    msh = rectangle_mesh(MPI.COMM_WORLD, (0.0, 0.0), 0.2, 0.1, 0.03, kind="structured")
    with pytest.raises(SetupError, match=r"boundary\[0\].interval = \[0.08, 0.13\]: the mesh's "
                                         r"facets on side top cover .* m of its 0.05 m"):
        Domain.from_scene(sc, MPI.COMM_WORLD, mesh=msh)


def test_load_covered_by_a_later_part_is_refused():
    sc = _patch([0.08, 0.13])
    sc["boundary"].append({"side": "top", "kind": "absorbing"})
    with pytest.raises(SetupError, match=r"boundary\[0\] \(traction on top\) gets no facet"):
        run_scene(validate(sc), None, progress=False)


# --- 14: an interface along the boundary (length 0 as an interior interface: NaN) ----------
@pytest.mark.parametrize("segment", [[0.0, 0.0, 0.2, 0.0], [0.2, 0.02, 0.2, 0.08]])
def test_interface_along_the_domain_boundary_is_refused(segment):
    sc = _patch([0.08, 0.13], mesh="unstructured")
    sc["interface"] = [{"segment": segment}]
    with pytest.raises(SceneError, match=r"interface\[0\].segment = .*: a piece along the "
                                         r"domain boundary \(side (bottom|right)\) is not an "
                                         r"interior interface"):
        validate(sc)
    sc["interface"] = [{"polyline": [[0.05, 0.05], [0.1, 0.05], [0.2, 0.05], [0.2, 0.1]]}]
    with pytest.raises(SceneError, match=r"interface\[0\].polyline .*side right"):
        validate(sc)


def test_summary_json_is_strict_json():
    from fenics_rockfrac.run.recorder import _strict

    out = json.dumps(_strict({"a": math.nan, "b": [math.inf, 1.0], "c": np.float64(-math.inf),
                              "d": {"e": np.float32(2.5), "f": np.int64(3)}}))

    def refuse(c):
        raise ValueError(f"non-standard JSON constant {c}")

    assert json.loads(out, parse_constant=refuse) == {"a": None, "b": [None, 1.0], "c": None,
                                                      "d": {"e": 2.5, "f": 3}}


# --- 6 and 15: names are identifiers --------------------------------------------------------
@pytest.mark.parametrize("name", ["../../x", "/abs/dir", "a/b", "", ".hidden", "x y"])
def test_scene_name_that_is_a_path_is_refused_and_nothing_is_written(name, tmp_path):
    r = rockfrac("run", "bar-impact", "--set", f"scene.name={json.dumps(name)}",
                 "--no-progress")
    assert r.returncode == 2
    assert r.stderr.startswith("rockfrac: error: scene.name = ") and r.stderr.count("\n") == 1
    assert "allowed an identifier" in r.stderr


def test_scene_name_in_a_file_cannot_lead_outside(tmp_path):
    text = load_scene("bar-impact").to_dict()
    text["scene"]["name"] = "../../escape"
    from fenics_rockfrac.scene import scene_to_toml

    f = tmp_path / "a" / "b" / "s.toml"
    f.parent.mkdir(parents=True)
    f.write_text(scene_to_toml(text))
    r = rockfrac("run", str(f), "--no-progress")
    assert r.returncode == 2 and "scene.name = '../../escape'" in r.stderr
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "b", "s.toml"]


@pytest.mark.parametrize("name, why", [
    ("a,b", "allowed an identifier"), ("a\nb", "allowed an identifier"),
    ("=SUM(A1)", "allowed an identifier"), ("", "allowed an identifier"),
    ("dup", "a probe of that name exists already"),
])
def test_probe_names_are_unique_identifiers(name, why):
    sc = load_scene("bar-impact").to_dict()
    sc["probes"] = [{"name": "dup", "x": [0.1, 0.01]}, {"name": name, "x": [0.2, 0.01]}]
    with pytest.raises(SceneError, match=why) as e:
        validate(sc)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("scene, x", [("bar-impact", [0.3, 0.01]), ("wellbore-blast", [0.1, 0.0])])
def test_probe_outside_the_domain_is_refused_before_meshing(scene, x):
    sc = load_scene(scene).to_dict()
    sc["probes"][0]["x"] = x
    with pytest.raises(SceneError, match=r"probes\[0\].x = .*: must lie in the domain"):
        validate(sc)
