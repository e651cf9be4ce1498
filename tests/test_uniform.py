"""A uniform state with consistent boundary data stays uniform to round-off (flux consistency)."""

import numpy as np
import pytest
from conftest import SIDES, deep_update, dg_problem

from fenics_rockfrac.timestepping import ExplicitRK

V0 = [0.3, -0.7]
SIG = [2.0e6, -1.0e6, 0.5e6]  # sxx, syy, sxy
NORMALS = {"left": (-1, 0), "right": (1, 0), "bottom": (0, -1), "top": (0, 1)}


def _traction(side):
    sxx, syy, sxy = SIG
    nx, ny = NORMALS[side]
    return [sxx * nx + sxy * ny, sxy * nx + syy * ny]


@pytest.mark.parametrize("regions", [False, True])
@pytest.mark.parametrize("p", [1, 3])
def test_uniform_state_is_preserved(p, regions):
    sc = {
        "scene": {"t_end": 1.0},
        "geometry": {"h": 0.25, "splits_x": [0.5]},
        "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
        "initial": {"kind": "uniform", "v": V0, "sigma": SIG},
        "boundary": [{"side": s, "kind": "traction", "value": _traction(s)} for s in SIDES],
        "numerics": {"degree": p},
    }
    if regions:  # a second material: the traces still agree, so the flux is still the state
        sc = deep_update(sc, {"material": {"regions": [
            {"box": [0.5, 0.0, 1.0, 1.0], "E": 8e9, "nu": 0.25, "rho": 1800.0}]}})
    pb = dg_problem(sc)
    y0 = pb.space.initial_state()
    out = pb.space.new_vector()
    pb.system.rhs(0.0, y0, out)
    vx = pb.space.W.sub(0).sub(0).collapse()[1]
    sxx = pb.space.W.sub(1).sub(0).collapse()[1]
    np.testing.assert_allclose(y0[vx], V0[0], rtol=1e-12)
    np.testing.assert_allclose(y0[sxx], SIG[0], rtol=1e-12)
    # dv/dt scale: |sigma|/(rho h); a consistent flux gives zero up to round-off of the terms
    scale_v = max(np.abs(SIG)) / (2600.0 * pb.domain.h_min)
    n_v = np.concatenate([vx, pb.space.W.sub(0).sub(1).collapse()[1]])
    assert np.max(np.abs(out.array[n_v])) < 1e-12 * scale_v
    rk = ExplicitRK(4, pb.space.new_vector, pb.system.rhs)
    y = y0.copy()
    dt = 0.5 * pb.dt_limit
    for i in range(10):
        rk.step(i * dt, y, dt)
    np.testing.assert_allclose(y, y0, rtol=1e-11, atol=1e-11 * max(np.abs(SIG)))
