"""Shared helpers: scene dictionaries for the verification problems."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import fenics_rockfrac  # noqa: F401  (MPI bootstrap before dolfinx)

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
ROCK = {"E": 65.0e9, "nu": 0.27, "rho": 2600.0}
SIDES = ("left", "right", "bottom", "top")


def deep_update(base: dict[str, Any], upd: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in upd.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_update(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def plane_wave_scene(**upd: Any) -> dict[str, Any]:
    """A dimensionless plane-wave problem on the unit square, exact data on every side."""
    base = {
        "scene": {"name": "pw", "t_end": 0.25},
        "geometry": {"h": 0.1, "mesh": "unstructured"},
        "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
        "initial": {"kind": "plane-wave", "wave": "P", "angle": 30.0, "wavelength": 1.0},
        "boundary": [{"side": s, "kind": "exact"} for s in SIDES],
        "numerics": {"degree": 2, "rk_order": 4, "cfl": 0.5},
        "output": {"fields": False, "png": False},
    }
    return deep_update(base, upd)


def strip_scene(length: float = 1.0, height: float = 0.04, **upd: Any) -> dict[str, Any]:
    """A 1D strip along x: symmetry top and bottom, a Gaussian P pulse moving +x."""
    base = {
        "scene": {"name": "strip", "t_end": 1.0e-4},
        "geometry": {"width": length, "height": height, "h": 0.02, "mesh": "structured"},
        "material": dict(ROCK),
        "initial": {"kind": "plane-wave", "wave": "P", "angle": 0.0, "amplitude": 1.0,
                    "profile": "gaussian", "width": 0.05, "x0": [0.3, 0.0]},
        "boundary": [{"side": "bottom", "kind": "symmetry"}, {"side": "top", "kind": "symmetry"},
                     {"side": "left", "kind": "absorbing"},
                     {"side": "right", "kind": "absorbing"}],
        "numerics": {"degree": 3, "rk_order": 4, "cfl": 0.5},
        "output": {"fields": False, "png": False},
    }
    return deep_update(base, upd)


PRESSURE, CRACK_STRIP_H = 0.01, 0.1  # the pressurised crack's p and strip height


def pressurised_crack_scene(method: str, asdg_dt: float, **upd: Any) -> dict[str, Any]:
    """A fully damaged crack (D = 1, eta = 0) across a 1D strip [0, 1] x [0, 0.1] at x = 0.5,
    its faces under the pressure p g(t), g a smooth ramp over 0.2; unit material, absorbing
    ends, symmetric top and bottom, degree 1, h = 0.05, to t_end = 0.4. For aSDG, flat fronts
    every ``asdg_dt``."""
    num: dict[str, Any] = {"method": method, "degree": 1,
                           "cfl": 0.9 if method == "asdg" else 0.5}
    if method == "asdg":
        num["dt"] = asdg_dt
    H = CRACK_STRIP_H
    sc = {"scene": {"name": "crack", "t_end": 0.4},
          "geometry": {"width": 1.0, "height": H, "h": 0.05, "mesh": "structured"},
          "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
          "boundary": [{"side": "left", "kind": "absorbing"},
                       {"side": "right", "kind": "absorbing"},
                       {"side": "bottom", "kind": "symmetry"},
                       {"side": "top", "kind": "symmetry"}],
          "interface": [{"segment": [0.5, 0.0, 0.5, H], "D": 1.0, "eta": 0.0,
                         "pressure": PRESSURE, "time": {"kind": "smooth", "t_ramp": 0.2}}],
          "numerics": num, "output": {"fields": False, "png": False}}
    return deep_update(sc, upd)


def rockfrac(*args: str, nproc: int = 1, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run the rockfrac command line (optionally under mpiexec) and capture its output."""
    cmd = [str(BIN / "rockfrac"), *args]
    if nproc > 1:
        cmd = [str(BIN / "mpiexec"), "-n", str(nproc), *cmd]
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=ROOT)


@pytest.fixture
def tmp_out(tmp_path: Path) -> Path:
    return tmp_path / "out"


def dg_problem(sc: Any, comm: Any = None) -> Any:
    """A DG-RK method on a scene (a raw dict or a Scene): its space, system and state."""
    from mpi4py import MPI

    from fenics_rockfrac.domain import Domain
    from fenics_rockfrac.methods.dg_rk import DGRK
    from fenics_rockfrac.scene import validate

    return DGRK(Domain.from_scene(validate(sc), comm or MPI.COMM_WORLD))


def choose_dt(method: Any, t_end: float) -> tuple[float, int]:
    """(dt, steps) the run pipeline would take for the method to t_end."""
    from fenics_rockfrac.run import StepPlan

    plan = StepPlan(t_end)
    plan.divide(0.0, 0, method.target_dt())
    return plan.dt, plan.nsteps
