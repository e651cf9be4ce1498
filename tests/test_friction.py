"""Friction laws (slip- and time-weakening) and fault prestress: closed forms and the solver.

The point tests drive one interface point by the exact Riemann slip solution (MODEL.md (7)):
two half-spaces at rest under a total shear traction tau_0 above the strength. While it slides
the interface traction is k(delta) sigma_n and each side's velocity jumps by
(tau_0 - k sigma_n) / Z_2, so the slip obeys  d delta/dt = 2 (tau_0 - k(delta) sigma_n) / Z_2,
for linear slip weakening  delta' = a + b delta  (delta < d_c) with a = 2 (tau_0 - k_s
sigma_n)/Z_2, b = 2 (k_s - k_d) sigma_n / (d_c Z_2): delta(t) = a/b (exp(b t) - 1).
"""

import math

import numpy as np
import pytest
from conftest import deep_update

from fenics_rockfrac.errors import SceneError
from fenics_rockfrac.interface.friction import (
    Constant,
    SlipWeakening,
    TimeWeakening,
    fracture_energy,
    slip_weakening,
)
from fenics_rockfrac.interface.modes import bonded_parts, interface_modes, target_values
from fenics_rockfrac.interface.riemann import Side, bonded
from fenics_rockfrac.scene import validate

RHO, VP, VS = 2670.0, 6000.0, 3464.0
MU = RHO * VS**2
LAM = RHO * VP**2 - 2 * MU
Z1, Z2 = RHO * VP, RHO * VS
SIGMA_N, K_S, K_D, D_C = 120e6, 0.677, 0.525, 0.4


def test_slip_weakening_k_from_k_s_to_k_d_over_d_c_never_below():
    delta = np.linspace(0.0, 3 * D_C, 301)
    k = slip_weakening(delta, K_S, K_D, D_C)
    assert k[0] == K_S
    assert np.all(np.diff(k) <= 0)
    assert np.all(k >= K_D)
    assert np.all(k[delta >= D_C] == K_D)
    mid = np.abs(delta - D_C / 2).argmin()
    assert k[mid] == pytest.approx(0.5 * (K_S + K_D), rel=1e-12)
    # the fracture energy of the law is the area above k_d: (k_s - k_d) sigma_n d_c / 2
    area = np.trapezoid((k - K_D) * SIGMA_N, delta)
    assert area == pytest.approx(fracture_energy(K_S, K_D, SIGMA_N, D_C), rel=1e-12)
    assert fracture_energy(K_S, K_D, SIGMA_N, D_C) == pytest.approx(3.648e6, rel=1e-12)
    law = SlipWeakening(K_S, K_D, D_C)
    assert np.array_equal(law.k(delta, delta, 0.0), k)
    assert law.residual() == K_D and Constant(0.3).residual() == 0.3


def test_time_weakening_front():
    law = TimeWeakening(K_S, K_D, 0.0, s0=100.0, v=1000.0, radius=500.0, t_c=0.0)
    s = np.array([100.0, 300.0, 599.0, 700.0])
    assert np.array_equal(law.k(np.zeros(4), s, 0.25), [K_D, K_D, K_S, K_S])
    assert np.array_equal(law.k(np.zeros(4), s, 1.0), [K_D, K_D, K_D, K_S])  # patch ends
    # over t_c after the front: halfway down at t_c / 2
    law = TimeWeakening(K_S, K_D, 0.0, s0=0.0, v=1000.0, radius=1e9, t_c=0.1)
    assert law.k(np.zeros(1), np.array([100.0]), 0.15)[0] == pytest.approx(0.5 * (K_S + K_D))
    # with d_c the weaker of both
    law = TimeWeakening(K_S, K_D, D_C, s0=0.0, v=1.0, radius=1e9)
    assert law.k(np.array([D_C]), np.array([1e3]), 0.0)[0] == K_D


def _point_history(tau0, law, dt, n):
    """A point between two half-spaces at rest, slipping under the total shear tau0."""
    nrm = np.array([[0.0], [1.0]])  # component-first NumPy vectors
    s = np.array([[tau0], [-SIGMA_N]])
    v0 = np.zeros((2, 1))
    delta, out = 0.0, []
    p = m = Side(s, v0, Z1, Z2)
    sB_n, tau_B = bonded_parts(bonded(p, m, nrm).s, nrm)
    for _ in range(n):
        k = law.k(np.array([delta]), np.zeros(1), 0.0)
        modes = interface_modes(sB_n, tau_B, -1.0, 1.0, 1.0, k)  # pre-cut, in contact
        F = target_values(p, m, nrm, 1.0, modes.eta, modes.gamma, k, 0.0 * s)
        rate = float(np.abs(F.v_plus[0] - F.v_minus[0])[0])
        out.append((delta, float(k[0]), float(F.s[0, 0]), rate))
        delta += rate * dt
    return np.array(out)


def test_point_under_slip_weakening_matches_closed_form():
    tau0 = 81.6e6
    law = SlipWeakening(K_S, K_D, D_C)
    dt = 2e-5
    h = _point_history(tau0, law, dt, 30000)  # to 0.6 s; delta = d_c at 0.40 s
    delta, k, shear, rate = h.T
    sliding = rate > 0
    assert sliding.all()
    # the traction while slipping is k(slip) sigma_n (opposing the slip), k never below k_d
    assert np.allclose(np.abs(shear), k * SIGMA_N, rtol=1e-14)
    assert np.all(k >= K_D) and k[0] == K_S and k[-1] == K_D
    assert np.all(np.diff(delta) >= 0)
    # onset rate 2 (tau0 - k_s sigma_n) / Z_2; after d_c the final rate with k_d
    assert rate[0] == pytest.approx(2 * (tau0 - K_S * SIGMA_N) / Z2, rel=1e-12)
    assert rate[-1] == pytest.approx(2 * (tau0 - K_D * SIGMA_N) / Z2, rel=1e-12)
    a = 2 * (tau0 - K_S * SIGMA_N) / Z2
    b = 2 * (K_S - K_D) * SIGMA_N / (D_C * Z2)
    t = dt * np.arange(len(delta))
    before = delta < D_C
    exact = a / b * np.expm1(b * t[before])
    # forward Euler: first order in dt, error <= b t dt/2 delta' (bound from the local error)
    err = np.abs(delta[before] - exact)
    assert np.all(err <= 0.5 * b * dt * t[before] * (a + b * exact) + 1e-15)
    t_c = math.log1p(b * D_C / a) / b  # when the slip reaches d_c
    # (the Euler slip error over the slip rate, plus the step that crosses d_c)
    assert t[np.argmax(delta >= D_C)] == pytest.approx(t_c, abs=0.5 * b * dt * t_c + dt)


def test_point_below_strength_sticks():
    law = SlipWeakening(K_S, K_D, D_C)
    h = _point_history(70e6, law, 1e-4, 10)
    assert np.all(h[:, 3] == 0) and np.all(h[:, 0] == 0)
    assert np.all(h[:, 2] == 70e6)  # the bonded traction: the prestress itself


FAULT = {
    "scene": {"t_end": 0.06},
    "geometry": {"width": 2000.0, "height": 1000.0, "origin": [-1000.0, -500.0], "h": 100.0,
                 "mesh": "structured"},
    "material": {"lam": LAM, "mu": MU, "rho": RHO},
    "interface": [{"name": "fault", "segment": [-1000.0, 0.0, 1000.0, 0.0], "D": 1.0,
                   "eta": 1.0, "k": K_D, "rupture": True, "stations": [0.0], "origin": [0.0, 0.0],
                   "prestress": {"normal": -SIGMA_N, "shear": 81.6e6}}],
    "boundary": [{"side": s, "kind": "absorbing"} for s in ("left", "right", "top", "bottom")],
    "numerics": {"degree": 1, "cfl": 0.8},
    "output": {"fields": False, "png": False},
}


def test_friction_and_prestress_tables_are_validated():
    bad = deep_update(FAULT, {})
    bad["interface"][0]["friction"] = {"kind": "slip-weakening", "k_s": 0.6, "k_d": 0.5}
    with pytest.raises(SceneError, match=r"interface\[0\]\.friction\.d_c = 0.0: .* > 0"):
        validate(bad)
    bad["interface"][0]["friction"] = {"kind": "slip-weakening", "k_s": 0.5, "k_d": 0.6,
                                       "d_c": 0.4}
    with pytest.raises(SceneError, match=r"friction\.k_d = 0.6: allowed 0 <= k_d <= k_s"):
        validate(bad)
    bad["interface"][0]["friction"] = {"kind": "rate-state"}
    with pytest.raises(SceneError, match=r"friction\.kind = 'rate-state': allowed one of"):
        validate(bad)
    bad = deep_update(FAULT, {})
    bad["interface"][0]["patches"] = [{"interval": [10.0, -10.0], "shear": 1.0}]
    with pytest.raises(SceneError, match=r"patches\[0\]\.interval"):
        validate(bad)
    bad = deep_update(FAULT, {"numerics": {"method": "asdg"}})
    bad["interface"][0]["friction"] = {"kind": "slip-weakening", "k_s": 0.6, "k_d": 0.5,
                                       "d_c": 0.4}
    with pytest.raises(SceneError, match="'asdg' does not support a friction law"):
        validate(bad)


def _run(sc, tmp_path):
    from fenics_rockfrac.run import run_scene
    from fenics_rockfrac.rupture import read_rupture

    res = run_scene(validate(sc), tmp_path, progress=False)
    return res, read_rupture(tmp_path / "rupture.csv")


@pytest.mark.parametrize("D", [0.0, 1.0])
def test_prestressed_fault_below_strength_stays_at_rest(D, tmp_path):
    sc = deep_update(FAULT, {"scene": {"t_end": 0.02}})
    sc["interface"][0].update(D=D, strength=1e9, k=K_S, prestress={"normal": -SIGMA_N,
                                                                    "shear": 70e6})
    res, rup = _run(sc, tmp_path)
    e = res["energies"]
    # round-off only: the prestress cancels in the flux to the last bits (energy scale of
    # a 1 ulp traction, (1e-16 tau_0)^2 / mu x area, is ~1e-22 J/m)
    assert e["total"] < 1e-20 * 70e6**2 / MU * 2000.0 * 1000.0
    assert np.all(rup["slip"] == 0) and np.all(np.isnan(rup["rupture_time"]))
    assert res["interfaces"][0]["mean_D"] == D


def test_overstressed_fault_slips_at_the_riemann_rate_with_the_stress_drop(tmp_path):
    """1D shear Riemann problem of a fault loaded by its prestress (bulk at rest).

    tau_0 > k sigma_n: the fault slides at once with traction k sigma_n; each side carries away
    the stress drop tau_0 - k sigma_n as a shear wave, so the slip rate is
    2 (tau_0 - k sigma_n) / (rho c_s), constant until signals of the fault's ends arrive.
    """
    from fenics_rockfrac.plots import read_table

    tau0, t_end = 81.6e6, FAULT["scene"]["t_end"]
    rate = 2 * (tau0 - K_D * SIGMA_N) / Z2  # 4.02 m/s
    errs, resid, extra = [], [], []
    for h in (100.0, 50.0):
        out = tmp_path / f"h{h:g}"
        res, rup = _run(deep_update(FAULT, {"geometry": {"h": h}}), out)
        # far from the fault's ends (signals at c_p reach 360 m in: the centre 200 m)
        mid = np.abs(rup["x"]) < 100.0
        errs.append(np.max(np.abs(rup["slip"][mid] / t_end - rate)) / rate)
        assert np.all(rup["rupture_time"][mid] < 1e-3)
        header, st = read_table(out / "fault_stations.csv")
        col = {q: st[:, i] for i, q in enumerate(header)}
        # Coulomb at every step: the shear traction is k |normal traction|, with the prestress
        assert np.allclose(col["st0.shear"], K_D * np.abs(col["st0.normal"]), rtol=1e-12)
        assert np.allclose(col["st0.normal"], -SIGMA_N, rtol=1e-2)
        e = res["energies"]
        # the prestress's work goes into the waves, the radiation and friction
        assert e["prestress_work"] > 0 and e["friction"] > 0
        assert e["work"] == e["prestress_work"]
        resid.append(abs(e["balance_residual"]) / e["prestress_work"])
        extra.append(abs(e["interface_dissipated"] - e["friction"]) / e["friction"])
    # the DG wake of the onset's step: first order or better in h, below 0.1 % at h = 50 m
    assert errs[1] < 0.5 * errs[0] and errs[1] < 1e-3
    assert resid[1] < 0.6 * resid[0] and resid[1] < 1e-3
    # beyond friction, the interface flux dissipates only the numerical jump (falls with h)
    assert extra[1] < 0.6 * extra[0] and extra[1] < 0.01


def test_slip_weakening_fault_follows_the_point_law_and_books_fracture_energy(tmp_path):
    """A uniformly overstressed fault in 1D shear: the traction is tau_0 - Z_2/2 delta' (the
    radiation of both sides), so each point obeys the point ODE of the module docstring and
    the energy above k_d is the fracture energy G = (k_s - k_d) sigma_n d_c / 2 per area.

    k is updated between steps from the slip (explicitly staggered, as D): first order in dt,
    so halving the step halves the slip error."""
    tau0, t_end, L = 90e6, 0.2, 3000.0
    a = 2 * (tau0 - K_S * SIGMA_N) / Z2
    b = 2 * (K_S - K_D) * SIGMA_N / (D_C * Z2)
    t_c = math.log1p(b * D_C / a) / b  # 0.114 s: slip reaches d_c
    exact = D_C + 2 * (tau0 - K_D * SIGMA_N) / Z2 * (t_end - t_c)  # 0.90 m
    G = fracture_energy(K_S, K_D, SIGMA_N, D_C)
    errs, gerrs = [], []
    for cfl in (0.8, 0.4):
        sc = deep_update(FAULT, {"scene": {"t_end": t_end}, "numerics": {"cfl": cfl},
                                 "geometry": {"width": L, "origin": [-L / 2, -500.0]}})
        sc["interface"][0].update(segment=[-L / 2, 0.0, L / 2, 0.0],
                                  prestress={"normal": -SIGMA_N, "shear": tau0},
                                  friction={"kind": "slip-weakening", "k_s": K_S, "k_d": K_D,
                                            "d_c": D_C})
        res, rup = _run(sc, tmp_path / f"cfl{cfl}")
        mid = np.abs(rup["x"]) < 200.0  # the ends' signals (c_p t_end = 1200 m) not there
        errs.append(np.max(np.abs(rup["slip"][mid] - exact)) / exact)
        e = res["energies"]
        assert np.all(rup["slip"] > D_C)  # every point weakened fully: G over the whole fault
        gerrs.append(abs(e["fracture"] / (G * L) - 1))
        assert e["frictional_heat"] == pytest.approx(e["friction"] - e["fracture"])
        assert abs(e["balance_residual"]) < 1e-3 * e["prestress_work"]
    assert errs[1] < 0.6 * errs[0] and errs[1] < 0.02
    # the fracture energy books k lagging one step behind the slip: first order too
    assert gerrs[1] < 0.6 * gerrs[0] and gerrs[1] < 0.02


def test_nucleated_cracks_take_the_nucleation_friction_table():
    from fenics_rockfrac.scene import load_scene

    sc = load_scene("compression-rectangle")
    d = sc.to_dict()
    d["nucleation"]["friction"] = {"kind": "slip-weakening", "k_s": 0.6, "k_d": 0.3}
    with pytest.raises(SceneError, match=r"nucleation\.friction\.d_c = 0.0: .* > 0"):
        validate(d)
    d["nucleation"]["friction"]["d_c"] = 1e-4
    assert validate(d).nucleation.friction.kind == "slip-weakening"
