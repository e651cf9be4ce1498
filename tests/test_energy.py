"""Energy: never increases without load; the loss falls under refinement; the balance closes."""

import numpy as np
from conftest import deep_update

from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate

FREE_BOX = {
    "scene": {"t_end": 0.6},
    "geometry": {"h": 0.1},
    "material": {"E": 1.0, "nu": 0.3, "rho": 1.0},
    # a Gaussian plane pulse, reflecting off the traction-free sides for one crossing
    "initial": {"kind": "plane-wave", "wave": "P", "angle": 20.0, "profile": "gaussian",
                "width": 0.12, "x0": [0.5, 0.5]},
    "numerics": {"degree": 2, "cfl": 0.5},
    "output": {"fields": False, "png": False},
}


def test_energy_never_increases_and_loss_falls_with_h():
    losses = []
    for h in (0.2, 0.1, 0.05):
        res = run_scene(validate(deep_update(FREE_BOX, {"geometry": {"h": h}})), None,
                        progress=False)
        hist = res.history
        total = hist[:, 1] + hist[:, 2]
        assert np.all(np.diff(total) <= 1e-13 * total[0]), "energy increased"
        e = res["energies"]
        assert e["work"] == 0.0 and e["radiated"] == 0.0
        print(h, e["balance_residual"], e["dissipated"], e["initial"] - e["total"])
        # what was lost is the flux dissipation, to the RK time error (tested in the next test)
        assert abs(e["balance_residual"]) < 0.01 * e["dissipated"]
        losses.append((e["initial"] - e["total"]) / e["initial"])
    print(losses)
    assert losses[0] > losses[1] > losses[2] > 0


def test_balance_residual_is_the_rk_time_error():
    """Halving dt shrinks the balance residual at (about) the RK4 rate: it is time error."""
    res = []
    for cfl in (0.8, 0.4):
        sc = deep_update(FREE_BOX, {"numerics": {"cfl": cfl}, "scene": {"t_end": 0.5}})
        res.append(abs(run_scene(validate(sc), None, progress=False)["energies"]
                       ["balance_residual"]))
    print(res)
    assert np.log2(res[0] / res[1]) > 3.5


def test_energy_balance_with_loads_and_sources():
    sc = deep_update(FREE_BOX, {
        "initial": {"kind": "rest"},
        "scene": {"t_end": 0.6},
        "boundary": [
            {"side": "top", "interval": [0.3, 0.6], "kind": "pressure", "pressure": 0.1,
             "time": {"kind": "ramp", "t_ramp": 0.1}},
            {"side": "bottom", "kind": "absorbing"},
            {"side": "left", "kind": "velocity", "value": [0.01, 0.0],
             "time": {"kind": "ricker", "f0": 4.0, "t0": 0.25}},
        ],
        "source": [
            {"kind": "explosive", "x": [0.5, 0.5], "radius": 0.08, "moment": 0.01,
             "time": {"kind": "ricker", "f0": 4.0, "t0": 0.25}},
            {"kind": "point-force", "x": [0.3, 0.3], "radius": 0.08, "force": [0.0, 0.01],
             "time": {"kind": "table", "t": [0.0, 0.1, 0.2], "value": [0.0, 1.0, 0.0]}},
        ],
    })
    res = run_scene(validate(sc), None, progress=False)
    e = res["energies"]
    assert e["work"] > 0 and e["radiated"] < 0 and e["dissipated"] > 0
    print(e)
    # time functions with kinks (ramp, table) make the stage quadrature of the power low order
    assert abs(e["balance_residual"]) < 1e-3 * min(e["work"], -e["radiated"], e["dissipated"])
    assert res["model"] == [
        "volume", "interior-flux:bonded", "boundary:free", "boundary:pressure[0]:top",
        "boundary:absorbing[1]:bottom", "boundary:velocity[2]:left",
        "source:explosive[0]", "source:point-force[1]"]


def test_explosive_source_is_radially_symmetric():
    sc = deep_update(FREE_BOX, {
        "initial": {"kind": "rest"}, "scene": {"t_end": 0.3},
        "geometry": {"h": 0.05, "mesh": "structured", "diagonal": "crossed"},
        "source": [{"kind": "explosive", "x": [0.5, 0.5], "radius": 0.06, "moment": 1.0,
                    "time": {"kind": "ricker", "f0": 5.0, "t0": 0.2}}],
        # points inside cells, images of each other under the mesh's symmetries
        "probes": [{"name": "e", "x": [0.77, 0.505]}, {"name": "n", "x": [0.495, 0.77]},
                   {"name": "w", "x": [0.23, 0.505]}],
    })
    res = run_scene(validate(sc), None, progress=False)
    pr = res.probes
    ve, vn, vw = pr.series("e", "vx"), pr.series("n", "vy"), pr.series("w", "vx")
    assert np.max(np.abs(ve)) > 0
    # outward motion first at every azimuth, equal amplitudes (the mesh has the square's symmetry)
    np.testing.assert_allclose(vn, ve, atol=1e-8 * np.max(np.abs(ve)))
    np.testing.assert_allclose(-vw, ve, atol=1e-8 * np.max(np.abs(ve)))
