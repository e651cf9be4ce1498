"""A crack forced to expand at constant speed by time weakening (MODEL.md section 9).

Ahead of the front the fault is far stronger than its load (k_s sigma_n >> tau_0); behind
the front |x| = v t friction drops to k_d at once, a uniform stress drop tau_0 - k_d sigma_n.
The solution is self-similar (Kostrov; Broberg for in-plane slip): the rupture time is |x|/v,
the slip the ellipse C(v) (dtau / mu) sqrt(v^2 t^2 - x^2), C from
:func:`fenics_rockfrac.exact.self_similar_slip_factor`, so the slip at the centre grows
linearly in time. The factor is checked first against its own closed forms (Kostrov's mode III,
the static limits), then the run against the whole profile at two speeds: at h = 100 m the
largest error over |x| < 0.8 v t is 3.3 % of the centre slip, at h = 50 m 1.2 % (v = 2000 m/s)
and 1.4 % (v = 3000 m/s), where C(2000) / C(3000) = 1.125.
"""

import numpy as np
import pytest
from scipy.special import ellipe

from fenics_rockfrac.exact import self_similar_slip_factor
from fenics_rockfrac.plots import read_table
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.rupture import read_rupture
from fenics_rockfrac.scene import validate

RHO, VP, VS = 2670.0, 6000.0, 3464.0
MU = RHO * VS**2
V, T_END, H = 2000.0, 0.5, 100.0
DTAU = 70e6 - 0.525 * 120e6  # tau_0 - k_d sigma_n

SCENE = {
    "scene": {"t_end": T_END},
    "geometry": {"width": 5000.0, "height": 3000.0, "origin": [-2500.0, -1500.0], "h": H,
                 "mesh": "structured"},
    "material": {"lam": RHO * VP**2 - 2 * MU, "mu": MU, "rho": RHO},
    "interface": [{"name": "fault", "segment": [-2000.0, 0.0, 2000.0, 0.0], "D": 1.0,
                   "eta": 1.0, "origin": [0.0, 0.0], "rupture": True, "stations": [0.0],
                   "friction": {"kind": "time-weakening", "k_s": 10.0, "k_d": 0.525,
                                "v": V},
                   "prestress": {"normal": -120e6, "shear": 70e6}}],
    "boundary": [{"side": s, "kind": "absorbing"} for s in ("left", "right", "top", "bottom")],
    "numerics": {"degree": 1, "cfl": 0.8},
    "output": {"fields": False, "png": False},
}


def test_forced_crack_is_self_similar(tmp_path):
    res = run_scene(validate(SCENE), tmp_path, progress=False)
    r = read_rupture(tmp_path / "rupture.csv")
    x, rt, slip = r["x"], r["rupture_time"], r["slip"]
    inside = np.abs(x) < V * T_END - 2 * H
    # the front arrives when the law says (within a step and a cell's transit)
    dt = res["dt"]
    assert np.allclose(rt[inside], np.abs(x[inside]) / V, atol=dt + H / V)
    assert np.all(np.isnan(rt[np.abs(x) > V * T_END + H]))  # never beyond the front
    # the slip profile is an ellipse (away from the tips, which a cell smears)
    a = V * T_END
    core = np.abs(x) < 0.8 * a
    c = slip[np.argmin(np.abs(x))]
    ellipse = c * np.sqrt(1 - (x[core] / a) ** 2) / np.sqrt(1 - (x[np.argmin(np.abs(x))] / a) ** 2)
    assert np.allclose(slip[core], ellipse, rtol=0.05)
    # the centre's slip grows linearly in time (self-similar): constant slip rate
    header, st = read_table(tmp_path / "fault_stations.csv")
    t, s0 = st[:, 0], st[:, header.index("st0.slip")]
    late = t > 0.5 * T_END
    fit = np.polyfit(t[late], s0[late], 1)
    assert fit[1] == pytest.approx(0.0, abs=0.05 * s0[-1])  # through the origin
    assert np.max(np.abs(np.polyval(fit, t[late]) - s0[late])) < 0.02 * s0[-1]
    # the stress drop: the centre slides at k_d sigma_n
    sh, sn = st[:, header.index("st0.shear")], st[:, header.index("st0.normal")]
    assert np.allclose(sh[late], 0.525 * np.abs(sn[late]), rtol=1e-9)


def test_self_similar_factor_closed_forms():
    nu = (VP**2 - 2 * VS**2) / (2 * (VP**2 - VS**2))
    for v in (10.0, 500.0, 2000.0, 3000.0, 3400.0):  # Kostrov: 2 / E(m = 1 - v^2 / c_s^2)
        assert self_similar_slip_factor(v, VP, VS, "III") == pytest.approx(
            2 / ellipe(1 - v**2 / VS**2), rel=1e-10)
    # the static limits: 2 (III) and 2 (1 - nu) (II), approached as (v / c)^2
    assert self_similar_slip_factor(1e-2, VP, VS, "III") == pytest.approx(2.0, rel=1e-10)
    assert self_similar_slip_factor(1e-2, VP, VS, "II") == pytest.approx(2 * (1 - nu), rel=1e-10)
    c = [self_similar_slip_factor(v, VP, VS) for v in (500.0, 1000.0, 2000.0, 3000.0, 3150.0)]
    assert all(a > b for a, b in zip(c, c[1:], strict=False))  # falls with speed, stays finite
    assert c[-1] > 1.0
    with pytest.raises(ValueError, match="0 < v < c_s"):
        self_similar_slip_factor(4000.0, VP, VS)


@pytest.mark.parametrize("v", [2000.0, 3000.0])
def test_forced_crack_matches_broberg(tmp_path, v):
    h, t_end = 50.0, 1000.0 / v  # both cracks reach a = 1 km, before the sides' echoes
    sc = {**SCENE, "scene": {"t_end": t_end},
          "geometry": {**SCENE["geometry"], "h": h},
          "interface": [{**SCENE["interface"][0],
                         "friction": {**SCENE["interface"][0]["friction"], "v": v}}]}
    run_scene(validate(sc), tmp_path, progress=False)
    r = read_rupture(tmp_path / "rupture.csv")
    x, slip = r["x"], r["slip"]
    a = v * t_end
    amp = self_similar_slip_factor(v, VP, VS) * DTAU / MU * a
    core = np.abs(x) < 0.8 * a  # a cell smears each tip
    exact = amp * np.sqrt(1 - (x[core] / a) ** 2)
    assert np.max(np.abs(slip[core] - exact)) < 0.02 * amp  # 1.2 % (2000 m/s), 1.4 % (3000)
