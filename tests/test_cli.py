"""The command line: listing, showing, running, and one-line errors for bad input."""

import json
import tomllib

import numpy as np
import pytest
from conftest import rockfrac

from fenics_rockfrac.scene import builtin_names, load_scene, validate


def test_scenes_lists_builtins():
    r = rockfrac("scenes")
    assert r.returncode == 0
    for name in builtin_names():
        assert name in r.stdout
    assert "plane-wave" in builtin_names()


@pytest.mark.parametrize("name", builtin_names())
def test_show_prints_valid_toml_equal_to_the_builtin(name):
    r = rockfrac("show", name)
    assert r.returncode == 0
    assert validate(tomllib.loads(r.stdout)) == load_scene(name)


def test_run_writes_every_output(tmp_out):
    r = rockfrac("run", "plane-wave", "--out", str(tmp_out), "--set", "geometry.h=0.25",
                 "--set", "scene.t_end=2e-5", "--no-progress")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_out / "summary.json").read_text())
    for key in ("scene", "t_end", "steps", "cells", "dofs", "wall_s", "energies", "model"):
        assert key in s
    assert s["status"] == "completed" and s["t"] == pytest.approx(2e-5)
    assert set(s["energies"]) >= {"kinetic", "strain", "work", "dissipated"}
    # the plane-wave scene assembles no load or source term: it has none
    assert s["model"] == ["volume", "interior-flux:bonded"] + [
        f"boundary:exact[{i}]:{side}" for i, side in enumerate(["left", "right", "bottom",
                                                                 "top"])]
    header = (tmp_out / "probes.csv").read_text().splitlines()[0].split(",")
    assert header == ["t"] + [f"centre.{f}" for f in ("vx", "vy", "sxx", "syy", "sxy")]
    data = np.loadtxt(tmp_out / "probes.csv", delimiter=",", skiprows=1)
    assert data.shape == (s["steps"] + 1, 6)
    assert (tmp_out / "final.png").stat().st_size > 10_000
    assert (tmp_out / "fields.pvd").is_file() and (tmp_out / "fields").is_dir()
    assert (tmp_out / "energy.csv").exists()


BAD = [
    (["--set", "numerics.degre=2"], "unknown key numerics.degre; allowed: degree"),
    (["--set", "numerics.degree=two"], "numerics.degree = 'two': expected an integer"),
    (["--set", "numerics.degree=7"], "numerics.degree = 7: allowed an integer 1..4"),
    (["--set", "numerics.cfl=1.5"], "numerics.cfl = 1.5 exceeds the explicit stability limit"),
    (["--set", "numerics.cfl=-1"], "numerics.cfl = -1: allowed 0 < cfl"),
    (["--set", "numerics.method='rk'"], "numerics.method = 'rk': allowed one of 'dg-rk'"),
    (["--set", "material.nu=0.5"], "material.nu = 0.5 must satisfy -1 < nu < 0.5"),
    (["--set", "material.E=-1"], "material.E = -1.0 must be > 0"),
    (["--set", "material.rho=0"], "material.rho = 0.0 must be > 0"),
    (["--set", "scene.t_end=-1"], "scene.t_end = -1: allowed > 0 (s)"),
    (["--set", "boundary.0.kind=glue"], "boundary[0].kind = 'glue': allowed one of"),
    (["--set", "boundary.0.interval=[0.5, 2.0]"], "boundary[0].interval = [0.5, 2.0]"),
    (["--set", "geometry.mesh=hex"], "geometry.mesh = 'hex': allowed one of 'unstructured'"),
    (["--set", "numerics.dt=1.0"], "numerics.dt = 1 s exceeds the explicit stability limit"),
    (["--set", "oops"], "--set 'oops': expected key=value"),
]


@pytest.mark.parametrize("extra, message", BAD, ids=[b[1][:30] for b in BAD])
def test_bad_input_one_line_error(extra, message, tmp_out):
    r = rockfrac("run", "plane-wave", "--out", str(tmp_out), "--no-progress", *extra)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("rockfrac: error: ")
    assert message in lines[0]
    if "stability" not in message:  # refused during validation: nothing was built or written
        assert not tmp_out.exists()


def test_missing_file_and_unknown_scene(tmp_path):
    r = rockfrac("run", str(tmp_path / "nope.toml"))
    assert r.returncode == 2 and "scene file" in r.stderr and "not found" in r.stderr
    r = rockfrac("run", "no-such-scene")
    assert r.returncode == 2 and "unknown scene 'no-such-scene'; built-ins:" in r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[scene]\nt_end = 1.0\n[material]\nrho = 1.0\nE = 1.0\nnu = 0.2\n"
                   "[[probes]]\nname = 'p'\n")
    r = rockfrac("run", str(bad))
    assert r.returncode == 2 and "missing key probes[0].x" in r.stderr
