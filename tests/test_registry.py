"""The method registry: every capability a method declares unsupported is refused at
validation with one line; capabilities it declares supported are not refused; the method's
name is what ran every step."""

import dataclasses

import pytest
from conftest import plane_wave_scene, rockfrac

from fenics_rockfrac.methods.registry import METHODS, method_class, refuse_unsupported
from fenics_rockfrac.scene import SceneError, validate

BASE = {"scene": {"t_end": 1e-4}, "geometry": {"h": 0.1},
        "material": {"E": 1.0, "nu": 0.25, "rho": 1.0}}
# what asks for each capability, as scene tables (added to BASE)
ASKS = {
    "sources": {"source": [{"kind": "point-force", "x": [0.5, 0.5], "radius": 0.1,
                            "force": [1.0, 0.0]}]},
    "interfaces": {"interface": [{"segment": [0.5, 0.0, 0.5, 1.0]}]},
    # a zone the unit body resolves (the default c_R tau is 0.6 um for this unit material)
    "nucleation": {"nucleation": {"enabled": True, "zone": 0.1}},
    "checkpoints": {"output": {"checkpoint_every": 10}},
    "crack_pressure": {"interface": [{"segment": [0.5, 0.0, 0.5, 1.0], "pressure": 1e5}]},
    "friction_laws": {"interface": [{"segment": [0.5, 0.0, 0.5, 1.0], "friction": {
        "kind": "slip-weakening", "k_s": 0.6, "k_d": 0.4, "d_c": 0.01}}]},
    "prestress": {"interface": [{"segment": [0.5, 0.0, 0.5, 1.0],
                                 "prestress": {"normal": -1e6, "shear": 1e5}}]},
}
PAIRS = [(m, c) for m in METHODS for c in ASKS]


def _scene(method, capability):
    num = {"method": method, "degree": 1, "cfl": 0.5}
    return {**BASE, "numerics": num, **ASKS[capability]}


@pytest.mark.parametrize("method, capability", PAIRS, ids=[f"{m}-{c}" for m, c in PAIRS])
def test_registry_refuses_what_a_method_does_not_support(method, capability):
    cap = METHODS[method].capabilities
    supported = getattr(cap, capability)
    if capability in ("crack_pressure", "friction_laws", "prestress") and not cap.interfaces:
        supported = False  # needs an interface first
    if supported:
        validate(_scene(method, capability))
        return
    with pytest.raises(SceneError) as err:
        validate(_scene(method, capability))
    msg = str(err.value)
    assert "\n" not in msg
    assert f"numerics.method = '{method}' does not support" in msg


def test_mpi_capability_is_checked_against_the_rank_count():
    sc = validate({**BASE, "numerics": {"method": "asdg", "cfl": 0.5}})
    refuse_unsupported(sc, ranks=1)
    with pytest.raises(SceneError, match="'asdg' does not support several MPI ranks"):
        refuse_unsupported(sc, ranks=2)


def test_every_registered_method_has_its_class_and_name():
    for name in METHODS:
        cls = method_class(name)
        assert cls.name == name
        assert dataclasses.is_dataclass(cls.capabilities())


def test_dg_slab_with_nucleation_is_refused_in_one_line(tmp_out):
    r = rockfrac("run", "compression-rectangle", "--out", str(tmp_out), "--set",
                 "numerics.method=dg-slab", "--no-progress")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "'dg-slab' does not support" in lines[0]
    assert not tmp_out.exists()  # refused before anything was built


def test_summary_names_the_scheme_of_every_step():
    from fenics_rockfrac.run import run_scene

    for method in ("dg-rk", "dg-slab", "cg-newmark", "asdg"):
        num = {"method": method, "degree": 1, "cfl": 0.5 if method != "dg-slab" else 2.0}
        res = run_scene(validate(plane_wave_scene(numerics=num, scene={"t_end": 0.05},
                                                  geometry={"h": 0.25})), None,
                        progress=False)
        assert res["method"] == method
        assert res["steps_by_method"] == {method: res["steps"]}
