"""The built-in TPV3-like scene at a coarse resolution: outputs, bilateral rupture, energy.

h = 1 km does not resolve the ~300 m cohesive zone (the benchmark, benchmarks/tpv3.py, runs
the converged resolutions); it checks what holds at any resolution: the rupture nucleates in
the overstressed patch, runs both ways at a sub-Rayleigh speed to the fault's ends at |x| =
15 km, where intact rock stops it, and the energy released by the prestress is the waves,
the radiation and the friction (its fracture part booked).
"""

import numpy as np
import pytest

from fenics_rockfrac.interface.friction import fracture_energy
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.rupture import RUPTURE_COLUMNS, read_rupture
from fenics_rockfrac.scene import load_scene

VS = 3464.0
C_R = 0.9194 * VS  # Rayleigh speed at nu = 0.25 (Vp / Vs = sqrt 3)


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    out = tmp_path_factory.mktemp("tpv3")
    # the rupture-time study's 40 x 20 km domain (rupture times do not depend on it; the
    # scene's 100 x 60 km is for the final slip, which needs the slip to stop)
    sc = load_scene("tpv3-2d", ["geometry.h=1000", "scene.t_end=6.5", "output.png=true",
                                "geometry.width=40000", "geometry.height=20000",
                                "geometry.origin=[-20000,-10000]"])
    return run_scene(sc, out, progress=False), out


def test_rupture_csv_columns_and_stations(coarse):
    res, out = coarse
    header = (out / "rupture.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == RUPTURE_COLUMNS
    st = (out / "fault_stations.csv").read_text().splitlines()[0].split(",")
    assert st[:5] == ["t", "st0.slip", "st0.slip_rate", "st0.shear", "st0.normal"]
    assert (out / "rupture.png").stat().st_size > 0
    assert res["rupture"]["max_slip"] > 0


def test_rupture_spreads_bilaterally_from_the_patch_and_stops_at_the_fault_ends(coarse):
    _, out = coarse
    r = read_rupture(out / "rupture.csv")
    x, rt = r["x"], r["rupture_time"]
    assert x.min() > -15000.0 and x.max() < 15000.0  # points of the fault only
    assert np.all(np.isfinite(rt))  # every point ruptured, up to the barrier
    patch = np.abs(x) < 1500.0
    assert np.all(rt[patch] < 0.05)  # the overstressed patch slides at once
    right, left = x > 2000.0, x < -2000.0
    assert np.all(np.diff(rt[right]) > 0) and np.all(np.diff(rt[left]) < 0)
    # symmetric in x (the structured mesh is not: within two cell transits at c_s)
    assert np.allclose(np.interp(-x[right], x, rt), rt[right], atol=2 * 1000.0 / VS)
    # sub-Rayleigh between the stations at 4.5 and 12 km (strength excess S = 1.6)
    v = (12000.0 - 4500.0) / (np.interp(12000.0, x, rt) - np.interp(4500.0, x, rt))
    assert 0.5 * VS < v < C_R
    assert np.all(r["slip"] > 0) and np.all(r["peak_slip_rate"] > 1e-3)


def test_energy_balance_closes_with_friction_booked(coarse):
    res, _ = coarse
    e = res["energies"]
    assert e["work"] == e["prestress_work"] > 0
    assert abs(e["balance_residual"]) < 1e-4 * e["prestress_work"]
    # what the prestress released: waves in the bulk, radiation, friction (+ the numerical
    # jump dissipation of the flux, a few percent at this resolution)
    lost = e["prestress_work"] + e["radiated"] - e["total"]
    assert e["dissipated"] == pytest.approx(lost, rel=1e-4)
    assert 0.9 * e["dissipated"] < e["friction"] < e["dissipated"]
    # the fracture part: G per unit area over the fault, the time lag of k books it high at
    # this step (first order in dt, see test_friction)
    G = fracture_energy(0.677, 0.525, 120e6, 0.4)
    assert 0.8 * G * 30000.0 < e["fracture"] < 1.3 * G * 30000.0
    assert e["frictional_heat"] == pytest.approx(e["friction"] - e["fracture"])


def test_coarse_rupture_times_within_the_self_convergence_error_of_the_finest_run(coarse):
    """The coarse run's rupture times against the benchmark's finest level (h = 125 m).

    benchmarks/results/tpv3/tpv3.json holds the self-convergence study (h = 1000 ... 125 m).
    The error of the coarse level is estimated from the study's first two levels as Richardson
    does, |t_1000 - t_500| 2^r / (2^r - 1) with the observed rate r, here bounded by r >= 1
    (the estimate is then at most 2 |t_1000 - t_500|). The suite's run must lie that close to
    the finest level at every station: the code the suite runs is the code of the study.
    """
    import json
    from pathlib import Path

    _, out = coarse
    study = json.loads((Path(__file__).parents[1] / "benchmarks/results/tpv3/tpv3.json")
                       .read_text())
    levels = {L["h"]: L for L in study["levels"]}
    r = read_rupture(out / "rupture.csv")
    for station in ("4500", "7500", "12000"):
        t = float(np.interp(float(station), r["x"], r["rupture_time"]))
        t1000, t500 = (levels[h]["stations"][station]["rupture_time"] for h in (1000.0, 500.0))
        t_fine = levels[125.0]["stations"][station]["rupture_time"]
        error = 2.0 * abs(t1000 - t500)
        assert abs(t - t_fine) <= error, (station, t, t_fine, error)
        assert abs(t - t_fine) > 0.1 * error  # (a coarse run is not the fine one)


def test_final_slip_study_ran_the_scene_to_a_stop_and_converges():
    """benchmarks/results/tpv3_final: the scene's own domain and t_end (the study is of the
    scene as shipped), slip stopped everywhere at t_end (final slip rate below the 1 mm/s of
    the rupture time at every level), the final slip at the stations moving less between
    the two finest levels than between the two coarsest and by under 1 %; and the 160 x 100 km
    domain (tpv3_domain, h = 1 km) gives the same final slip to 0.1 %."""
    import json
    from pathlib import Path

    root = Path(__file__).parents[1] / "benchmarks/results"
    study = json.loads((root / "tpv3_final/tpv3.json").read_text())
    sc = load_scene("tpv3-2d")
    levels = study["levels"]
    assert [lv["h"] for lv in levels] == [1000.0, 500.0, 250.0]
    for lv in levels:
        assert lv["domain"] == [sc.geometry.width, sc.geometry.height]
        assert lv["t_end"] == sc.scene.t_end
        assert lv["max_final_slip_rate"] < 1e-3
    for station in ("4500", "7500", "12000"):
        s = [lv["stations"][station]["slip"] for lv in levels]
        assert abs(s[2] - s[1]) < abs(s[1] - s[0])
        assert abs(s[2] - s[1]) < 0.01 * s[2]
    big = json.loads((root / "tpv3_domain/member_h1000.json").read_text())
    assert big["domain"][0] > sc.geometry.width and big["domain"][1] > sc.geometry.height
    assert big["t_end"] == sc.scene.t_end and big["max_final_slip_rate"] < 1e-3
    for station, v in big["stations"].items():
        assert v["slip"] == pytest.approx(levels[0]["stations"][station]["slip"], rel=1e-3)
