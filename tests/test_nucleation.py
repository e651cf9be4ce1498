"""Weibull strengths (MODEL.md §7): the paper's means, the size effect, rank independence."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import BIN, ROOT, rockfrac
from scipy import stats

from fenics_rockfrac.interface.weibull import (
    uniform_hash,
    weibull_cdf,
    weibull_mean,
    weibull_quantile,
    weibull_sample,
)

PAPER = {"m": 4.0, "s0": 4.0e6, "s_min": 1.1e6}
AREA = 0.08 * 0.16


@pytest.mark.parametrize("A0, mean_mpa", [(1.0, 11.88), (0.1, 7.16), (0.01, 4.51),
                                          (0.001, 3.02)])
def test_paper_mean_strengths(A0, mean_mpa):
    m = weibull_mean(AREA, PAPER["m"], PAPER["s0"], PAPER["s_min"], A0)
    assert m / 1e6 == pytest.approx(mean_mpa, abs=0.005)
    r = rockfrac("weibull", "--m", "4", "--s0", "4e6", "--smin", "1.1e6", "--A0", str(A0),
                 "--area", str(AREA), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["mean"] / 1e6 == pytest.approx(mean_mpa, abs=0.005)
    q = out["quantiles"]["0.5"]
    assert weibull_cdf(q, AREA, PAPER["m"], PAPER["s0"], PAPER["s_min"], A0) == pytest.approx(0.5)


def test_bad_weibull_input():
    r = rockfrac("weibull", "--m", "0", "--s0", "4e6", "--smin", "1e6", "--A0", "1",
                 "--area", "1")
    assert r.returncode == 2 and "--m = 0.0: must be > 0" in r.stderr


def test_hash_is_uniform_deterministic_and_order_free():
    ids = np.arange(200_000)
    u = uniform_hash(3, ids)
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    assert np.all((u > 0) & (u < 1))
    perm = np.random.default_rng(0).permutation(ids)
    np.testing.assert_array_equal(uniform_hash(3, perm), u[perm])
    assert not np.allclose(uniform_hash(4, ids[:100]), u[:100])


def test_sample_means_and_size_effect_within_sampling_error():
    u = uniform_hash(11, np.arange(400_000))
    par = (PAPER["m"], PAPER["s0"], PAPER["s_min"], 0.1)
    means = []
    for A in (AREA, AREA / 10):
        s = weibull_sample(u, A, *par)
        se = s.std() / math.sqrt(s.size)
        assert s.mean() == pytest.approx(weibull_mean(A, *par), abs=3 * se)
        assert s.min() >= PAPER["s_min"]
        means.append(s.mean())
    # A -> A/10 raises (mean - s_min) by 10^(1/m)
    ratio = (means[1] - PAPER["s_min"]) / (means[0] - PAPER["s_min"])
    assert ratio == pytest.approx(10 ** (1 / PAPER["m"]), rel=0.005)
    np.testing.assert_allclose(weibull_quantile(weibull_cdf(s[:50], AREA / 10, *par),
                                                AREA / 10, *par), s[:50], rtol=1e-10)


def _on_1_and_2_ranks(script, tmp_path):
    res = {}
    for n in (1, 2):
        f = tmp_path / f"r{n}.npz"
        cmd = [str(BIN / "mpiexec"), "-n", str(n), sys.executable,
               str(ROOT / "tests" / script), str(f)]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        res[n] = np.load(f)
    return res


@pytest.mark.mpi
def test_flaws_identical_on_one_and_two_ranks(tmp_path):
    """Rank 0's serial mesh, gathered from 1 or 2 ranks, holds the same flaws (positions and
    strengths keyed to the seed and their lattice square)."""
    res = _on_1_and_2_ranks("_mpi_weibull.py", tmp_path)
    np.testing.assert_array_equal(res[1]["key"], res[2]["key"])
    np.testing.assert_array_equal(res[1]["x"], res[2]["x"])
    np.testing.assert_array_equal(res[1]["s"], res[2]["s"])
    # one per 4 mm square of the body, at least 2 mm from its sides
    assert len(res[1]["key"]) == pytest.approx(0.076 * 0.156 / 0.004 ** 2, rel=0.05)


@pytest.mark.parametrize("rot_deg", [0.0, 20.0, -65.0])
@pytest.mark.parametrize("model, k", [("l2", 0.3), ("mc", 0.3), ("mc", 0.8), ("l2", 1.0)])
def test_critical_planes_match_closed_forms(model, k, rot_deg):
    from fenics_rockfrac.cracks.nucleation import critical_planes
    from fenics_rockfrac.interface.strength import (
        compressive_strength,
        fracture_angle,
        model_parameters,
    )

    a = math.radians(rot_deg)
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    S = R @ np.array([[0.0, 0.0], [0.0, -1.0]]) @ R.T  # unit compression along R e_y
    th, smax, conj = critical_planes(np.array([S[0, 0]]), np.array([S[1, 1]]),
                                     np.array([S[0, 1]]), model, model_parameters(model, k))
    axis = math.pi / 2 + a
    want = fracture_angle(model, k)
    for plane in (th[0], conj[0]):
        d = abs((plane - axis + math.pi / 2) % math.pi - math.pi / 2)
        assert math.degrees(d) == pytest.approx(math.degrees(want), abs=0.1)
    strength = 1.0 if model == "l2" else k
    assert strength / smax[0] == pytest.approx(compressive_strength(model, k), rel=1e-4)


def test_conjugate_plane_choice_is_reproducible():
    from fenics_rockfrac.cracks.nucleation import choose_plane

    ids = np.arange(1000)
    th, conj = np.full(1000, 0.3), np.full(1000, 1.2)
    a = choose_plane(th, conj, 5, ids)
    np.testing.assert_array_equal(a, choose_plane(th, conj, 5, ids))
    assert 400 < np.sum(a == 0.3) < 600  # both planes, about evenly
    perm = np.random.default_rng(1).permutation(ids)
    np.testing.assert_array_equal(choose_plane(th, conj, 5, perm), a[perm])


def _serial_mesh_and_state(sc):
    from conftest import dg_problem

    from fenics_rockfrac.cracks import mirror
    from fenics_rockfrac.remesh import TriMesh, reorient

    pb = dg_problem(sc)
    x, cells, _, _ = mirror.gather_mesh(pb.domain)
    mesh = TriMesh(x, cells)
    y = reorient(mirror.gather_cells(pb.space, pb.space.initial_state()), mesh.input_flipped,
                 pb.degree)
    return mesh, y, pb.degree


def test_process_zone_stress_of_a_uniform_state_is_exact():
    from fenics_rockfrac.cracks.zone import Locator, disc_mean

    sig = [1.5e6, -2.0e6, 0.7e6]
    mesh, y, p = _serial_mesh_and_state({
        "scene": {"t_end": 1.0}, "geometry": {"h": 0.2},
        "material": {"E": 1e9, "nu": 0.25, "rho": 1e3},
        "initial": {"kind": "uniform", "sigma": sig}, "numerics": {"degree": 3}})
    pts = np.random.default_rng(0).uniform(0.0, 1.0, (50, 2))  # discs cut by the sides too
    s, _ = disc_mean(Locator(mesh.x, mesh.cells), y, p, pts, 0.15)
    np.testing.assert_allclose(s, np.tile(sig, (len(pts), 1)), rtol=1e-12, atol=1e-6)


@pytest.mark.mpi
def test_process_zone_stresses_identical_on_one_and_two_ranks(tmp_path):
    res = _on_1_and_2_ranks("_mpi_vertex_stress.py", tmp_path)
    scale = np.abs(res[1]["s"]).max()
    np.testing.assert_allclose(res[2]["s"], res[1]["s"], atol=1e-12 * scale)
