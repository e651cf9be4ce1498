"""A boundary kind registered from outside the package runs under DG-RK and aSDG.

The kind is a dashpot: the traction t* = -C v* on the side, with C_n (normal) and C_t
(tangential) in Pa s/m given in the scene. Its one-sided Riemann solution keeps the outgoing
characteristic s* - Z v* = s - Z v per component, so v* = (Z v - s) / (Z + C) and
t* = -C v*: it is 'absorbing' for C = Z, 'free' for C = 0 and 'clamped' as C -> inf. Its power
t* . v* = -C |v*|^2 <= 0 is booked as dissipated. A plane P pulse at normal incidence on it
(symmetry top and bottom: the 1D problem) leaves the fraction 1 - R^2 of its energy there,
R = (Z - C) / (Z + C).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from fenics_rockfrac.forms.boundary import (
    BOUNDARY_KINDS,
    BoundaryKind,
    KindParam,
    boundary_flux,
    register_boundary_kind,
)

from fenics_rockfrac.errors import SceneError
from fenics_rockfrac.interface.riemann import FacetFlux
from fenics_rockfrac.material import material_from_spec
from fenics_rockfrac.ops import ops_for
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate
from fenics_rockfrac.scene.jsonschema import json_schema
from fenics_rockfrac.scene.toml import load_scene


def dashpot_flux(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None,
                 params: Any = ()) -> FacetFlux:
    """t* = -C v*, v* from the outgoing characteristic, normal (Z1, C_n) and tangential."""
    C_n, C_t = params
    dot = ops_for(s, v, n).dot
    s_n, v_n = dot(s, n), dot(v, n)
    s_t, v_t = s - s_n * n, v - v_n * n
    w_n = (Z1 * v_n - s_n) / (Z1 + C_n)
    w_t = (Z2 * v_t - s_t) / (Z2 + C_t)
    w = w_n * n + w_t
    return FacetFlux(-C_n * w_n * n - C_t * w_t, w, w)


DASHPOT = BoundaryKind(
    "dashpot", dashpot_flux, energy="dissipated",
    params=(KindParam("C_n", "Pa s/m", ge=0.0, doc="normal dashpot coefficient"),
            KindParam("C_t", "Pa s/m", ge=0.0, doc="tangential dashpot coefficient")),
    methods=frozenset({"dg-rk", "asdg"}))  # (the two this module runs it under)


@pytest.fixture(scope="module")
def dashpot() -> Any:
    register_boundary_kind(DASHPOT)
    yield DASHPOT
    del BOUNDARY_KINDS["dashpot"]  # other test modules see the built-in table only


# --- the Riemann solution in NumPy --------------------------------------------------------


def _traces(rng: np.random.Generator, m: int = 50) -> tuple[np.ndarray, ...]:
    a = rng.uniform(0, 2 * np.pi, m)
    n = np.array([np.cos(a), np.sin(a)])
    return rng.normal(size=(2, m)), rng.normal(size=(2, m)), n


def test_dashpot_reduces_to_absorbing_free_and_clamped(dashpot: Any) -> None:
    rng = np.random.default_rng(3)
    s, v, n = _traces(rng)
    Z1, Z2 = 2.7, 1.3
    for (Cn, Ct), other in (((Z1, Z2), "absorbing"), ((0.0, 0.0), "free"),
                            ((1e12 * Z1, 1e12 * Z2), "clamped")):
        got = dashpot.flux(s, v, Z1, Z2, n, None, (Cn, Ct))
        ref = boundary_flux(other, s, v, Z1, Z2, n)
        for a, b in zip(got, ref, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-10)
    # in general: t* = -C v* per component, and the outgoing characteristic is kept
    Cn, Ct = 0.4, 5.0
    F = dashpot.flux(s, v, Z1, Z2, n, None, (Cn, Ct))
    dot = ops_for(s).dot
    tn, wn = dot(F.s, n), dot(F.v_plus, n)
    np.testing.assert_allclose(tn, -Cn * wn, atol=1e-14)
    np.testing.assert_allclose(F.s - tn * n, -Ct * (F.v_plus - wn * n), atol=1e-14)
    np.testing.assert_allclose(tn - Z1 * wn, dot(s, n) - Z1 * dot(v, n), atol=1e-13)
    assert np.all(dashpot.powers(F)["dissipated"] <= 0.0)


# --- scenes -----------------------------------------------------------------------------

SCENE = """
[scene]
name = "dashpot"
t_end = 0.8

[geometry]
h = 0.1
mesh = "structured"

[material]
E = 1.0
nu = 0.3
rho = 1.0

[initial]
kind = "plane-wave"
wave = "P"
angle = 0.0
profile = "gaussian"
width = 0.12
x0 = [0.5, 0.5]

[[boundary]]
side = "right"
kind = "dashpot"
params = {{ C_n = {Cn}, C_t = {Ct} }}

[[boundary]]
side = "top"
kind = "symmetry"

[[boundary]]
side = "bottom"
kind = "symmetry"

[numerics]
method = "{method}"
degree = 2
cfl = 0.5

[output]
fields = false
png = false
"""


def _scene(tmp_path: Any, method: str, ratio: float = 0.5) -> Any:
    m = material_from_spec(validate({"scene": {"t_end": 1.0},
                                     "material": {"E": 1.0, "nu": 0.3, "rho": 1.0}}).material)
    path = tmp_path / f"dashpot_{method}.toml"
    path.write_text(SCENE.format(Cn=ratio * m.Z_1, Ct=ratio * m.Z_2, method=method))
    return load_scene(path), ratio


@pytest.mark.parametrize("method", ["dg-rk", "asdg"])
def test_dashpot_scene_energy_balance(dashpot: Any, tmp_path: Any, method: str) -> None:
    sc, ratio = _scene(tmp_path, method)
    res = run_scene(sc, None, progress=False)
    e = res["energies"]
    taken = e["terms"]["boundary:dashpot[0]:right"]
    numerical = e["dissipated"] - taken  # the upwind dissipation of the fluxes
    R = (1 - ratio) / (1 + ratio)
    print(method, e, taken / e["initial"], 1 - R**2, numerical / e["initial"])
    assert e["work"] == 0.0 and e["radiated"] == 0.0
    # E - E0 = work + radiated - dissipated, the dashpot's share booked on its own
    assert abs(e["balance_residual"]) < 0.01 * e["dissipated"]
    assert 0.0 <= numerical < 0.01 * e["initial"]
    # the dashpot took what a pulse at normal incidence leaves on it: 1 - R^2 of it
    assert taken / e["initial"] == pytest.approx(1 - R**2, abs=0.01)
    if method == "dg-rk":
        assert "boundary:dashpot[0]:right" in res["model"]


def test_dashpot_params_are_validated(dashpot: Any, tmp_path: Any) -> None:
    sc, _ = _scene(tmp_path, "dg-rk")
    data = sc.to_dict()
    assert data["boundary"][0]["params"] == {"C_n": pytest.approx(0.5 * 1.16, rel=0.2),
                                             "C_t": pytest.approx(0.5 * 0.62, rel=0.2)}
    assert validate(data) == sc  # a scene's dict reads back to the same scene
    bad = [({"C_n": -1.0, "C_t": 0.0},
            r"boundary\[0\]\.params\.C_n = -1\.0: allowed >= 0 \(Pa s/m\)"),
           ({"C_n": 1.0}, r"missing key boundary\[0\]\.params\.C_t"),
           ({"C_n": 1.0, "C_t": 1.0, "K": 2.0}, r"unknown key boundary\[0\]\.params\.K"),
           ({"C_n": "soft", "C_t": 1.0}, r"boundary\[0\]\.params\.C_n = 'soft': expected"),
           (3.0, r"boundary\[0\]\.params = 3\.0: expected a table")]
    for params, match in bad:
        data["boundary"][0]["params"] = params
        with pytest.raises(SceneError, match=match):
            validate(data)
    data["boundary"][0]["params"] = {"C_n": 1.0, "C_t": 1.0}
    data["numerics"]["method"] = "cg-newmark"
    data["numerics"]["degree"] = 1
    with pytest.raises(SceneError, match=r"boundary\[0\]\.kind = 'dashpot': method "
                                         r"'cg-newmark' supports"):
        validate(data)
    kinds = json_schema()["properties"]["boundary"]["items"]["properties"]
    assert "dashpot" in kinds["kind"]["enum"]
    assert kinds["params"]["type"] == "object"


def test_builtin_kinds_take_no_params() -> None:
    sc = {"scene": {"t_end": 1.0}, "material": {"E": 1.0, "nu": 0.3, "rho": 1.0},
          "boundary": [{"side": "left", "kind": "absorbing", "params": {"C": 1.0}}]}
    with pytest.raises(SceneError, match=r"unknown key boundary\[0\]\.params\.C; 'absorbing' "
                                         "takes no params"):
        validate(sc)
    del sc["boundary"][0]["params"]
    assert "params" not in validate(sc).to_dict()["boundary"][0]
