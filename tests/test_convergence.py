"""Plane P and S waves: observed orders in space (>= p + 0.5) and in time (>= RK order - 0.3)."""

import numpy as np
import pytest
from conftest import choose_dt, dg_problem, plane_wave_scene

from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate
from fenics_rockfrac.timestepping import ExplicitRK

HS = (0.2, 0.1, 0.05)


@pytest.mark.parametrize("wave", ["P", "S"])
@pytest.mark.parametrize("p", [1, 2, 3])
def test_spatial_order(p, wave):
    errs = []
    for h in HS:
        # S waves are slower: the same travel time is fewer wavelengths, and dt follows c_d
        sc = plane_wave_scene(geometry={"h": h}, initial={"wave": wave},
                              numerics={"degree": p, "cfl": 0.4})
        errs.append(run_scene(validate(sc), None, progress=False)["error_energy_rel"])
    e = np.array(errs)
    rates = np.log2(e[:-1] / e[1:])
    print(p, wave, e, rates)
    assert np.all(rates >= p + 0.5), (e, rates)


def _integrate(pb, order: int, dt: float, n: int) -> np.ndarray:
    y = pb.space.initial_state()
    rk = ExplicitRK(order, pb.space.new_vector, pb.system.rhs)
    t = 0.0
    for i in range(n):
        rk.step(t, y, dt)
        t = (i + 1) * dt
    return y


@pytest.mark.parametrize("order", [3, 4])
def test_time_order(order):
    """Time error against a reference with the same space and dt/8 (no spatial error)."""
    sc = validate(plane_wave_scene(geometry={"h": 0.1}, scene={"t_end": 0.2},
                                   numerics={"degree": 3, "rk_order": order, "cfl": 1.0}))
    pb = dg_problem(sc)
    dt0, n0 = choose_dt(pb, 0.2)
    ref = _integrate(pb, order, dt0 / 16, 16 * n0)
    errs = []
    for k in (1, 2, 4):
        y = _integrate(pb, order, dt0 / k, k * n0)
        d = y - ref
        kin, strain = pb.space.energies(d)
        errs.append(np.sqrt(kin + strain))
    e = np.array(errs)
    rates = np.log2(e[:-1] / e[1:])
    print(order, e, rates)
    assert np.all(rates >= order - 0.3), (e, rates)
