"""`mpiexec -n 2` reproduces the serial summary (energies to 1e-10 relative) and probes."""

import json

import numpy as np
import pytest
from conftest import rockfrac

CASES = {
    "plane-wave": ("plane-wave", ["--set", "geometry.h=0.1", "--set", "scene.t_end=4e-5"]),
    "plane-wave-ufl": ("plane-wave", ["--set", "geometry.h=0.1", "--set", "scene.t_end=4e-5",
                                      "--set", "numerics.kernel='ufl'"]),
    "loaded-patch": ("loaded-patch", ["--set", "geometry.h=0.01", "--set", "scene.t_end=1e-5"]),
    "bimaterial-bar": ("bimaterial-bar", ["--set", "scene.t_end=3e-5",
                                          "--set", "numerics.degree=2"]),
    "plane-wave-slab": ("plane-wave", ["--set", "geometry.h=0.1", "--set", "scene.t_end=4e-5",
                                       "--set", "numerics.method='dg-slab'",
                                       "--set", "numerics.cfl=4.0"]),
    "plane-wave-cg": ("plane-wave", ["--set", "geometry.h=0.1", "--set", "scene.t_end=4e-5",
                                     "--set", "numerics.method='cg-newmark'"]),
    "bar-impact": ("bar-impact", ["--set", "scene.t_end=4e-5"]),
    "shear-slip": ("shear-slip", ["--set", "scene.t_end=9e-4"]),
}


@pytest.mark.mpi
@pytest.mark.parametrize("case", list(CASES))
def test_two_ranks_reproduce_serial(case, tmp_path):
    scene, args = CASES[case]
    runs = {}
    for n in (1, 2):
        out = tmp_path / f"n{n}"
        r = rockfrac("run", scene, "--out", str(out), "--no-progress", *args, nproc=n)
        assert r.returncode == 0, r.stderr
        runs[n] = (json.loads((out / "summary.json").read_text()),
                   np.loadtxt(out / "probes.csv", delimiter=",", skiprows=1))
    s1, p1 = runs[1]
    s2, p2 = runs[2]
    assert s2["ranks"] == 2
    for key in ("steps", "cells", "dofs", "dt", "model"):
        assert s1[key] == s2[key]
    for key, v1 in s1["energies"].items():
        if key == "balance_residual":  # a difference of O(1) numbers: compare absolutely
            assert abs(v1 - s2["energies"][key]) < 1e-10 * s1["energies"]["total"]
            continue
        assert v1 == pytest.approx(s2["energies"][key], rel=1e-10, abs=1e-300)
    for i1, i2 in zip(s1.get("interfaces", []), s2.get("interfaces", []), strict=True):
        for key, v1 in i1.items():
            if isinstance(v1, float):
                assert v1 == pytest.approx(i2[key], rel=1e-9, abs=1e-12 * (abs(v1) + 1e-9))
            else:
                assert v1 == i2[key]
    scale = np.abs(p1[:, 1:]).max(axis=0) + 1e-300
    np.testing.assert_allclose(p2[:, 1:] / scale, p1[:, 1:] / scale, atol=1e-10)
    np.testing.assert_array_equal(p1[:, 0], p2[:, 0])


@pytest.mark.mpi
def test_two_ranks_reproduce_the_serial_rupture(tmp_path):
    """rupture.csv and the fault stations (each kept by the rank owning its point)."""
    from fenics_rockfrac.plots import read_table
    from fenics_rockfrac.rupture import read_rupture

    args = ["--set", "geometry.h=1000", "--set", "scene.t_end=3", "--set", "output.png=false"]
    for n in (1, 2):
        r = rockfrac("run", "tpv3-2d", "--out", str(tmp_path / f"n{n}"), "--no-progress",
                     *args, nproc=n)
        assert r.returncode == 0, r.stderr
    a, b = (read_rupture(tmp_path / f"n{n}" / "rupture.csv") for n in (1, 2))
    for key in a:
        assert np.array_equal(np.isnan(a[key]), np.isnan(b[key]))
        assert np.allclose(a[key], b[key], rtol=1e-10, atol=1e-12, equal_nan=True), key
    (ha, da), (hb, db) = (read_table(tmp_path / f"n{n}" / "fault_stations.csv") for n in (1, 2))
    assert ha == hb and np.allclose(da, db, rtol=1e-10, atol=1e-6)
