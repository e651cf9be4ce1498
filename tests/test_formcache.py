"""Compiled forms reused across a crack run's rebuilds (fenics_rockfrac.formcache).

The cache builds each rebuilt system's forms from the kernels of the first mesh's; a run with
it must be the run without it bit for bit (state, energies, crack events), with the global
step and with local time stepping (whose clusters restrict the same forms). A rebuild replays
its forms, and its clusters' restrictions of them, from recipes (no UFL at all); its first
rebuild after a gmsh mesh cannot (another coordinate element) and builds its UFL.
"""

import numpy as np
import pytest

import fenics_rockfrac.formcache as fc
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene

ARGS = ["scene.t_end=2e-5", "geometry.h=0.01", "nucleation.model=l2", "nucleation.A0=0.01",
        "output.png=false", "output.fields=false"]
# a pre-cut interface from the start: its forms are first compiled on the gmsh mesh, whose
# coordinate element differs from the crack mirror's meshes (the cache must recompile)
PRECUT = ["interface.0.segment=[0.0, 0.08, 0.08, 0.08]", "interface.0.model=l2",
          "interface.0.strength=1e9"]


def _run(lts: bool, precut: bool, enabled: bool, monkeypatch):
    monkeypatch.setattr(fc, "ENABLED", enabled)
    sc = load_scene("compression-rectangle", [*ARGS, f"numerics.lts={str(lts).lower()}",
                                              *(PRECUT if precut else [])])
    return run_scene(sc, None, progress=False)


@pytest.mark.parametrize(("lts", "precut"), [(False, False), (True, False), (False, True)])
def test_crack_run_with_cached_forms_is_bitwise_the_compiled_one(lts, precut, monkeypatch):
    with_cache = _run(lts, precut, True, monkeypatch)
    without = _run(lts, precut, False, monkeypatch)
    cache = with_cache.method.form_cache
    print(with_cache["crack_timings"], cache.hits, cache.replays, cache.misses)
    assert with_cache["crack_timings"]["rebuilds"] >= 2 and with_cache["nucleations"] >= 1
    # the rebuilds took their forms from the cache
    assert cache.hits + cache.replays > cache.misses > 0
    # every rebuild from the mirror's meshes replays its forms, with LTS its clusters' too:
    # (rebuilds - 1) x 2 forms at least, and no UFL cluster form after the first rebuild
    assert cache.replays >= (with_cache["crack_timings"]["rebuilds"] - 1) * 2
    if lts:
        assert cache.hits == 0
    assert without.method.form_cache.hits == without.method.form_cache.replays == 0
    assert np.array_equal(with_cache.method.y, without.method.y)
    assert with_cache["energies"] == without["energies"]
    assert with_cache["nucleations"] == without["nucleations"]
    a, b = with_cache.method.interfaces, without.method.interfaces
    for name in ("D", "eta", "gap", "slip"):
        assert np.array_equal(getattr(a, name).x.array, getattr(b, name).x.array), name
