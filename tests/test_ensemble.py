"""Ensembles of seeds: statistics with their 95 % intervals, resumable members."""

import json
import math

import pytest
from conftest import rockfrac

from fenics_rockfrac.ensemble import summarize


def test_summary_statistics_closed_form():
    """x = 1, 2, 3: mean 2, s = 1, 95 % t interval 2 -+ t(0.975, 2) / sqrt(3), where for two
    degrees of freedom t(p, 2) = (2p - 1) / sqrt(2 p (1 - p)) = 4.302653."""
    s = summarize([1.0, 2.0, 3.0, math.nan])
    assert s["n"] == 3 and s["mean"] == 2.0 and s["std"] == pytest.approx(1.0)
    p = 0.975
    half = (2 * p - 1) / math.sqrt(2 * p * (1 - p)) / math.sqrt(3)
    assert s["ci95"] == pytest.approx([2 - half, 2 + half], rel=1e-12)
    assert summarize([])["mean"] is None


def test_ensemble_runs_every_seed_and_sweep_value(tmp_path):
    out = tmp_path / "ens"
    args = ["ensemble", "compression-rectangle", "--seeds", "2", "--jobs", "2",
            "--sweep", "nucleation.A0=1,0.001", "--out", str(out),
            "--set", "geometry.h=0.02", "--set", "scene.t_end=3e-5",
            "--set", "output.png=false", "--set", "output.fields=false"]
    r = rockfrac(*args)
    assert r.returncode == 0, r.stderr
    t = json.loads((out / "ensemble.json").read_text())
    assert set(t["values"]) == {"1", "0.001"} and t["failures"] == []
    assert (out / "ensemble.png").is_file()
    members = [json.loads((out / f"nucleation.A0={v}" / f"seed{i}" / "summary.json")
                          .read_text()) for v in ("1", "0.001") for i in (0, 1)]
    assert [m["seed"] for m in members] == [0, 1, 0, 1]
    assert [m["A0"] for m in members] == [1.0, 1.0, 0.001, 0.001]
    weak = [m["nucleations"] for m in members[2:]]
    assert t["values"]["0.001"]["nucleations"]["mean"] == pytest.approx(sum(weak) / 2)
    # a second call keeps the completed members (no re-run): same files, same statistics
    stamp = (out / "nucleation.A0=1" / "seed0" / "summary.json").stat().st_mtime_ns
    r2 = rockfrac(*args)
    assert r2.returncode == 0
    assert (out / "nucleation.A0=1" / "seed0" / "summary.json").stat().st_mtime_ns == stamp
    assert json.loads((out / "ensemble.json").read_text())["values"] == t["values"]
    # other settings in the same folder: the members are rerun, never taken from the old runs
    r3 = rockfrac(*[a.replace("scene.t_end=3e-5", "scene.t_end=2e-5") for a in args])
    assert r3.returncode == 0, r3.stderr
    s = json.loads((out / "nucleation.A0=1" / "seed0" / "summary.json").read_text())
    assert s["t_end"] == pytest.approx(2e-5)


def test_ensemble_refuses_a_scene_without_nucleation(tmp_path):
    r = rockfrac("ensemble", "plane-wave", "--seeds", "2", "--out", str(tmp_path / "e"))
    assert r.returncode == 2
    assert "nucleation.enabled is false" in r.stderr
