"""The declared explicit limit lies below the true one (eigenvalues of the assembled operator);
a run at the declared limit stays bounded; a step above it is refused."""

import numpy as np
import pytest
from conftest import choose_dt, deep_update, dg_problem

from fenics_rockfrac.dgsystem import CFL_LIMIT
from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate

BOX = {
    "scene": {"t_end": 1.0},
    "geometry": {"h": 0.34},
    "material": {"E": 1.0, "nu": 0.3, "rho": 1.0},
    "boundary": [{"side": "left", "kind": "absorbing"}, {"side": "top", "kind": "velocity"},
                 {"side": "right", "kind": "symmetry"}],
}


def _amplification(z: np.ndarray, order: int) -> np.ndarray:
    terms = [z**k / np.prod(np.arange(1, k + 1)) for k in range(order + 1)]
    return np.abs(sum(terms))


def _true_dt_limit(pb, order: int) -> float:
    n = pb.space.q.x.array.size
    A = np.zeros((n, n))
    out = pb.space.new_vector()
    e = np.zeros(n)
    for i in range(n):
        e[:] = 0.0
        e[i] = 1.0
        pb.system.rhs(0.0, e, out)
        A[:, i] = out.array
    lam = np.linalg.eigvals(A)
    assert lam.real.max() < 1e-8 * np.abs(lam).max()  # the semi-discrete operator is stable
    dts = np.linspace(0.05, 4.0, 800) / np.abs(lam).max()
    ok = np.array([np.all(_amplification(dt * lam, order) <= 1 + 1e-12) for dt in dts])
    return float(dts[np.argmin(ok) - 1])


@pytest.mark.parametrize("mesh", [("unstructured", "right"), ("structured", "right"),
                                  ("structured", "crossed")])
@pytest.mark.parametrize("p", [1, 2, 3])
def test_declared_limit_is_below_true_limit(p, mesh):
    sc = validate(deep_update(BOX, {"geometry": {"mesh": mesh[0], "diagonal": mesh[1]},
                                    "numerics": {"degree": p}}))
    pb = dg_problem(sc)
    for order in (3, 4):
        true = _true_dt_limit(pb, order)
        declared = CFL_LIMIT[order][p] * pb.domain.h_min / (pb.domain.c_max * (2 * p + 1))
        print(mesh, p, order, true / declared)
        assert declared <= true
        assert declared > 0.4 * true  # and not uselessly small


def test_run_at_the_limit_stays_bounded():
    sc = deep_update(BOX, {
        "scene": {"t_end": 3.0}, "geometry": {"h": 0.1},
        "initial": {"kind": "plane-wave", "profile": "gaussian", "width": 0.1,
                    "x0": [0.5, 0.5], "angle": 45.0},
        "boundary": [], "numerics": {"degree": 2, "cfl": 1.0},
        "output": {"fields": False, "png": False}})
    res = run_scene(validate(sc), None, progress=False)
    h = res.history
    total = h[:, 1] + h[:, 2]
    assert np.all(np.diff(total) <= 1e-13 * total[0])


def test_step_above_limit_is_refused():
    sc = validate(deep_update(BOX, {"numerics": {"dt": 1.0}}))
    with pytest.raises(SetupError, match=r"numerics.dt = 1 s exceeds the explicit stability "
                                         r"limit [0-9.e-]+ s"):
        dg_problem(sc)
    pb = dg_problem(BOX)
    ok = validate(deep_update(BOX, {"numerics": {"dt": 0.99 * pb.dt_limit}}))
    dt, n = choose_dt(dg_problem(ok), 1.0)
    assert dt <= pb.dt_limit
