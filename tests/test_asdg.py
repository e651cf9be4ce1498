"""aSDG: element kernels, plane-wave orders, energy, uniform states, order independence, CLI."""

import json

import numpy as np
import pytest
import test_energy
import test_interfaces
from conftest import deep_update, dg_problem, plane_wave_scene, rockfrac

from fenics_rockfrac.asdg.kernels import ElementKernels
from fenics_rockfrac.asdg.solver import ASDGSolver
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import SceneError, validate

HS = (0.2, 0.1, 0.05)
ROUND_OFF = 1e-12  # relative: ~4500 eps, far below any discretisation error here (>= 1e-4)


def _scene(**upd):
    base = plane_wave_scene(geometry={"mesh": "structured"},
                            numerics={"method": "asdg", "cfl": 0.9})
    return validate(deep_update(base, upd))


@pytest.mark.parametrize("p", [1, 2])
def test_kernels_satisfy_the_divergence_theorem(p):
    """int_K W.(A0 U_t + A_i U_xi) with W = U is half the boundary flux of U.F_N(U).

    So K + K^T = sum over the four facets of the (symmetric) front matrices, on any tetrahedron:
    the volume and facet kernels check each other.
    """
    k = ElementKernels(p)
    rng = np.random.default_rng(1)
    X = rng.uniform(size=(3, 4, 3))
    const = np.tile([2.0, 1.3, 0.7, 2.0, 1.3, 0.7, 0.0, 1.0], (3, 1))
    K = k.tabulate("volume", X, const)
    B = sum(k.tabulate("front", X, const, np.full(3, f)) for f in range(4))
    assert np.allclose(B, np.transpose(B, (0, 2, 1)), atol=1e-12 * np.abs(B).max())
    assert np.allclose(K + np.transpose(K, (0, 2, 1)), B, atol=1e-12 * np.abs(B).max())


@pytest.mark.parametrize("wave", ["P", "S"])
@pytest.mark.parametrize("p", [1, 2])
def test_plane_wave_order(p, wave):
    errs = []
    for h in HS:
        res = run_scene(_scene(geometry={"h": h}, initial={"wave": wave},
                              numerics={"degree": p, "dt": 0.25}), None, progress=False)
        assert res["t"] == res["t_end"]
        errs.append(res["error_energy_rel"])
    e = np.array(errs)
    rates = np.log2(e[:-1] / e[1:])
    print(p, wave, e, rates)
    assert np.all(rates >= p + 0.5), (e, rates)


# the DG-RK energy test's free box (test_energy.py), coarser, as an aSDG run
FREE_BOX = deep_update(test_energy.FREE_BOX, {
    "geometry": {"h": 0.125}, "boundary": [],
    "numerics": {"degree": 2, "method": "asdg", "cfl": 0.9, "dt": 0.05}})


@pytest.mark.parametrize("sides", ["free", "symmetry+absorbing"])
def test_energy_never_increases_without_load(sides):
    sc = dict(FREE_BOX)
    if sides != "free":
        sc = deep_update(FREE_BOX, {"boundary": [
            {"side": "left", "kind": "symmetry"}, {"side": "bottom", "kind": "symmetry"},
            {"side": "right", "kind": "absorbing"}]})  # top: free
    res = run_scene(validate(sc), None, progress=False)
    hist = res.history
    total = hist[:, 1] + hist[:, 2]
    assert hist.shape[0] == 13
    assert np.all(np.diff(total) <= 1e-13 * total[0]), np.diff(total)
    assert total[-1] < total[0]
    if sides == "free":  # the upwind loss: present, but the pulse is still there
        assert total[-1] > 0.5 * total[0]
        assert np.all(hist[:, 4] == 0.0)
    else:  # the pulse leaves through the absorbing side: radiated, not dissipated
        assert hist[-1, 4] < -0.3 * total[0]
    # what the boundary fluxes do not explain is the upwind dissipation: >= 0, never decreasing
    assert np.all(np.diff(hist[:, 5]) >= -1e-13 * total[0])
    assert 0 < hist[-1, 5] < 0.2 * total[0]


def test_uniform_state_preserved_to_round_off():
    """A constant (v, sigma) solves the system: with itself as exterior state it stays."""
    U0 = np.array([0.3, -0.2, 1.0, -0.5, 0.7])
    pb = dg_problem(_scene(geometry={"h": 0.25, "mesh": "unstructured"},
                               numerics={"degree": 2}))
    s = ASDGSolver(pb.space, exterior=lambda x, t: np.repeat(U0[:, None], x.shape[1], axis=1))
    s.trace[:] = U0
    s.advance(0.4)
    assert s.pitcher.tents > 2 * s.x.shape[0]
    # round-off: a point's history crosses ~10 tents, each a dense LU solve (~300 unknowns)
    assert np.abs(s.trace - U0).max() < ROUND_OFF * np.abs(U0).max()


def test_rigid_motion_with_free_sides_preserved():
    sc = deep_update(FREE_BOX, {"initial": {"kind": "uniform", "v": [0.4, -0.1],
                                            "sigma": [0.0, 0.0, 0.0]},
                                "scene": {"t_end": 0.3}, "numerics": {"degree": 1}})
    res = run_scene(validate(sc), None, progress=False)
    s = res.method.solver
    expect = np.array([0.4, -0.1, 0.0, 0.0, 0.0])
    assert np.abs(s.trace - expect).max() < ROUND_OFF * 0.4


def test_result_independent_of_tent_order():
    sc = _scene(geometry={"h": 0.2, "mesh": "unstructured"}, numerics={"degree": 2})
    pb = dg_problem(sc)
    runs = []
    for mode, seed in (("batched", None), ("batched", 5), ("sequential", 7)):
        s = ASDGSolver(pb.space, safety=0.9)
        s.advance(0.15, mode=mode, rng=None if seed is None else np.random.default_rng(seed))
        runs.append(s.trace.copy())
    scale = np.abs(runs[0]).max()
    for r in runs[1:]:
        assert np.abs(r - runs[0]).max() <= 1e-13 * scale


def test_bad_input_gets_one_line_errors():
    with pytest.raises(SceneError, match="fraction of the causal front slope"):
        _scene(numerics={"cfl": 1.0})
    with pytest.raises(SceneError, match="'asdg' does not support checkpoints"):
        _scene(output={"checkpoint_every": 10})
    pb = dg_problem(_scene())
    with pytest.raises(ValueError, match="mode"):
        ASDGSolver(pb.space).advance(0.1, mode="fast")


def test_cli_run_writes_outputs(tmp_out):
    r = rockfrac("run", "plane-wave", "--out", str(tmp_out), "--set", "numerics.method=asdg",
                 "--set", "numerics.cfl=0.9", "--set", "geometry.h=0.25",
                 "--set", "scene.t_end=2e-5", "--no-progress")
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_out / "summary.json").read_text())
    assert summary["method"] == "asdg" and summary["status"] == "completed"
    assert summary["t"] == summary["t_end"] and summary["tents"] > 0
    rows = (tmp_out / "energy.csv").read_text().splitlines()
    assert len(rows) == summary["steps"] + 2  # header, t = 0, every flat front
    # probes: read inside the tents at times of their own, at least every flat front
    t = np.loadtxt(tmp_out / "probes.csv", delimiter=",", skiprows=1, ndmin=2)[:, 0]
    assert t[0] == 0.0 and t[-1] == pytest.approx(summary["t_end"])
    assert t.size >= summary["steps"] + 1 and np.allclose(np.diff(t), t[1])
    bad = rockfrac("run", "plane-wave", "--out", str(tmp_out / "bad"), "--set",
                   "numerics.method=asdg", "--set", "numerics.cfl=1.5", "--no-progress")
    assert bad.returncode == 2
    assert bad.stderr.strip().count("\n") == 0 and "causal front slope" in bad.stderr


def _crossing(t, y, level):
    """First time after the start at which y rises through ``level`` (linear interpolation)."""
    i = int(np.flatnonzero((y[:-1] < level) & (y[1:] >= level))[0])
    return t[i] + (level - y[i]) * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def test_bar_impact_with_a_d1_interface_matches_the_closed_form():
    """Two blocks closing at 2 v0 on a D = 1 interface: contact stress -Z v0 for 2 L / c_d, then
    separation with exchanged velocities (the closed form of the interface-model issue)."""
    from fenics_rockfrac.material import Material
    from fenics_rockfrac.scene import load_scene

    sc = load_scene("bar-impact", ["numerics.method='asdg'", "numerics.degree=1",
                                   "numerics.cfl=0.9", "numerics.dt=2.5e-7",
                                   "output.png=false", "output.fields=false"])
    res = run_scene(sc, None, progress=False)
    m = Material.from_young(65e9, 0.27, 2600.0)
    L, v0, Z = 0.1, 1.0, m.Z_1
    pr = res.probes
    t = np.array(pr.times)
    sxx = pr.series("left-face", "sxx")  # 0.5 mm left of the interface
    assert res.method.solver.mode_unconverged == 0
    in_contact = (t > 0.2 * L / m.c_d) & (t < 1.8 * L / m.c_d)
    assert np.all(np.abs(sxx[in_contact] / (-Z * v0) - 1) < 0.02)
    # the release from the free end x = 0 passes the probe at (L + x_probe) / c_d: contact
    # holds until it reaches the interface at 2 L / c_d
    x_probe = 0.0995
    assert _crossing(t, sxx, -0.5 * Z * v0) == pytest.approx((L + x_probe) / m.c_d, rel=0.02)
    assert pr.series("left-face", "vx")[-1] == pytest.approx(-v0, rel=0.02)
    assert pr.series("right-face", "vx")[-1] == pytest.approx(v0, rel=0.02)
    e = res["energies"]
    assert 0 < e["dissipated"] < 0.06 * e["initial"]  # upwind loss at the fronts, p = 1
    # the gap: closed (round-off) in contact, then opening at 2 v0
    g = _gaps(res)
    contact = g[:, 0] < 1.8 * L / m.c_d
    assert np.abs(g[contact, 1:4]).max() < 1e-9 * v0 * 2 * L / m.c_d
    late = g[:, 0] > 2.3 * L / m.c_d
    rate = np.polyfit(g[late, 0], g[late, 2], 1)[0]
    assert rate == pytest.approx(2 * v0, rel=0.02)
    assert g[-1, 1] == pytest.approx(g[-1, 3], rel=1e-3)  # uniform along the interface


def test_pressure_front_resolved_and_converging():
    """The speed-accuracy study's pressure front (pressure top, symmetry sides, absorbing
    bottom): the error against the exact 1D front falls with h, without ringing."""
    from mpi4py import MPI

    from fenics_rockfrac.study import run_front

    num = {"method": "asdg", "degree": 1, "cfl": 0.9}
    coarse = run_front(num, 0.01, MPI.COMM_WORLD)
    fine = run_front(num, 0.005, MPI.COMM_WORLD)
    assert fine["error"] < 0.7 * coarse["error"]
    assert 0.0 <= fine["overshoot"] < 0.05


def test_velocity_driven_bar_carries_minus_z_v0():
    """A velocity V0 pushed into a 1D strip (symmetry top and bottom) sends sigma_xx = -Z V0."""
    from fenics_rockfrac.material import Material

    sc = validate({
        "scene": {"name": "push", "t_end": 0.5},
        "geometry": {"width": 1.0, "height": 0.1, "h": 0.05, "mesh": "structured"},
        "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
        "boundary": [{"side": "left", "kind": "velocity", "value": [0.01, 0.0]},
                     {"side": "bottom", "kind": "symmetry"}, {"side": "top", "kind": "symmetry"},
                     {"side": "right", "kind": "absorbing"}],
        "numerics": {"method": "asdg", "degree": 1, "cfl": 0.9, "dt": 0.5},
        "probes": [{"name": "behind", "x": [0.2, 0.05]}, {"name": "ahead", "x": [0.9, 0.05]}],
        "output": {"fields": False, "png": False},
    })
    res = run_scene(sc, None, progress=False)
    m = Material.from_young(1.0, 0.25, 1.0)
    pr = res.probes
    assert pr.series("behind", "sxx")[-1] == pytest.approx(-m.Z_1 * 0.01, rel=0.02)
    assert pr.series("behind", "vx")[-1] == pytest.approx(0.01, rel=0.02)
    assert abs(pr.series("ahead", "sxx")[-1]) < 1e-3 * m.Z_1 * 0.01  # the front is at 0.55
    # the piston's work: traction Z V0 times V0 over the side (height 0.1) for t = 0.5
    e = res["energies"]
    assert e["work"] == pytest.approx(m.Z_1 * 0.01**2 * 0.1 * 0.5, rel=0.01)
    assert e["total"] == pytest.approx(e["work"], rel=0.05)  # less the front's upwind loss
    assert e["radiated"] == pytest.approx(0.0, abs=1e-9 * e["work"])  # nothing reached x = 1


def _gaps(res):
    """Columns t, min, mean, max gap and mean D of interface 0's samples (interfaces.csv)."""
    log = res.interface_log
    return np.column_stack([log.series(0, "mean_D")[0]] + [
        log.series(0, q)[1] for q in ("min_gap", "mean_gap", "max_gap", "mean_D")])


# the DG-RK damage-onset bar (test_interfaces.py), coarser, as an aSDG run
BAR = deep_update(test_interfaces.BAR, {
    "geometry": {"h": 0.01},
    "numerics": {"method": "asdg", "degree": 1, "cfl": 0.9, "dt": 2e-6}})



def test_damage_stays_zero_below_threshold_and_breaks_above():
    """A pulled bar, fixed at the left, bonded interface (D = 0) in the middle: 0.4 MPa,
    doubled at the fixed end, stays below s_lo = c0 s_bar = 1 MPa (no damage); 3 MPa breaks
    the interface (D rises monotonically to 1, then it opens)."""
    # the doubled stress is back at the interface from 54 us and fully there by 74 us
    res = run_scene(validate(deep_update(BAR, {"scene": {"t_end": 8e-5}})), None, progress=False)
    assert res["interfaces"][0]["mean_D"] == 0.0
    strong = deep_update(BAR, {"boundary": BAR["boundary"][:3] + [
        {"side": "right", "kind": "traction", "value": [3.0e6, 0.0],
         "time": {"kind": "smooth", "t_ramp": 2e-5}}],
        "scene": {"t_end": 4e-5}, "numerics": {"dt": 2.5e-7}})
    res = run_scene(validate(strong), None, progress=False)
    g = _gaps(res)
    assert np.all(np.diff(g[:, 4]) >= 0)
    assert g[-1, 4] == pytest.approx(1.0)
    assert g[-1, 1] > 0  # open everywhere at the end
    # onset: the incoming s_xx = 3 MPa (1 - cos(pi t'/t_r)) / 2, t' = t - 0.1 / c_d, reaches
    # s_lo = 1 MPa at t' = t_r acos(1/3) / pi (bonded, D = 0: no reflection before that)
    from fenics_rockfrac.material import Material

    c_d = Material.from_young(65e9, 0.27, 2600.0).c_d
    onset = 0.1 / c_d + 2e-5 * np.arccos(1 / 3) / np.pi
    assert g[np.argmax(g[:, 4] > 0), 0] == pytest.approx(onset, rel=0.02)


@pytest.mark.parametrize("method", ["asdg", "dg-rk"])
def test_pressurised_crack_opens_as_the_closed_form(method):
    """A fully damaged crack (D = 1) across a 1D strip, its faces under a pressure p g(t)
    (smooth ramp): each face sends sigma_xx = -p g(t - |x - x_c|/c_d), v = -+ p g / Z into its
    side, the crack opens by 2 p int g dt / Z and the pressure does the work
    2 p^2 int g^2 dt / Z per unit length. Measured at degree 1, h = 0.05: gap and work within
    2e-5 of the closed forms for both methods, seismograms within 2 % of the peak."""
    from conftest import CRACK_STRIP_H as H
    from conftest import PRESSURE as p0
    from conftest import pressurised_crack_scene
    from scipy.integrate import quad

    from fenics_rockfrac.material import Material
    from fenics_rockfrac.timefunctions import smooth_ramp

    t_ramp, t_end = 0.2, 0.4
    sc = validate(pressurised_crack_scene(method, 0.02, probes=[
        {"name": "left", "x": [0.3, 0.05]}, {"name": "right", "x": [0.8, 0.05]}],
        output={"probe_every": 1}))
    res = run_scene(sc, None, progress=False)
    m = Material.from_young(1.0, 0.25, 1.0)
    g = smooth_ramp(t_ramp)
    int_g = quad(g, 0, t_end, points=[t_ramp])[0]
    int_g2 = quad(lambda t: g(t) ** 2, 0, t_end, points=[t_ramp])[0]
    itf = res["interfaces"]
    gap = itf[0]["mean_gap"]
    assert gap == pytest.approx(2 * p0 * int_g / m.Z_1, rel=1e-4)
    e = res["energies"]
    assert e["work"] == pytest.approx(2 * p0**2 * int_g2 / m.Z_1 * H, rel=1e-4)
    assert 0 <= e["dissipated"] < 0.01 * e["work"]
    assert abs(e["balance_residual"]) < 1e-6 * e["work"]
    t = np.asarray(res.probes.times)
    gv = np.vectorize(g)
    for name, x, sign in (("left", 0.3, -1.0), ("right", 0.8, 1.0)):
        tau = np.maximum(t - abs(x - 0.5) / m.c_d, 0.0)
        assert np.abs(res.probes.series(name, "vx") - sign * p0 * gv(tau) / m.Z_1).max() \
            < 0.03 * p0 / m.Z_1
        assert np.abs(res.probes.series(name, "sxx") + p0 * gv(tau)).max() < 0.03 * p0
