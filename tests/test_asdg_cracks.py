"""Cracks under aSDG: nucleation and growth at flat fronts, the mesh modified between them and
tent pitching continued on it, with the interface fields moved as in DG-RK."""

import math

import numpy as np
import pytest
from test_cracks import ANGLE, _scene

from fenics_rockfrac.cracks.driver import CrackDriver
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate


def _asdg(model, **kw):
    d = _scene(model, **kw).to_dict()
    d["numerics"] = {"degree": 1, "method": "asdg", "cfl": 0.9}
    return validate(d)


@pytest.fixture
def rebuilds(monkeypatch):
    """Every rebuild of the run: the method's energy before and after it, and the booked
    remesh energy before and after."""
    log = []
    original = CrackDriver._rebuild

    def spy(self, method, *args):
        before = (sum(method.energies()), method.integrals.get("remesh", 0.0))
        original(self, method, *args)
        log.append((*before, sum(method.energies()), method.integrals["remesh"]))

    monkeypatch.setattr(CrackDriver, "_rebuild", spy)
    return log


@pytest.mark.parametrize("model", ["l2", "mc"])
def test_asdg_cracks_lie_on_the_predicted_plane_and_the_energy_balance_closes(model, rebuilds):
    """The uniformly compressed rectangle of test_cracks under aSDG: the cracks nucleated at
    the first check and grown over the following flat fronts lie on the plane the criterion
    gives (every segment to round-off, median segment angle and each first crack's end-to-end
    line at 45 / 36.65 deg within 1 deg; measured within 0.01 deg), and the energy balance
    closes with the remesh energy in it: at every rebuild the aSDG state on the new mesh has
    exactly the energy the transfer booked (to 1e-9 of the total), so E - E0 = work +
    radiated + remesh - dissipated with a dissipation that never decreases (upwind tents and
    interfaces only take energy out) and stays a small part of the energy."""
    res = run_scene(_asdg(model, t_end=7e-6, max_per_check=1, branch_margin=1e6), None,
                    progress=False)
    want = ANGLE[model]
    assert res["method"] == "asdg" and res["nucleations"] >= 3 and res["crack_growths"] >= 3
    assert res["rebuilds"] == len(rebuilds) >= 3
    for seg in res.cracks.segment_log:
        assert seg["deviation_deg"] < (2.0 if seg["stop"] in ("coalescence", "boundary")
                                       else 1e-6)
    assert res["crack_angle_deg"]["median_abs"] == pytest.approx(want, abs=1.0)
    first = [k for k, e in enumerate(res.cracks.events) if e["t"] == res.cracks.events[0]["t"]]
    n_scene = len(res.method.scene.interface) - len(res.cracks.net.cracks)
    for k in first:
        pts = np.asarray(res.method.scene.interface[n_scene + k].polyline)
        assert len(pts) >= 3  # nucleated, then grown
        line = np.linalg.svd(pts - pts.mean(axis=0))[2][0]
        assert math.degrees(math.acos(abs(line[1]))) == pytest.approx(want, abs=1.0)
    e = res["energies"]
    for e_before, r_before, e_after, r_after in rebuilds:
        assert e_after - e_before == pytest.approx(r_after - r_before, abs=1e-9 * e["initial"])
    assert e["remesh"] == pytest.approx(rebuilds[-1][3]) and e["remesh"] < 0.0
    h = res.history  # t, kinetic, strain, work, radiated, dissipated
    assert np.all(np.diff(h[:, 5]) >= -1e-9 * e["initial"])
    assert 0.0 <= e["dissipated"] < 0.2 * e["initial"]
    assert all(0.0 <= s["mean_D"] <= 1.0 for s in res["interfaces"])
    assert max(s["mean_D"] for s in res["interfaces"]) > 0.1  # the cracks damage


def test_asdg_same_seed_same_network_and_another_seed_differs():
    """Decisions are taken on the gathered flat-front state, so a seed fixes the network."""
    runs = [run_scene(_asdg("mc", t_end=2e-6, seed=s, max_per_check=3), None, progress=False)
            for s in (1, 1, 2)]
    nets = [[(e["t"], e["vertex"], e["theta_deg"]) for e in r.cracks.events] for r in runs]
    lines = [[tuple(map(tuple, sp.polyline)) for sp in r.method.scene.interface] for r in runs]
    assert len(nets[0]) >= 2
    assert nets[0] == nets[1] and lines[0] == lines[1]
    assert nets[0] != nets[2]


def test_asdg_and_dg_rk_make_the_same_first_decisions():
    """The first check sees the uniform loaded state in both methods (aSDG's flat front, DG-RK's
    step), so both nucleate at the same vertices on the same planes."""
    a = run_scene(_asdg("mc", t_end=2e-6, seed=3, max_per_check=3), None, progress=False)
    b = run_scene(_scene("mc", t_end=2e-6, seed=3, max_per_check=3), None, progress=False)

    def first_check(res):
        ev = res.cracks.events
        return [(e["vertex"], round(e["theta_deg"], 6)) for e in ev if e["t"] == ev[0]["t"]]

    assert len(first_check(a)) == 3 and first_check(a) == first_check(b)


def test_the_wellbore_runs_under_asdg_from_the_command_line(tmp_path):
    """``rockfrac run wellbore-blast --set numerics.method=asdg`` (coarse, to 10 us): radial
    cracks nucleate around the bore on the MC planes (median whole-crack direction from the
    radial within 5 deg of 36.65; measured 35.4), the outer boundary only radiates, the
    transfers only lose energy, and the crack outputs are written."""
    import json

    from conftest import rockfrac

    out = tmp_path / "wb"
    r = rockfrac("run", "wellbore-blast", "--out", str(out), "--no-progress",
                 "--set", "numerics.method=asdg", "--set", "geometry.h=0.04",
                 "--set", "geometry.h_bore=0.012", "--set", "geometry.outer_radius=0.32",
                 "--set", "scene.t_end=1e-5", "--set", "output.png=false")
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["method"] == "asdg" and s["status"] == "completed" and s["rebuilds"] >= 1
    assert s["nucleations"] >= 5
    assert s["crack_direction_deg"]["median_abs"] == pytest.approx(36.65, abs=5.0)
    e = s["energies"]
    assert e["remesh"] < 0.0 and e["radiated"] <= 0.0
    assert 0.0 < e["dissipated"] < 0.2 * e["work"]
    for f in ("cracks.csv", "nucleations.csv", "fields.pvd", "energy.csv"):
        assert (out / f).is_file()
    # the interface samples of the cracks (read from the store's forms, compiled on first use)
    rows = (out / "interfaces.csv").read_text().splitlines()
    assert len(rows) > 1 and rows[0].startswith("t,interface,length,mean_D")
    # probes read inside the tents of every solver, across the rebuilds: one row per time
    t = np.loadtxt(out / "probes.csv", delimiter=",", skiprows=1, ndmin=2)[:, 0]
    assert t[0] == 0.0 and np.all(np.diff(t) > 0) and t[-1] == pytest.approx(s["t_end"])
    assert len(s["damage_vs_radius"]["r"]) > 0
