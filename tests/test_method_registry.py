"""A method registered from outside the package is a method like the built-ins.

The test registers ``ssp2``: SSP-RK(s, 2) (s = 2: Heun) on the DG system (DGSystem.rhs), with
one option of its own (``numerics.ssp_stages``). From a TOML file it is validated, run by the
command line and by the run pipeline, listed by ``rockfrac methods`` and exported by
``rockfrac schema``; its final state differs from DG-RK4's on the same mesh by an error of
order 2 in dt (RK4's own time error is far below it), and its error against the exact plane
wave is DG-RK4's to 1 %. A bad value of its option, its option under another method and an
unregistered name are refused with one line naming the key.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from fenics_rockfrac.forms.user import Extensions

from fenics_rockfrac import cli
from fenics_rockfrac.capabilities import METHODS, Capabilities
from fenics_rockfrac.dgspace import DGSpace
from fenics_rockfrac.dgsystem import DGSystem, stability_limit
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.errors import SceneError
from fenics_rockfrac.methods import DGStateMethod, register_method
from fenics_rockfrac.run.pipeline import run_scene
from fenics_rockfrac.scene import load_scene
from fenics_rockfrac.scene.jsonschema import json_schema
from fenics_rockfrac.scene.schema import integer

T_END = 2e-5


@dataclasses.dataclass(frozen=True, kw_only=True)
class SSPOptions:
    """ssp2's own [numerics] key."""

    ssp_stages: int = integer(2, ge=2, le=4, allowed="an integer 2..4",
                              doc="stages s of SSP-RK(s, 2) (2: Heun)")


class SSP2(DGStateMethod):
    """SSP-RK(s, 2) on the DG system: s - 1 Euler steps of dt/(s-1), then the average."""

    name: ClassVar[str] = "ssp2"

    def __init__(self, domain: Domain, extensions: Extensions | None = None) -> None:
        super().__init__(domain, extensions)
        num = domain.scene.numerics
        self.degree = int(num.degree)
        self.stages = int(self.options.ssp_stages)
        self.space = DGSpace(domain, self.degree, num.kernel)
        self.system = DGSystem(self.space, extensions)
        self.y = self.space.initial_state()
        self._k = self.space.new_vector()

    def target_dt(self) -> float:
        num = self.scene.numerics
        limit = stability_limit(self.domain.h_min, self.domain.c_max, self.degree, 3)
        return num.dt if num.dt > 0 else num.cfl * limit

    def _euler(self, t: float, y: np.ndarray, h: float) -> np.ndarray:
        self.system.rhs(t, y, self._k)
        return y + h * self._k.array

    def step(self, t: float, dt: float) -> None:
        s = self.stages
        h = dt / (s - 1)
        u = self.y.copy()
        for i in range(s - 1):
            u = self._euler(t + i * h, u, h)
        self.y[:] = self.y / s + (s - 1) / s * self._euler(t + dt, u, h)
        self.count_step()


CAPS = Capabilities(sources=True, interfaces=False, nucleation=False, checkpoints=True, mpi=True,
                    crack_pressure=False, user_terms=True)


@pytest.fixture(scope="module", autouse=True)
def ssp2():
    entry = register_method("ssp2", SSP2, CAPS, "SSP-RK(s, 2) on the DG system (a test)",
                            options=SSPOptions)
    yield entry
    METHODS.pop("ssp2")


def scene_file(tmp_path: Path, numerics: str, h: float = 0.25) -> Path:
    text = f"""
[scene]
name = "ssp2-plane-wave"
t_end = {T_END}
[geometry]
width = 1.0
height = 1.0
h = {h}
mesh = "structured"
[material]
E = 65.0e9
nu = 0.27
rho = 2600.0
[initial]
kind = "plane-wave"
angle = 30.0
wavelength = 0.5
[[boundary]]
side = "left"
kind = "exact"
[[boundary]]
side = "right"
kind = "exact"
[[boundary]]
side = "bottom"
kind = "exact"
[[boundary]]
side = "top"
kind = "exact"
[numerics]
degree = 2
{numerics}
[output]
fields = false
png = false
"""
    path = tmp_path / f"scene{abs(hash(numerics))}.toml"
    path.write_text(text)
    return path


def test_cli_runs_the_registered_method_from_toml(tmp_path, capsys):
    path = scene_file(tmp_path, 'method = "ssp2"\nssp_stages = 2\ncfl = 0.3')
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--out", str(out), "--no-progress"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "completed" and s["method"] == "ssp2"
    assert s["steps_by_method"] == {"ssp2": s["steps"]}
    assert s["error_energy_rel"] < 0.3  # 32 cells of P2: the space error
    assert "ssp_stages = 2" in (out / "scene.toml").read_text()
    capsys.readouterr()
    assert cli.main(["methods"]) == 0
    listing = capsys.readouterr().out
    assert "ssp2" in listing and "options: ssp_stages" in listing


def test_second_order_in_dt_against_dg_rk4(tmp_path):
    """|y_ssp2 - y_rk4| / |y_rk4| on one mesh falls 4x per halving of dt (rate 2 +- 0.3)."""
    ref = run_scene(load_scene(str(scene_file(tmp_path, 'method = "dg-rk"\ndt = 2.5e-8'))),
                    progress=False)
    assert ref.state is not None
    diffs, errors = [], []
    for n in (100, 200, 400):
        sc = load_scene(str(scene_file(tmp_path, f'method = "ssp2"\ndt = {T_END / n!r}')))
        res = run_scene(sc, progress=False)
        assert res.state is not None and res["steps"] == n
        diffs.append(np.linalg.norm(res.state - ref.state) / np.linalg.norm(ref.state))
        errors.append(res["error_energy_rel"])
    rates = np.log2(np.array(diffs[:-1]) / np.array(diffs[1:]))
    assert np.all(np.abs(rates - 2.0) < 0.3), (diffs, rates)
    # at the finest step the space error dominates: the same as DG-RK4's to 1 %
    assert errors[-1] == pytest.approx(ref["error_energy_rel"], rel=0.01)


def test_three_stages_is_also_second_order_and_closer(tmp_path):
    """ssp_stages = 3 reaches the DG-RK4 state closer than Heun at the same dt."""
    ref = run_scene(load_scene(str(scene_file(tmp_path, 'method = "dg-rk"\ndt = 2.5e-8'))),
                    progress=False)
    assert ref.state is not None
    diff = {}
    for s in (2, 3):
        sc = load_scene(str(scene_file(tmp_path, f'method = "ssp2"\nssp_stages = {s}\n'
                                       f'dt = {T_END / 100!r}')))
        res = run_scene(sc, progress=False)
        assert res.method.options == SSPOptions(ssp_stages=s)
        assert res.state is not None
        diff[s] = np.linalg.norm(res.state - ref.state)
    assert diff[3] < diff[2]


@pytest.mark.parametrize("numerics, message", [
    ('method = "ssp2"\nssp_stages = 7', "numerics.ssp_stages = 7: allowed an integer 2..4"),
    ('method = "ssp2"\nssp_stages = "two"', "numerics.ssp_stages = 'two': expected an integer"),
    ('method = "dg-rk"\nssp_stages = 3', "numerics.ssp_stages: an option of numerics.method "
     "= 'ssp2', not of 'dg-rk'"),
    ('method = "ssp2"\nstages = 3', "unknown key numerics.stages; allowed: degree"),
    ('method = "nope"', "numerics.method = 'nope': allowed one of 'dg-rk', 'dg-slab', "
     "'cg-newmark', 'asdg', 'ssp2'"),
    ('method = "ssp2"\nlts = true', "numerics.method = 'ssp2' does not support local time "
     "stepping"),
])
def test_bad_options_one_line(tmp_path, numerics, message):
    with pytest.raises(SceneError) as e:
        load_scene(str(scene_file(tmp_path, numerics)))
    assert message in str(e.value) and "\n" not in str(e.value)


def test_cli_refuses_bad_option_in_one_line(tmp_path, capsys):
    path = scene_file(tmp_path, 'method = "ssp2"\nssp_stages = 9')
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "numerics.ssp_stages = 9" in err


def test_schema_exports_the_method_and_its_option(capsys):
    num = json_schema()["properties"]["numerics"]
    assert "ssp2" in num["properties"]["method"]["enum"]
    prop = num["properties"]["ssp_stages"]
    assert prop["type"] == "integer" and prop["minimum"] == 2 and prop["maximum"] == 4
    assert "numerics.method = 'ssp2' only" in prop["description"]
    assert num["x-methods"]["ssp2"]["options"] == ["ssp_stages"]
    assert num["x-methods"]["dg-slab"]["options"] == ["q", "solver"]
    assert cli.main(["schema"]) == 0
    assert "ssp_stages" in capsys.readouterr().out


def test_register_refuses_clashes():
    with pytest.raises(ValueError, match="registered already"):
        register_method("ssp2", SSP2, CAPS)

    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Clash:
        q: int = integer(1)

    with pytest.raises(ValueError, match="'q' is a \\[numerics\\] key already"):
        register_method("clash", "tests:Nothing", CAPS, options=Clash)
    assert "clash" not in METHODS


def test_unregistered_name_is_refused_after_removal(tmp_path, ssp2):
    METHODS.pop("ssp2")
    try:
        with pytest.raises(SceneError, match="numerics.method = 'ssp2': allowed one of"):
            load_scene(str(scene_file(tmp_path, 'method = "ssp2"')))
    finally:
        METHODS["ssp2"] = ssp2
