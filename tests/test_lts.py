"""Clustered local time stepping (issue 13): one cluster is DG-RK; on graded meshes the spatial
order, the time order across cluster interfaces, energy, momentum, uniform states, a damaging
interface, nucleation, checkpoints and two ranks."""

import json

import numpy as np
import pytest
from conftest import choose_dt, deep_update, dg_problem, plane_wave_scene, rockfrac
from dolfinx import fem

from fenics_rockfrac.run import run_scene
from fenics_rockfrac.run.checkpoint import load_checkpoint
from fenics_rockfrac.scene import SceneError, validate
from fenics_rockfrac.timestepping import ExplicitRK
from fenics_rockfrac.timestepping.lts import LTSRK

GRADED = {"grading": 20.0, "grading_point": [0.3, 0.4]}
FREE_BOX = {  # as tests/test_energy.py: a Gaussian pulse reflecting off traction-free sides
    "scene": {"t_end": 0.4},
    "geometry": {"h": 0.1, **GRADED},
    "material": {"E": 1.0, "nu": 0.3, "rho": 1.0},
    "initial": {"kind": "plane-wave", "wave": "P", "angle": 20.0, "profile": "gaussian",
                "width": 0.12, "x0": [0.4, 0.45]},
    "numerics": {"degree": 2, "cfl": 0.5, "lts": True},
    "output": {"fields": False, "png": False},
}


def _run(sc, out=None, **kw):
    return run_scene(validate(sc), out, progress=False, **kw)


def _lts(sc, t_end):
    """A DG-RK method with LTS on to t_end: its integrator, the coarse step, the steps."""
    m = dg_problem(deep_update(sc, {"scene": {"t_end": t_end}}))
    dt, n = choose_dt(m, t_end)
    assert isinstance(m.rk, LTSRK) and dt == m.rk.dt
    return m, m.rk, dt, n


@pytest.mark.parametrize("mesh", ["structured", "one-cluster"])
def test_one_cluster_is_global_step_dg_rk(mesh):
    upd = ({"geometry": {"mesh": "structured", "h": 0.125}} if mesh == "structured" else
           {"geometry": {"h": 0.1, **GRADED}, "numerics": {"lts_clusters": 1}})
    runs = {lts: _run(deep_update(plane_wave_scene(scene={"t_end": 0.1},
                                                   numerics={"lts": lts}), upd))
            for lts in (False, True)}
    a, b = runs[False], runs[True]
    assert b["lts"]["clusters"] == 1 and b["dt"] == a["dt"] and b["steps"] == a["steps"]
    assert b["steps_by_method"] == {"dg-rk": b["steps"]}
    scale = np.abs(a.state).max()
    assert np.abs(b.state - a.state).max() < 1e-13 * scale
    for key in ("total", "radiated", "dissipated"):
        assert b["energies"][key] == pytest.approx(a["energies"][key], rel=1e-10, abs=1e-15)


def test_graded_mesh_has_clusters_and_lts_is_cheaper_at_equal_error():
    sc = plane_wave_scene(geometry={"h": 0.1, **GRADED}, numerics={"lts": True})
    res = _run(sc)
    glob = _run(deep_update(sc, {"numerics": {"lts": False}}))
    info = res["lts"]
    print(info, res["error_energy_rel"], glob["error_energy_rel"])
    assert info["clusters"] >= 4 and min(info["cells"]) > 0 and sum(info["cells"]) == res["cells"]
    assert info["cell_steps"] == res["steps"] * info["cell_steps_per_step"]
    assert info["cell_steps"] < 0.4 * glob["steps"] * glob["cells"]
    assert info["ideal_speedup_own"] >= info["ideal_speedup_clusters"] > 2.5
    # the clusters away from the boundary assemble nothing with DOLFINx
    assert sum(cl.forms.L is None for cl in res.method.rk.clusters) >= 2
    assert res["error_energy_rel"] == pytest.approx(glob["error_energy_rel"], rel=0.02)
    # the balance residual is the RK quadrature of the power on the coarse clusters' steps
    # (it falls 16x when the step halves): a small part of the dissipation
    assert abs(res["energies"]["balance_residual"]) < 1e-2 * res["energies"]["dissipated"]


@pytest.mark.parametrize("p", [1, 2])
def test_spatial_order_on_graded_meshes(p):
    errs = []
    for h in (0.2, 0.1, 0.05):
        res = _run(plane_wave_scene(geometry={"h": h, "grading": 10.0,
                                              "grading_point": [0.3, 0.4]},
                                    numerics={"degree": p, "cfl": 0.4, "lts": True}))
        assert res["lts"]["clusters"] >= 3
        errs.append(res["error_energy_rel"])
    e = np.array(errs)
    rates = np.log2(e[:-1] / e[1:])
    print(p, e, rates)
    assert np.all(rates >= p + 0.5), (e, rates)


def test_time_order_across_cluster_interfaces():
    """Same clusters, coarse step halved: the error against a fine global-step reference."""
    t_end = 0.1
    sc = plane_wave_scene(geometry={"h": 0.1, **GRADED}, scene={"t_end": t_end},
                          numerics={"degree": 3, "cfl": 1.0, "lts": True})
    m, lts, dt, n = _lts(sc, t_end)
    assert lts.nk >= 4
    space, system = m.space, m.system
    ng = choose_dt(dg_problem(deep_update(sc, {"numerics": {"lts": False}})), t_end)[1]
    ref = space.initial_state()
    rk = ExplicitRK(4, space.new_vector, system.rhs, stage=space.q.x)
    steps = 8 * ng
    for i in range(steps):
        rk.step(i * t_end / steps, ref, t_end / steps)
    errs = []
    for k in (1, 2, 4):
        sub = LTSRK(system, lts.level, lts.nk, dt / k, 2)
        y = space.initial_state()
        for i in range(k * n):
            sub.step(i * dt / k, y, dt / k)
        errs.append(np.sqrt(sum(space.energies(y - ref))))
    e = np.array(errs)
    rates = np.log2(e[:-1] / e[1:])
    print(e, rates)
    assert np.all(rates >= 2.0), (e, rates)


def test_energy_never_rises_without_load_and_the_balance_closes():
    res = _run(FREE_BOX)
    assert res["lts"]["clusters"] >= 4
    hist = res.history
    total = hist[:, 1] + hist[:, 2]
    assert np.all(np.diff(total) <= 1e-13 * total[0]), "energy increased"
    e = res["energies"]
    print(e)
    assert e["work"] == 0.0 and e["radiated"] == 0.0 and e["dissipated"] > 0
    assert abs(e["balance_residual"]) < 0.01 * e["dissipated"]


def test_one_step_operator_norm_in_the_energy_norm():
    """||G||_M <= 1 (largest singular value of M^1/2 G M^-1/2: no initial data gains energy
    in a coarse step) at half the limit, and the spectral radius <= 1 at the limit."""
    sc = deep_update(FREE_BOX, {"scene": {"t_end": 1.0}, "geometry": {"h": 0.25},
                                "numerics": {"degree": 1}})
    for cfl, what in ((0.5, "norm"), (1.0, "radius")):
        m, lts, dt, _ = _lts(deep_update(sc, {"numerics": {"cfl": cfl}}), 1.0)
        assert lts.nk >= 3
        N = m.space.q.x.array.size
        G = np.zeros((N, N))
        for j in range(N):
            y = np.zeros(N)
            y[j] = 1.0
            lts.step(0.0, y, dt)
            G[:, j] = y
        if what == "radius":
            rho = np.abs(np.linalg.eigvals(G)).max()
            print(cfl, "spectral radius - 1", rho - 1)
            assert rho < 1 + 1e-12
            continue
        A = fem.assemble_matrix(m.space.mass_form())
        A.scatter_reverse()
        L = np.linalg.cholesky(A.to_scipy().toarray())
        s = np.linalg.svd(L.T @ G @ np.linalg.inv(L.T), compute_uv=False)[0]
        print(cfl, "||G||_M - 1", s - 1)
        assert s < 1 + 1e-12


def test_momentum_is_conserved_to_round_off():
    m, lts, dt, n = _lts(FREE_BOX, 0.4)
    assert lts.nk >= 4
    import ufl

    space = m.space
    y = space.initial_state()
    p0 = space.momentum(y)
    v, _ = ufl.split(space.q)
    space.q.x.array[:] = y
    scale = fem.assemble_scalar(fem.form(m.domain.mat.rho * ufl.sqrt(ufl.dot(v, v)) * ufl.dx))
    drift = 0.0
    for i in range(n):
        lts.step(i * dt, y, dt)
        drift = max(drift, float(np.abs(space.momentum(y) - p0).max()))
    print(p0, drift, scale)
    assert np.abs(p0).max() > 1e-3 * scale  # the pulse carries momentum
    assert drift < 1e-13 * scale


def test_uniform_state_stays_uniform():
    sc = deep_update(FREE_BOX, {"initial": {"kind": "uniform", "v": [0.3, -0.2]}})
    m, lts, dt, n = _lts(sc, 0.1)
    y0 = m.space.initial_state()
    y = y0.copy()
    for i in range(n):
        lts.step(i * dt, y, dt)
    assert np.abs(y - y0).max() < 1e-12 * np.abs(y0).max()  # round-off, many steps


def test_cluster_forms_partition_the_global_terms():
    """Every boundary kind, a source and a user term: the clusters' restricted forms add up to
    the system's own (each boundary facet and cell in exactly one cluster)."""
    import ufl
    from fenics_rockfrac.forms.user import Extensions, Term

    from fenics_rockfrac.domain import Domain
    from fenics_rockfrac.methods.dg_rk import DGRK

    sc = validate(plane_wave_scene(
        scene={"t_end": 1.0}, geometry={"h": 0.15, **GRADED},
        boundary=[{"side": "left", "kind": "absorbing", "far_stress": [1.0, 0.5, 0.2]},
                  {"side": "top", "interval": [0.2, 0.7], "kind": "pressure", "pressure": 1.0},
                  {"side": "right", "kind": "symmetry"},
                  {"side": "bottom", "kind": "velocity", "value": [0.1, 0.2]}],
        source=[{"kind": "explosive", "x": [0.3, 0.4], "radius": 0.1, "moment": 1.0}],
        initial={"kind": "rest"}, numerics={"lts": True}))
    damping = Term("damping", lambda c: -0.3 * c.mat.rho * ufl.dot(c.v, c.w) * c.dx
                   + 0.1 * ufl.dot(c.v, c.w) * c.ds, energy="dissipation")
    m = DGRK(Domain.from_scene(sc), Extensions(terms=(damping,)))
    lts = m.rk
    assert isinstance(lts, LTSRK) and lts.nk >= 3
    system = m.system
    system.q.x.array[:] = np.random.default_rng(0).normal(size=system.q.x.array.size)
    system.set_time(0.3)
    whole = np.zeros_like(system.q.x.array)
    fem.assemble_vector(whole, system.L)
    parts = np.zeros_like(whole)
    rates = {}
    for cl in lts.clusters:
        if cl.forms.L is not None:
            fem.assemble_vector(parts, cl.forms.L)
        for k, v in system.rates(cl.forms.rates).items():
            rates[k] = rates.get(k, 0.0) + v
    assert np.abs(parts - whole).max() < 1e-12 * np.abs(whole).max()
    for k, v in system.rates().items():
        assert rates[k] == pytest.approx(v, rel=1e-12), k


BAR = {  # tests/test_interfaces.py's damaging bar, on a graded mesh
    "scene": {"t_end": 1.2e-4},
    "geometry": {"width": 0.2, "height": 0.02, "h": 0.005, "grading": 8.0,
                 "grading_point": [0.05, 0.01]},
    "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
    "interface": [{"segment": [0.1, 0.0, 0.1, 0.02], "D": 0.0, "model": "l2", "k": 0.3,
                   "strength": 2.0e6, "c0": 0.5, "tau": 2e-6, "a": 10.0}],
    "boundary": [{"side": "bottom", "kind": "symmetry"}, {"side": "top", "kind": "symmetry"},
                 {"side": "left", "kind": "velocity"},
                 {"side": "right", "kind": "traction", "value": [3.0e6, 0.0],
                  "time": {"kind": "smooth", "t_ramp": 2e-5}}],
    "numerics": {"degree": 1, "cfl": 0.8},
    "output": {"fields": False, "png": False},
}


def test_damaging_interface_under_lts():
    sc = deep_update(BAR, {"geometry": {"h": 0.01}})  # 441 cells, three clusters
    runs = {lts: _run(deep_update(sc, {"numerics": {"lts": lts}})) for lts in (False, True)}
    res, glob = runs[True], runs[False]
    assert res["lts"]["clusters"] >= 3
    D = res.method.interfaces.D.x.array
    assert D.min() >= 0.0 and D.max() <= 1.0
    s, g = res["interfaces"][0], glob["interfaces"][0]
    print(s, g)
    assert s["mean_D"] == pytest.approx(1.0) and g["mean_D"] == pytest.approx(1.0)
    assert s["fraction_separated"] == pytest.approx(g["fraction_separated"])
    e = res["energies"]
    print(e, glob["energies"])
    assert e["work"] == pytest.approx(glob["energies"]["work"], rel=1e-2)
    assert abs(e["balance_residual"]) < 1e-3 * e["work"]


def test_lts_refusals():
    with pytest.raises(SceneError, match="lts"):
        validate(plane_wave_scene(numerics={"lts": True, "kernel": "ufl"}))
    with pytest.raises(SceneError, match="local time stepping"):
        validate(plane_wave_scene(numerics={"lts": True, "method": "dg-slab"}))
    with pytest.raises(SceneError, match="grading"):
        validate(plane_wave_scene(geometry={"mesh": "structured", "grading": 4.0}))
    with pytest.raises(SceneError, match="grading_point"):
        validate(plane_wave_scene(geometry={"grading": 4.0, "grading_point": [2.0, 0.5]}))
    with pytest.raises(SceneError, match="lts_rate"):
        validate(plane_wave_scene(numerics={"lts": True, "lts_rate": 1}))


def _same_clusters(a, b):
    """The same clusters (counts exactly; the speed-ups are sums over ranks: round-off)."""
    for key, v in a.items():
        if key.startswith("ideal"):
            assert b[key] == pytest.approx(v, rel=1e-12), key
        else:
            assert b[key] == v, key


@pytest.mark.mpi
def test_two_ranks_reproduce_serial(tmp_path):
    runs = {}
    for n in (1, 2):
        out = tmp_path / f"n{n}"
        r = rockfrac("run", "graded-plane-wave", "--out", str(out), "--no-progress",
                     "--set", "scene.t_end=0.05", "--set", "output.png=false", nproc=n)
        assert r.returncode == 0, r.stderr
        runs[n] = json.loads((out / "summary.json").read_text())
    s1, s2 = runs[1], runs[2]
    assert s2["ranks"] == 2
    _same_clusters(s1["lts"], s2["lts"])
    assert s1["error_energy_rel"] == pytest.approx(s2["error_energy_rel"], rel=1e-10)
    for key, v1 in s1["energies"].items():
        if key == "balance_residual":
            assert abs(v1 - s2["energies"][key]) < 1e-10 * s1["energies"]["total"]
            continue
        assert v1 == pytest.approx(s2["energies"][key], rel=1e-10, abs=1e-300)


@pytest.mark.mpi
def test_interface_cluster_on_two_ranks_reproduces_serial(tmp_path):
    """The damaging bar under LTS on 2 ranks: the interface cluster's forms feed ghost rows
    (reverse scatter), its gap integrates across ranks, the clusters do not depend on the
    partition."""
    from fenics_rockfrac.scene import scene_to_toml

    path = tmp_path / "bar.toml"
    path.write_text(scene_to_toml(validate(deep_update(BAR, {
        "scene": {"name": "bar", "t_end": 3e-5}, "numerics": {"lts": True}}))))
    runs = {}
    for n in (1, 2):
        out = tmp_path / f"n{n}"
        r = rockfrac("run", str(path), "--out", str(out), "--no-progress", nproc=n)
        assert r.returncode == 0, r.stderr
        runs[n] = json.loads((out / "summary.json").read_text())
    s1, s2 = runs[1], runs[2]
    assert s2["ranks"] == 2 and s1["lts"]["clusters"] >= 3
    _same_clusters(s1["lts"], s2["lts"])
    for key in ("total", "work", "dissipated", "interface_dissipated"):
        assert s2["energies"][key] == pytest.approx(s1["energies"][key], rel=1e-10)
    for key in ("mean_D", "mean_gap", "fraction_separated"):
        assert s2["interfaces"][0][key] == pytest.approx(s1["interfaces"][0][key], rel=1e-9,
                                                         abs=1e-15)


P = 2.5e6
CRACKING = {  # tests/test_cracks.py's compressed rectangle, on a graded mesh
    "scene": {"t_end": 3e-6},
    "geometry": {"width": 0.08, "height": 0.16, "h": 0.02, "grading": 4.0},
    "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
    "initial": {"kind": "uniform", "sigma": [0.0, -P, 0.0]},
    "boundary": [{"side": "top", "kind": "pressure", "pressure": P},
                 {"side": "bottom", "kind": "pressure", "pressure": P}],
    "nucleation": {"enabled": True, "every": 2, "m": 4, "s0": 1e5, "s_min": 1e3,
                   "A0": 1.0, "model": "l2", "k": 0.3, "max_per_check": 3},
    "numerics": {"degree": 1, "lts": True},
    "output": {"fields": False, "png": False},
}


def test_crack_insertion_rebuilds_the_clusters_and_keeps_the_balance():
    """Cracks nucleate under LTS: every rebuild re-assigns the clusters for the same coarse
    step (the run is never re-divided), D stays in [0, 1] and the energy balance closes."""
    res = _run(CRACKING)
    half = _run(deep_update(CRACKING, {"numerics": {"cfl": 0.25}}))
    e = res["energies"]
    print(res["lts"], res["nucleations"], e, half["energies"])
    assert res["status"] == "completed" and res["nucleations"] >= 1
    assert res["lts"]["clusters"] >= 2 and res["steps_by_method"] == {"dg-rk": res["steps"]}
    assert res["steps"] == round(res["t_end"] / res["dt"])
    D = res.method.interfaces.D.x.array
    assert D.min() >= 0.0 and D.max() <= 1.0
    assert all(0.0 <= s["mean_D"] <= 1.0 for s in res["interfaces"])
    # the same budget as the global step: work in, energy kept, nothing created
    assert e["total"] <= e["initial"] + e["work"] + 1e-9 * e["initial"]
    # the balance closes to the time error: small against what the cracks dissipate, and
    # falling at least as 2^3 when the step halves (the scheme is third order across cluster
    # interfaces; measured: 20x). The two runs need not see the same crack events, the
    # residual is the sum of per-step quadrature errors either way.
    assert abs(e["balance_residual"]) < 1e-4 * e["dissipated"]
    assert half["dt"] == pytest.approx(res["dt"] / 2)
    assert abs(half["energies"]["balance_residual"]) < abs(e["balance_residual"]) / 8


@pytest.mark.parametrize("case", ["interface", "cracks"])
def test_checkpoint_resume_is_bitwise_the_uninterrupted_run(tmp_path, case):
    """Resumed from its last checkpoint, an LTS run writes the same summary, energies and
    probes as the run that went through (serial: the integrator keeps nothing between coarse
    steps but the state and the integrals, both stored exactly)."""
    sc = deep_update(BAR, {"numerics": {"lts": True}, "scene": {"t_end": 2e-5},
                           "probes": [{"name": "p", "x": [0.12, 0.01]}]})
    every = 50  # the bar: 147 coarse steps, resumed at step 100
    if case == "cracks":
        every = 7  # 27 steps, cracks from the second check on
        sc = deep_update(CRACKING, {"scene": {"t_end": 5e-6},
                                    "probes": [{"name": "p", "x": [0.04, 0.08]}]})
    ref = _run(deep_update(sc, {"output": {"checkpoint_every": every}}), tmp_path / "ref")
    data = load_checkpoint(tmp_path / "ref")
    assert 0 < data["meta"]["step"] < ref["steps"]
    if case == "cracks":
        assert data["meta"]["nucleation"]["events"]
    res = _run(deep_update(sc, {"output": {"checkpoint_every": every}}), tmp_path / "res",
               resume=data)
    a, b = dict(ref.summary), dict(res.summary)
    for s in (a, b):  # wall times (of this process's checks)
        s.pop("wall_s")
        s.pop("crack_timings", None)
    assert a == b
    assert np.array_equal(ref.state, res.state)
    for name in ("probes.csv", "energy.csv", "interfaces.csv"):
        assert (tmp_path / "ref" / name).read_text() == (tmp_path / "res" / name).read_text()


def test_ssp_rk3_clusters():
    """SSP-RK3 inside clusters (its order-2 dense output at the interfaces): the error of the
    global step, and the energy balance."""
    runs = {lts: _run(plane_wave_scene(geometry={"h": 0.1, **GRADED}, scene={"t_end": 0.15},
                                       numerics={"rk_order": 3, "lts": lts}))
            for lts in (False, True)}
    assert runs[True]["lts"]["clusters"] >= 4
    print(runs[True]["error_energy_rel"], runs[False]["error_energy_rel"])
    assert runs[True]["error_energy_rel"] == pytest.approx(runs[False]["error_energy_rel"],
                                                           rel=0.02)
    # the third-order stage quadrature of the power on the coarse clusters' steps (16x the
    # global one here) leaves a residual of the order of the tiny flux dissipation of this
    # smooth wave, still a 1e-6 fraction of the energy
    e = runs[True]["energies"]
    assert abs(e["balance_residual"]) < 1e-5 * e["initial"]


def test_numpy_reference_equals_the_fused_c_stages():
    """The NumPy backend (phase by phase on dof indices) and the C kernel (one call per inner
    stage) give the same run, with a boundary load and an interface in the clusters."""
    sc = deep_update(BAR, {"scene": {"t_end": 5e-6}, "numerics": {"lts": True}})
    runs = {k: _run(deep_update(sc, {"numerics": {"kernel": k}})) for k in ("c", "numpy")}
    a, b = runs["c"], runs["numpy"]
    assert a["lts"] == b["lts"] and a["lts"]["clusters"] >= 3
    assert np.abs(a.state - b.state).max() < 1e-11 * np.abs(a.state).max()
    for key in ("total", "work", "dissipated"):
        assert b["energies"][key] == pytest.approx(a["energies"][key], rel=1e-10)


def test_crack_points_advance_with_their_own_clusters(monkeypatch, tmp_path):
    """An interface facet is in the cluster of its finer cell, not all of them in the finest:
    the crack run's interface facets lie in several clusters, and each cluster's points
    advance (gap, slip, contact, damage) at the end of each of its own steps, with its step.
    D stays in [0, 1] and never decreases at any of those updates, and the first crack is the
    global step's (time, vertex and plane)."""
    from fenics_rockfrac.interface_set import InterfaceSet

    seen: dict = {"dts": set(), "bad": 0, "calls": 0}
    advance = InterfaceSet.advance_part

    def spy(self, dt, increment, forms):
        m = forms.points
        before = self.D.x.array[m].copy()
        advance(self, dt, increment, forms)
        after = self.D.x.array[m]
        seen["calls"] += 1
        seen["dts"].add(float(f"{dt:.12e}"))
        seen["bad"] += int(np.any(after < before) or after.min() < 0.0 or after.max() > 1.0)

    monkeypatch.setattr(InterfaceSet, "advance_part", spy)
    sc = deep_update(CRACKING, {"nucleation": {"every": 0, "interval": 3.75e-7}})  # the
    # checks at the same times under both steps (every 2 steps would not be)
    res = _run(sc, tmp_path / "lts")
    glob = _run(deep_update(sc, {"numerics": {"lts": False}}), tmp_path / "global")
    print(res["lts"], seen, res["nucleations"], glob["nucleations"])
    assert res["nucleations"] >= 1 and seen["bad"] == 0
    assert len(seen["dts"]) >= 2  # the points of two clusters, each with its own step
    first = [np.genfromtxt(r / "nucleations.csv", delimiter=",", names=True)[:1]
             for r in (tmp_path / "lts", tmp_path / "global")]
    a, b = first
    assert a["t"] == pytest.approx(b["t"], rel=1e-12)
    assert a["vertex"] == b["vertex"] and a["x"] == b["x"] and a["y"] == b["y"]
    assert abs(a["theta_deg"] - b["theta_deg"]) < 0.5
