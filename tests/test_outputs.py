"""Outputs a user can open: fields that pyvista reads back with the computed values, a final
figure that stays readable on long thin domains, every output that fits on a full disk, and
CG-Newmark's energy budget, interruption and fields (issue 15.4, 12, 17, 19)."""

import errno
import json
import math
import os
import subprocess

import numpy as np
import pytest
from conftest import deep_update, plane_wave_scene, rockfrac

from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene, validate


def _eval_at_nodes(f, grid):
    """f at every VTK cell's nodes, evaluated in that cell (serial: VTK cell k = cell k)."""
    conn = grid.cells_dict
    (ctype, cells), = conn.items()
    pts = np.asarray(grid.points)
    out = np.zeros((pts.shape[0], f.function_space.value_size))
    for k, nodes in enumerate(cells):
        out[nodes] = f.eval(pts[nodes], np.full(len(nodes), k, dtype=np.int32))
    return out


@pytest.mark.parametrize("method, degree", [("dg-rk", 2), ("cg-newmark", 2), ("dg-rk", 1)])
def test_fields_reopen_with_pyvista_with_the_computed_values(tmp_path, method, degree):
    from fenics_rockfrac.io import read_fields

    sc = validate(plane_wave_scene(geometry={"h": 0.25}, scene={"t_end": 0.1},
                                   numerics={"method": method, "degree": degree},
                                   output={"fields": True, "every": 4}))
    res = run_scene(sc, tmp_path, progress=False)
    fields = read_fields(tmp_path)
    times = [t for t, _ in fields]
    assert times[0] == 0.0 and times[-1] == pytest.approx(0.1)
    assert len(times) == res["steps"] // 4 + 1 + (res["steps"] % 4 != 0)
    grid = fields[-1][1]
    assert grid.n_cells == res["cells"]
    views = res.method.views()
    v = _eval_at_nodes(views.v, grid)
    np.testing.assert_allclose(grid.point_data["velocity"][:, :2], v, rtol=1e-12, atol=1e-14)
    assert np.all(grid.point_data["velocity"][:, 2] == 0.0)
    u = _eval_at_nodes(views.u, grid)
    assert np.abs(u).max() > 0
    np.testing.assert_allclose(grid.point_data["displacement"][:, :2], u, rtol=1e-12,
                               atol=1e-14)
    s = _eval_at_nodes(views.sigma, grid)  # (xx, xy, yx, yy) or symmetric (xx, xy, yy)
    sxx, sxy, syy = (s[:, 0], s[:, 1], s[:, 3]) if s.shape[1] == 4 else s.T
    scale = np.max(np.abs(s))
    for name, ref in (("sxx", sxx), ("syy", syy), ("sxy", sxy)):
        np.testing.assert_allclose(grid.point_data[name], ref, atol=1e-12 * scale)
    import pyvista

    whole = pyvista.read(tmp_path / "fields.pvd")  # ParaView's way: the collection itself
    assert whole.n_blocks >= 1


def _at(f, xy):
    """f at points (n, 2), each in the first cell that contains it."""
    from dolfinx import geometry

    msh = f.function_space.mesh
    pts = np.column_stack([xy, np.zeros(len(xy))])
    tree = geometry.bb_tree(msh, 2)
    cells = geometry.compute_colliding_cells(msh, geometry.compute_collisions_points(tree, pts),
                                             pts)
    return np.array([f.eval(p, cells.links(i)[:1]) for i, p in enumerate(pts)])


@pytest.mark.parametrize("method", ["dg-rk", "asdg"])
def test_displacement_is_the_time_integral_of_the_velocity(method):
    """A fully damaged crack across a 1D strip, its faces pressurised (p g(t), smooth ramp):
    behind the fronts u_x = -+ (p / Z) int_0^(t - |x - x_c| / c_d) g, and the jump of u_x
    across the crack is the crack's gap. Measured (degree 1, h = 0.05, trapezoidal rule over
    each step): u within 0.4 % of the closed form, jump 0.3 % below the gap (the face
    traces, not the Riemann velocities, are integrated), for both methods."""
    from conftest import PRESSURE as p0
    from conftest import pressurised_crack_scene
    from scipy.integrate import quad

    from fenics_rockfrac.material import Material
    from fenics_rockfrac.timefunctions import smooth_ramp

    t_end = 0.4
    sc = validate(pressurised_crack_scene(method, 0.01))
    res = run_scene(sc, None, progress=False)
    m = Material.from_young(1.0, 0.25, 1.0)
    g = smooth_ramp(0.2)
    xs = np.array([0.3, 0.45, 0.499, 0.501, 0.55, 0.8])
    u = _at(res.method.views().u, np.column_stack([xs, np.full(xs.size, 0.05)]))
    tau = t_end - np.abs(xs - 0.5) / m.c_d
    exact = np.sign(xs - 0.5) * p0 / m.Z_1 * np.array([quad(g, 0, s, points=[0.2])[0]
                                                       for s in tau])
    scale = np.abs(exact).max()
    assert np.abs(u[:, 0] - exact).max() < 0.005 * scale
    assert np.abs(u[:, 1]).max() < 1e-3 * scale
    itf = res["interfaces"]
    gap = itf[0]["mean_gap"]
    assert u[3, 0] - u[2, 0] == pytest.approx(gap, rel=0.005)


def test_fields_after_crack_rebuilds_are_on_the_new_mesh_with_the_displacement(tmp_path):
    """Frames written after a crack check rebuilt the mesh show the new mesh and its state
    (the writer moves with the mesh), and the displacement moves with the mesh too: the
    compressed block's top moves down, its bottom up, continuously through every rebuild."""
    from fenics_rockfrac.io import read_fields

    sc = load_scene("compression-rectangle", [
        "geometry.h=0.02", "scene.t_end=4e-5", "nucleation.A0=0.001", "nucleation.model=l2",
        "output.every=20", "output.png=false"])
    res = run_scene(sc, tmp_path, progress=False)
    assert res["nucleations"] > 0
    frames = read_fields(tmp_path)
    cells = [grid.n_cells for _, grid in frames]
    assert cells[-1] == res["cells"] != cells[0]  # the last frame is on the final mesh
    grid = frames[-1][1]
    u = grid.point_data["displacement"]
    y = np.asarray(grid.points)[:, 1]
    assert u[y > 0.155, 1].max() < 0 < u[y < 0.005, 1].min()
    np.testing.assert_allclose(u, np.column_stack(
        [_eval_at_nodes(res.method.views().u, grid), np.zeros(len(u))]), atol=1e-15)
    # the mean vertical displacement of the top side (its integral along the side over the
    # width; a mean over nodes would weigh the refined stretches more) grows steadily: no jump
    # at any rebuild
    def top_mean(grid):
        P, uy = np.asarray(grid.points), grid.point_data["displacement"][:, 1]
        on = P[:, 1] > 0.16 - 1e-9
        xs, inv = np.unique(np.round(P[on, 0], 12), return_inverse=True)
        u_at = np.bincount(inv, weights=uy[on]) / np.bincount(inv)  # DG: one value per x
        return np.trapezoid(u_at, xs) / (xs[-1] - xs[0])

    tops = [top_mean(grid) for _, grid in frames[1:]]
    assert np.all(np.diff(tops) < 0)


# --- 19: the final figure on long thin domains -----------------------------------------------
@pytest.mark.parametrize("W, H", [(1.0, 0.1), (0.1, 1.0), (1.0, 1.0)])
def test_final_png_keeps_a_usable_aspect(tmp_path, W, H):
    from PIL import Image

    from fenics_rockfrac.io import _save_png, state_figure

    rng = np.random.default_rng(1)
    tri = rng.random((300, 3, 2)) * [W, H]
    pts = tri.reshape(-1, 2)
    speed = rng.random(pts.shape[0])
    mean = rng.standard_normal(pts.shape[0])
    mean[:3] = 1e6  # outliers: clipped, and the colourbar says so
    fig = state_figure(pts, speed, mean, "t", segments=np.array([[0.0, 0.0, W, H]]))
    panels = [ax for ax in fig.axes if ax.get_xlabel() == "x (m)"]
    bars = [c for ax in panels for c in ax.child_axes]  # the colourbars, inset in the panels
    assert len(panels) == 2 and len(bars) == 2
    labels = [ax.get_ylabel() or ax.get_xlabel() for ax in bars]
    assert any("clipped to the 1-99 %" in lab for lab in labels)
    assert all(len(ax.lines) == 1 for ax in panels)  # the segment is drawn on both
    fig.canvas.draw()
    for ax, cb in zip(panels, bars, strict=True):
        pa, pc = ax.get_window_extent(), cb.get_window_extent()
        if W > H:  # stacked panels, horizontal colourbars as wide as the panel
            assert pc.width == pytest.approx(pa.width, rel=0.1)
        else:  # side by side, vertical colourbars as tall as the panel
            assert pc.height == pytest.approx(pa.height, rel=0.1)
        assert min(pa.width, pa.height) > 50  # pixels: never a sliver
    out = tmp_path / "final.png"
    _save_png(fig, out)
    w, h = Image.open(out).size
    assert 0.25 < w / h < 4.0 and max(w, h) <= 1500


# --- 12: a full disk ends with exit 4, keeping what fits ----------------------------------
def test_full_disk_while_writing_fields_keeps_every_other_output(tmp_path, monkeypatch,
                                                                 capsys):
    import fenics_rockfrac.io as io_mod
    from fenics_rockfrac.cli import main

    real = io_mod.vtu_text
    calls = []

    def vtu_text(*a, **k):
        calls.append(1)
        if len(calls) >= 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*a, **k)

    monkeypatch.setattr(io_mod, "vtu_text", vtu_text)
    out = tmp_path / "o"
    code = main(["run", "plane-wave", "--out", str(out), "--set", "geometry.h=0.25",
                 "--set", "scene.t_end=2e-5", "--set", "output.every=2", "--no-progress"])
    assert code == 4
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rockfrac: error: cannot write outputs: ")
    assert "No space left on device" in err[0]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"].startswith("failed: ") and "No space left" in s["status"]
    assert any(e.startswith("fields: ") for e in s["output_errors"])
    for name in ("probes.csv", "energy.csv", "final.png", "fields/fields_000001.vtu"):
        assert (out / name).is_file(), name
    assert "fields_000001.vtu" in (out / "fields.pvd").read_text()  # the collection is valid
    assert not [p for p in out.rglob(".*") if p.name != ".rockfrac.lock"]  # no temp files
    assert not (out / ".rockfrac.lock").exists()


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a small tmpfs needs root")
def test_full_real_disk_exits_4_in_one_line(tmp_path):
    small = tmp_path / "small"
    small.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(small)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        r = rockfrac("run", "plane-wave", "--out", str(small / "o"), "--set", "geometry.h=0.1",
                     "--set", "scene.t_end=4e-5", "--set", "output.every=1", "--no-progress")
        assert r.returncode == 4, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "cannot write outputs" in lines[0] and "No space" in lines[0]
        left = [p.name for p in (small / "o").rglob("*") if p.name.startswith(".")]
        assert left == [], left  # no temporary file, and the lock is gone
        if (small / "o" / "summary.json").exists():  # what was written is complete
            json.loads((small / "o" / "summary.json").read_text())
    finally:
        subprocess.run(["umount", str(small)], check=False)


# --- 4: CG-Newmark's budget, interruption and fields ----------------------------------------
def _cg(scheme, **upd):
    return validate(plane_wave_scene(geometry={"h": 0.1}, **deep_update({"numerics": {
        "method": "cg-newmark", "degree": 2, "time_scheme": scheme, "cfl": 0.5}}, upd)))


def test_cg_newmark_budget_closes_with_exact_boundaries():
    res = run_scene(_cg("newmark"), None, progress=False)
    e = res["energies"]
    assert e["radiated"] != 0.0  # the plane wave crosses the exact boundaries
    assert abs(e["balance_residual"]) < 1e-12 * e["initial"]
    assert abs(e["dissipated"]) < 1e-12 * e["initial"]
    h = res.history  # t, kinetic, strain, work, radiated, dissipated at every step
    resid = h[:, 1] + h[:, 2] - h[0, 1] - h[0, 2] - h[:, 3] - h[:, 4] + h[:, 5]
    assert np.max(np.abs(resid)) < 1e-12 * e["initial"]
    res = run_scene(_cg("generalized-alpha", numerics={"rho_inf": 0.5}), None, progress=False)
    d = res.history[:, 5]
    assert np.all(d >= -1e-12 * res["energies"]["initial"]) and d[-1] > 0


LOADED = {"scene": {"t_end": 0.6},
          "geometry": {"h": 0.1},
          "material": {"E": 1.0, "nu": 0.3, "rho": 1.0},
          "boundary": [{"side": "top", "interval": [0.3, 0.6], "kind": "pressure",
                        "pressure": 0.1, "time": {"kind": "ramp", "t_ramp": 0.1}},
                       {"side": "bottom", "kind": "absorbing"},
                       {"side": "left", "kind": "velocity", "value": [0.01, 0.0],
                        "time": {"kind": "ricker", "f0": 4.0, "t0": 0.25}}],
          "source": [{"kind": "explosive", "x": [0.5, 0.5], "radius": 0.08, "moment": 0.01,
                      "time": {"kind": "ricker", "f0": 4.0, "t0": 0.25}}],
          "numerics": {"method": "cg-newmark", "degree": 2},
          "output": {"fields": False, "png": False}}


@pytest.mark.parametrize("rho_inf", [0.0, 0.8])
def test_cg_newmark_with_loads_books_them_and_generalized_alpha_runs(rho_inf):
    """Loads, a dashpot, a velocity part and a source: average acceleration closes the budget
    to round-off; generalised-alpha (whose first step from rest overshoots the load's work by
    its own scheme, 1.6 % at rho_inf = 0.8, 44 % at 0) is no longer stopped at step 1 by the
    health check, and its dissipation (no identity in E: the scheme's forces times du, minus
    dE) stays a small part of the work."""
    res = run_scene(validate(LOADED), None, progress=False)
    e = res["energies"]
    assert e["work"] > 0 and e["radiated"] < 0
    assert abs(e["balance_residual"]) < 1e-12 * e["work"]
    sc = deep_update(LOADED, {"numerics": {"time_scheme": "generalized-alpha",
                                           "rho_inf": rho_inf}})
    res = run_scene(validate(sc), None, progress=False)
    e = res["energies"]
    assert res["status"] == "completed" and e["dissipated"] > -0.01 * e["work"]


def test_cg_newmark_interrupted_writes_every_output(tmp_path, monkeypatch):
    from fenics_rockfrac.methods.cg_newmark import CGNewmark

    real = CGNewmark.step
    done = []

    def step(self, t, dt):
        if len(done) == 3:
            raise KeyboardInterrupt
        done.append(t)
        real(self, t, dt)

    monkeypatch.setattr(CGNewmark, "step", step)
    sc = _cg("newmark", output={"fields": True, "png": True})
    with pytest.raises(KeyboardInterrupt):
        run_scene(sc, tmp_path, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["steps"] == 3
    assert np.loadtxt(tmp_path / "energy.csv", delimiter=",", skiprows=1).shape[0] == 4
    for name in ("probes.csv", "final.png", "fields.pvd"):
        assert (tmp_path / name).is_file(), name


# --- 5: uniform states, and the far stress of an absorbing boundary ------------------------
@pytest.mark.parametrize("method", ["dg-rk", "cg-newmark", "dg-slab"])
def test_uniform_state_at_rest_runs(method):
    sc = validate({"scene": {"t_end": 1e-5}, "geometry": {"h": 0.5},
                   "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
                   "initial": {"kind": "uniform", "v": [0.0, 0.0], "sigma": [0.0, 0.0, 0.0]},
                   "numerics": {"method": method, "degree": 1},
                   "output": {"fields": False, "png": False}})
    res = run_scene(sc, None, progress=False)
    assert res["status"] == "completed" and res["energies"]["total"] == 0.0


@pytest.mark.parametrize("method", ["dg-rk", "asdg"])
def test_far_stress_is_a_load_not_radiation(method):
    """The wellbore under in-situ stress: the outer boundary absorbs against (s_far, v = 0).
    Before the wave arrives only DG's exponentially small precursor reaches the outer
    boundary; s_far . v there is the work of the static far traction (booked as work), the
    rest, -Z |v*|^2, is radiated: never positive. Booked whole as radiated, the precursor
    showed up as +-0.3 J of 'radiation' before any wave arrived. aSDG books its tents'
    far-field flux the same way."""
    sc = load_scene("wellbore-blast", ["nucleation.enabled=false", "output.fields=false",
                                       "output.png=false", "scene.t_end=4.5e-5",
                                       f"numerics.method={method}"])
    # the outer radius of the full scene (5.75e-5 s): the front arrives there at about 44 us
    sc = validate(deep_update(sc.to_dict(), {"geometry": {"outer_radius": 0.15 + 0.171 +
                                                          0.04}}))
    res = run_scene(sc, None, progress=False)
    rad = res.history[:, 4]
    assert np.all(np.diff(rad) <= 1e-300)  # an absorbing boundary only takes energy out
    e = res["energies"]
    assert -1e-9 * e["work"] < e["radiated"] <= 0.0


@pytest.mark.parametrize("method", ["cg-newmark"])
def test_far_stress_of_methods_without_it_is_refused(method):
    from fenics_rockfrac.scene import SceneError

    with pytest.raises(SceneError, match=f"'{method}' does not support an absorbing "
                                         "boundary's far_stress"):
        load_scene("wellbore-blast", ["nucleation.enabled=false", "initial.kind=rest",
                                      f"numerics.method={method}"])
    with pytest.raises(SceneError, match=r"boundary\[0\].far_stress = .* only an 'absorbing'"):
        load_scene("wellbore-blast", ["boundary.0.far_stress=[1.0, 1.0, 0.0]"])


def test_a_scene_runs_on_a_given_mesh():
    """run_scene(mesh=...): the plane-wave scene on a structured mesh made from arrays (not by
    the scene's geometry) finds its sides by position, and gives the error of the scene's own
    structured mesh of the same triangles (to round-off; 2.4 % at p = 2, 8 x 8 squares)."""
    from mpi4py import MPI

    from fenics_rockfrac.cracks.mirror import build_mesh

    n = 8
    xs = np.linspace(0.0, 1.0, n + 1)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel()])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = (idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(),
                  idx[:-1, 1:].ravel())
    cells = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    sc = load_scene("plane-wave", ["output.fields=false", "output.png=false",
                                   "numerics.degree=2", f"geometry.h={1 / n}",
                                   "geometry.mesh=structured"])
    given = run_scene(sc, None, progress=False, mesh=build_mesh(MPI.COMM_WORLD, x, cells))
    own = run_scene(sc, None, progress=False)
    assert given["cells"] == own["cells"] == 2 * n * n
    assert given["error_energy_rel"] == pytest.approx(own["error_energy_rel"], rel=1e-9)
    assert given["error_energy_rel"] == pytest.approx(0.0243, abs=5e-4)


# --- issue 19.3: interfaces.csv sampled, in long format ----------------------------------------
def _csv(path):
    """Header and rows (2D) of a CSV the recorder wrote."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def _crack_run(tmp_path, name, **changes):
    """A tiny crack run (test_cracks' weak compressed rectangle) written to tmp_path / name."""
    from test_cracks import _scene

    from fenics_rockfrac.scene import scene_with

    sc = _scene("mc", t_end=4e-6, seed=1)
    sc = scene_with(sc, {f"nucleation.{k}" if k != "interface_interval" else
                         "output.interface_interval": v for k, v in changes.items()})
    out = tmp_path / name
    return run_scene(sc, out, progress=False), out


def test_interfaces_csv_of_crack_runs_is_long_bounded_by_its_sampling_and_matches_the_end(
        tmp_path):
    """Two crack runs with different crack counts: interfaces.csv has one fixed header (t,
    interface, quantities), at most (t_end / interval + 2) samples x interfaces rows (a row at
    most 10 numbers of 24 characters), samples at the first step past each multiple of
    output.interface_interval and at t_end, and its last sample is the end state: length, mean
    D and mean gap of every crack as in summary.json, mean D as cracks.csv's length-weighted
    segment D."""
    from fenics_rockfrac.diagnostics import InterfaceLog

    every = 1e-6
    runs = [_crack_run(tmp_path, f"n{m}", max_per_check=m, interface_interval=every)
            for m in (1, 4)]
    counts = [len(res["interfaces"]) for res, _ in runs]
    assert counts[0] < counts[1]
    headers = []
    for res, out in runs:
        header, rows = _csv(out / "interfaces.csv")
        headers.append(header)
        assert header == list(InterfaceLog.header)
        n_itf = len(res["interfaces"])
        t_end = res["t_end"]
        samples = math.floor(t_end / every) + 2
        assert len(rows) <= samples * n_itf
        assert (out / "interfaces.csv").stat().st_size <= (samples * n_itf + 1) * 10 * 25
        # the sampled times: the first step at or past each multiple, and t_end
        steps = np.loadtxt(out / "energy.csv", delimiter=",", skiprows=1)[:, 0]
        times = np.unique(rows[:, 0])
        want = [steps[np.argmax(steps >= k * every - 1e-9 * every)]
                for k in range(1, math.floor(t_end / every + 1e-9) + 1)]
        want = [t for t in want if t >= times[0]] + [t_end]  # from the first crack on
        np.testing.assert_array_equal(times, np.unique(want))
        last = rows[rows[:, 0] == t_end]
        assert np.array_equal(last[:, 1], np.arange(n_itf))  # every crack, in order
        col = {c: i for i, c in enumerate(header)}
        for i, s in enumerate(res["interfaces"]):
            for q in ("length", "mean_D", "mean_gap"):
                assert last[i, col[q]] == pytest.approx(s[q], rel=1e-12, abs=1e-300), (i, q)
        cheader, seg = _csv(out / "cracks.csv")
        cc = {c: i for i, c in enumerate(cheader)}
        for k in range(n_itf):  # no scene interfaces: crack k is interface k
            m = seg[:, cc["crack"]] == k
            L = seg[m, cc["length"]]
            assert last[k, col["mean_D"]] == pytest.approx(
                (L * seg[m, cc["D"]]).sum() / L.sum(), rel=1e-9, abs=1e-12)
    assert headers[0] == headers[1]


def test_asdg_crack_run_writes_the_same_long_format(tmp_path):
    """aSDG samples its interface store at the flat fronts (its forms compiled on each new
    mesh's first sample): the same header, the same bound, the end state at t_end."""
    from test_asdg_cracks import _asdg

    from fenics_rockfrac.diagnostics import InterfaceLog
    from fenics_rockfrac.scene import scene_with

    every = 1e-6
    sc = scene_with(_asdg("mc", t_end=4e-6, seed=1, max_per_check=2),
                    {"output.interface_interval": every})
    res = run_scene(sc, tmp_path, progress=False)
    assert res["rebuilds"] >= 2
    header, rows = _csv(tmp_path / "interfaces.csv")
    assert header == list(InterfaceLog.header)
    n_itf = len(res["interfaces"])
    assert len(rows) <= (math.floor(res["t_end"] / every) + 2) * n_itf
    last = rows[rows[:, 0] == res["t_end"]]
    assert np.array_equal(last[:, 1], np.arange(n_itf))
    for i, s in enumerate(res["interfaces"]):
        assert last[i, 2] == pytest.approx(s["length"], rel=1e-12)
        assert last[i, 3] == pytest.approx(s["mean_D"], rel=1e-12, abs=1e-15)


def test_interface_samples_are_a_subset_of_every_steps_and_follow_probe_every(tmp_path):
    """Sampling is passive: a run sampled every 1 us holds exactly (bitwise) the rows of the
    same run sampled at every step, at its times; without an interval the samples are taken
    with the probes (output.probe_every), t = 0 and t_end included."""
    full, _ = _crack_run(tmp_path, "full", max_per_check=2)
    thin, out = _crack_run(tmp_path, "thin", max_per_check=2, interface_interval=1e-6)
    a, b = full.interface_log.array(), thin.interface_log.array()
    assert 0 < len(b) < len(a)
    assert full["steps"] == thin["steps"] and full["interfaces"] == thin["interfaces"]
    keep = np.isin(a[:, 0], b[:, 0])
    np.testing.assert_array_equal(a[keep], b)
    assert len(np.unique(a[:, 0])) == full["steps"] - np.argmax(
        full.history[:, 0] >= a[0, 0]) + 1  # every step from the first crack on

    from test_interfaces import BAR

    sc = validate(deep_update(BAR, {"scene": {"t_end": 2e-5}, "geometry": {"h": 0.01},
                                    "output": {"probe_every": 7}}))
    res = run_scene(sc, tmp_path / "bar", progress=False)
    _, rows = _csv(tmp_path / "bar" / "interfaces.csv")
    _, probes = _csv(tmp_path / "bar" / "probes.csv")
    np.testing.assert_array_equal(rows[:, 0], probes[:, 0])  # one interface: a row per time
    assert rows[0, 0] == 0.0 and rows[-1, 0] == res["t_end"]
    assert len(rows) == res["steps"] // 7 + 1 + (res["steps"] % 7 != 0)


def test_interface_interval_is_in_the_schema_with_its_range():
    from fenics_rockfrac.scene import SceneError
    from fenics_rockfrac.scene.jsonschema import json_schema

    prop = json_schema()["properties"]["output"]["properties"]["interface_interval"]
    assert prop["minimum"] == 0 and "simulated time" in prop["description"]
    with pytest.raises(SceneError, match=r"output.interface_interval = -1"):
        load_scene("bar-impact", ["output.interface_interval=-1"])
