"""DG-slab and CG-Newmark: orders, stability at the extremes, energy, agreement with DG-RK."""

import numpy as np
import pytest
from conftest import deep_update, dg_problem, plane_wave_scene

from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import SceneError, validate
from fenics_rockfrac.timestepping import ExplicitRK
from fenics_rockfrac.timestepping.slab import DGSlab, time_basis


def test_time_basis_integrates_exactly():
    for q in range(4):
        tb = time_basis(q)
        assert tb["nodes"][-1] == 1.0
        np.testing.assert_allclose(tb["B"].sum(), 1.0)  # sum of all int psi_i phi_j = int 1
        # A applied to the coefficients of a constant in time: only the jump term, psi(0)
        np.testing.assert_allclose(tb["A"] @ np.ones(q + 1), tb["psi0"], atol=1e-13)


@pytest.mark.parametrize("q", [1, 2])
def test_slab_temporal_order_at_slab_ends(q):
    """Error at the final slab end against the same space integrated by RK4 at dt/64."""
    sc = validate(plane_wave_scene(geometry={"h": 0.2}, scene={"t_end": 0.4},
                                   numerics={"degree": 2, "method": "dg-slab", "q": q}))
    pb = dg_problem(sc)
    T = 0.4
    y0 = pb.space.initial_state()
    ref = y0.copy()
    rk = ExplicitRK(4, pb.space.new_vector, pb.system.rhs)
    n_ref = int(np.ceil(T / (0.2 * pb.dt_limit)))
    for i in range(n_ref):
        rk.step(i * T / n_ref, ref, T / n_ref)
    errs = []
    for n in (4, 8, 16):
        y = y0.copy()
        slab = DGSlab(pb.system, q)
        for i in range(n):
            slab.step(i * T / n, y, T / n)
        errs.append(np.sqrt(sum(pb.space.energies(y - ref))))
    e = np.array(errs)
    rates = np.log2(e[:-1] / e[1:])
    print(f"dG({q}) observed temporal orders at slab ends: {rates}")
    assert np.all(rates >= q + 1)


def _box(**upd):
    base = {
        "scene": {"t_end": 0.6},
        "geometry": {"h": 0.2},
        "material": {"E": 1.0, "nu": 0.3, "rho": 1.0},
        "initial": {"kind": "plane-wave", "profile": "gaussian", "width": 0.15,
                    "x0": [0.5, 0.5], "angle": 30.0},
        "numerics": {"degree": 2},
        "output": {"fields": False, "png": False},
    }
    return validate(deep_update(base, upd))


def _never_gains_energy(res):
    h = res.history
    total = h[:, 1] + h[:, 2]
    bound = total[0] + np.maximum.accumulate(np.abs(h[:, 3])) + 1e-12 * total[0]
    return bool(np.all(total <= bound)) and np.all(np.isfinite(total))


def test_slab_cfl10_is_stable_and_rk_refuses_it():
    res = run_scene(_box(numerics={"method": "dg-slab", "q": 1, "cfl": 10.0},
                         scene={"t_end": 3.0}), None, progress=False)
    h = res.history
    total = h[:, 1] + h[:, 2]
    assert np.all(np.diff(total) <= 1e-12 * total[0])  # never grows without load
    assert res["dt"] > 9 * res["dt_limit"]  # 10x the limit, rounded down to divide t_end
    with pytest.raises(SceneError, match="numerics.cfl = 10 exceeds the explicit stability"):
        _box(numerics={"cfl": 10.0})


@pytest.mark.parametrize("method", ["dg-rk", "dg-slab"])
@pytest.mark.parametrize("nu", [0.49, 0.499])
def test_near_incompressible_is_stable(method, nu):
    res = run_scene(_box(material={"nu": nu}, numerics={"method": method, "cfl": 0.95}),
                    None, progress=False)
    assert _never_gains_energy(res)


@pytest.mark.parametrize("method", ["dg-rk", "dg-slab"])
def test_impedance_contrast_100_is_stable(method):
    soft = {"E": 1.0e-4, "nu": 0.3, "rho": 1.0}  # Z ratio sqrt(E ratio) = 100
    res = run_scene(_box(geometry={"splits_x": [0.5]},
                         material={"regions": [{"box": [0.5, 0.0, 1.0, 1.0], **soft}]},
                         numerics={"method": method, "cfl": 0.95 if method == "dg-rk" else 10}),
                    None, progress=False)
    assert _never_gains_energy(res)


def test_cg_newmark_conserves_energy_without_load():
    res = run_scene(_box(numerics={"method": "cg-newmark", "degree": 2, "cfl": 0.5},
                         scene={"t_end": 2.0}), None, progress=False)
    h = res.history
    total = h[:, 1] + h[:, 2]
    assert np.max(np.abs(total - total[0])) < 1e-8 * total[0]
    # generalised-alpha damps the high frequencies: energy falls, never rises
    res = run_scene(_box(numerics={"method": "cg-newmark", "degree": 2, "cfl": 0.5,
                                   "time_scheme": "generalized-alpha", "rho_inf": 0.5},
                         scene={"t_end": 2.0}), None, progress=False)
    total = res.history[:, 1] + res.history[:, 2]
    assert np.all(np.diff(total) <= 1e-12 * total[0]) and total[-1] < total[0]


@pytest.mark.parametrize("p, rate", [(1, 1.5), (2, 2.5)])
def test_cg_newmark_l2_orders(p, rate):
    errs = []
    for h in (0.2, 0.1, 0.05):
        # dt ~ h^((p+1)/2): the second-order time error stays below the spatial h^(p+1)
        sc = validate(plane_wave_scene(geometry={"h": h}, numerics={
            "degree": p, "method": "cg-newmark", "cfl": 0.5 * (h / 0.2) ** (0.5 * (p - 1))}))
        errs.append(run_scene(sc, None, progress=False)["error_velocity_rel"])
    e = np.array(errs)
    rates = np.log2(e[:-1] / e[1:])
    print(p, e, rates)
    assert np.all(rates >= rate)


def test_lumped_mass_runs_and_stays_close():
    kw = {"geometry": {"h": 0.1}}
    cons = run_scene(validate(plane_wave_scene(**kw, numerics={"method": "cg-newmark"})), None,
                     progress=False)
    lump = run_scene(validate(plane_wave_scene(**kw, numerics={"method": "cg-newmark",
                                                               "mass": "lumped"})), None,
                     progress=False)
    assert lump["error_energy_rel"] < 2 * cons["error_energy_rel"] + 0.05


def test_three_methods_agree_on_plane_wave_probes():
    """Each method's probe trace against the exact one; pairs agree within their errors."""
    from fenics_rockfrac.exact import plane_wave
    from fenics_rockfrac.material import Material

    traces, errs = {}, {}
    for method, num in (("dg-rk", {"degree": 2}), ("dg-slab", {"degree": 2, "q": 2}),
                        ("cg-newmark", {"degree": 2, "cfl": 0.2})):
        sc = validate(plane_wave_scene(geometry={"h": 0.1},
                                       probes=[{"name": "c", "x": [0.51, 0.49]}],
                                       numerics={"method": method, **num}))
        res = run_scene(sc, None, progress=False)
        pr = res.probes
        t = np.array(pr.times)
        m = Material.from_young(1.0, 0.25, 1.0)
        v_ex, _ = plane_wave(np.array([[0.51], [0.49]]), t, wave="P", angle_deg=30.0,
                             amplitude=1.0, kind="sine", length=1.0, x0=(0.0, 0.0), rho=1.0,
                             lam=m.lam, mu=m.mu)
        vx = pr.series("c", "vx")
        traces[method] = (t, vx)
        errs[method] = float(np.max(np.abs(vx - v_ex[0])))
    print(errs)
    for e in errs.values():
        assert e < 0.05
    grid = np.linspace(0.0, 0.25, 51)
    for a in errs:
        for b in errs:
            da = np.interp(grid, *traces[a]) - np.interp(grid, *traces[b])
            assert np.max(np.abs(da)) <= errs[a] + errs[b] + 1e-12
