"""Pre-existing interfaces in the solver: bar impact, frictional slip, damage onset."""

import numpy as np
import pytest
from conftest import deep_update

from fenics_rockfrac.diagnostics import INTERFACE_QUANTITIES
from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.material import Material
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene, validate
from fenics_rockfrac.timefunctions import smooth_ramp

ROCK = Material.from_young(65e9, 0.27, 2600.0)


def _interface_history(res, interface=0):
    """Times and quantities of one interface's samples (interfaces.csv, long format)."""
    log = res.interface_log
    t = log.series(interface, "mean_D")[0]
    return t, {q: log.series(interface, q)[1] for q in INTERFACE_QUANTITIES}


def test_bar_impact_contact_time_velocities_energy_gap():
    sc = load_scene("bar-impact")
    L, v0 = 0.1, 1.0
    res = run_scene(sc, None, progress=False)
    t, h = _interface_history(res)
    Z = ROCK.Z_1
    # in contact the interface carries the impact stress -Z v0; it lasts 2 L / c_d
    contact = h["mean_sBn"] < -0.5 * Z * v0
    t_contact = t[contact].max() - 0.0
    assert h["mean_sBn"][2] == pytest.approx(-Z * v0, rel=0.02)
    assert t_contact == pytest.approx(2 * L / ROCK.c_d, rel=0.02)
    # afterwards the blocks fly apart with exchanged velocities
    pr = res.probes
    assert pr.series("left-face", "vx")[-1] == pytest.approx(-v0, rel=0.02)
    assert pr.series("right-face", "vx")[-1] == pytest.approx(v0, rel=0.02)
    gap_rate = (h["max_gap"][-1] - h["max_gap"][-50]) / (t[-1] - t[-50])
    assert gap_rate == pytest.approx(2 * v0, rel=0.02)
    # no interpenetration beyond round-off of the compression displacement scale v0 * 2L/c
    assert h["min_gap"].min() > -1e-6 * v0 * 2 * L / ROCK.c_d
    # energy: what was lost is the measured dissipation (a few percent, at release)
    e = res["energies"]
    assert e["total"] == pytest.approx(e["initial"] - e["dissipated"], abs=1e-4 * e["initial"])
    assert 0 < e["dissipated"] < 0.05 * e["initial"]
    assert res["interfaces"][0]["fraction_separated"] == pytest.approx(1.0)


@pytest.mark.parametrize("k", [0.6, 0.0])
def test_fault_sticks_then_slides_at_k_sigma_n(k):
    sc = load_scene("shear-slip", [f"interface.0.k={k}"])
    res = run_scene(sc, None, progress=False)
    t, h = _interface_history(res)
    g = smooth_ramp(1.2e-3, 2e-4)
    applied = np.array([1.2e7 * g(x) for x in t])
    st, sn = h["mean_st"], h["mean_sn"]
    sigma_n = 1.0e7
    if k == 0.0:  # a frictionless fault carries no shear at all
        assert np.max(np.abs(st)) < 0.02 * applied.max()
        return
    limit = k * sigma_n
    stick = applied < 0.97 * limit
    assert np.all(np.abs(st[stick] - applied[stick]) < 0.02 * limit)
    # the first time the fault carries k |s_n|, the applied shear is k sigma_n within 2 %
    loaded = (sn < -0.5 * sigma_n) & (st > 0)
    onset = np.argmax(loaded & (st >= k * np.abs(sn) * (1 - 1e-6)))
    assert applied[onset] == pytest.approx(limit, rel=0.02)
    slide = applied > 1.05 * limit
    assert np.all(np.abs(st[slide] / np.abs(sn[slide]) - k) < 0.02 * k)
    assert np.all(np.abs(st[slide] - limit) < 0.05 * limit)  # sigma_n itself rings ~2 %
    # a snapshot at t_end: slip waves reverberate, so a facet may stick for an instant
    assert res["interfaces"][0]["fraction_sliding"] > 0.9
    assert res["energies"]["friction"] > 0


BAR = {
    "scene": {"t_end": 1.2e-4},
    "geometry": {"width": 0.2, "height": 0.02, "h": 0.005, "mesh": "structured"},
    "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
    "interface": [{"segment": [0.1, 0.0, 0.1, 0.02], "D": 0.0, "model": "l2", "k": 0.3,
                   "strength": 2.0e6, "c0": 0.5, "tau": 2e-6, "a": 10.0}],
    "boundary": [{"side": "bottom", "kind": "symmetry"}, {"side": "top", "kind": "symmetry"},
                 {"side": "left", "kind": "velocity"},
                 {"side": "right", "kind": "traction", "value": [0.4e6, 0.0],
                  "time": {"kind": "smooth", "t_ramp": 2e-5}}],
    "numerics": {"degree": 1, "cfl": 0.8},
    "output": {"fields": False, "png": False},
}


def test_damage_stays_zero_below_threshold_and_breaks_above():
    # 0.4 MPa, doubled at the fixed end: 0.8 MPa < s_lo = c0 s_bar = 1 MPa, no damage
    res = run_scene(validate(BAR), None, progress=False)
    t, h = _interface_history(res)
    assert h["mean_sBn"].max() == pytest.approx(0.8e6, rel=0.05)
    assert res["interfaces"][0]["mean_D"] == 0.0
    strong = deep_update(BAR, {"boundary": BAR["boundary"][:3] + [
        {"side": "right", "kind": "traction", "value": [3.0e6, 0.0],
         "time": {"kind": "smooth", "t_ramp": 2e-5}}]})
    res = run_scene(validate(strong), None, progress=False)
    t, h = _interface_history(res)
    assert np.all(np.diff(h["mean_D"]) >= 0)
    assert h["mean_D"][-1] == pytest.approx(1.0)
    assert res["interfaces"][0]["fraction_separated"] == pytest.approx(1.0)
    assert "damage-ode[0]" in res["model"]


def test_interface_off_grid_is_refused():
    bad = deep_update(BAR, {"interface": [{**BAR["interface"][0],
                                           "segment": [0.1025, 0.0, 0.1025, 0.02]}]})
    with pytest.raises(SetupError, match=r"interface\[0\].segment: the mesh resolves"):
        run_scene(validate(bad), None, progress=False)


def test_plus_side_is_fixed_by_the_segment_normal():
    import ufl
    from conftest import dg_problem
    from dolfinx import fem

    from fenics_rockfrac.domain import IFACE_TAG as IFACE_TAG0

    sc = deep_update(BAR, {"geometry": {"mesh": "unstructured", "h": 0.01,
                                        "width": 0.2, "height": 0.1},
                           "interface": [{**BAR["interface"][0],
                                          "segment": [0.02, 0.01, 0.18, 0.09]}]})
    pb = dg_problem(sc)
    itf = pb.interfaces
    n = ufl.FacetNormal(pb.domain.msh)
    e_n = ufl.as_vector(np.array([-0.08, 0.16]) / np.hypot(0.08, 0.16))
    aligned = fem.assemble_scalar(fem.form(ufl.dot(n("+"), e_n) * itf.dS(IFACE_TAG0)))
    length = fem.assemble_scalar(fem.form(1.0 * itf.dS(IFACE_TAG0)))
    total = pb.domain.comm.allreduce(length)
    assert total == pytest.approx(np.hypot(0.16, 0.08), rel=1e-12)
    assert pb.domain.comm.allreduce(aligned) == pytest.approx(total, rel=1e-12)


def test_polyline_interface_equals_its_segments_and_a_bonded_one_is_invisible():
    """A D = 0 interface never damaged (huge strength) is the bonded flux: the run equals the
    run without it; a kinked polyline is measured piece by piece."""
    base = deep_update(BAR, {"geometry": {"mesh": "structured", "h": 0.005, "height": 0.02},
                             "scene": {"t_end": 4e-5}})
    none = deep_update(base, {})
    none["interface"] = []
    ref = run_scene(validate(none), None, progress=False)
    spec = {k: v for k, v in BAR["interface"][0].items() if k != "segment"}
    poly = deep_update(base, {"interface": [{**spec, "strength": 1e12,
                                             "polyline": [[0.1, 0.0], [0.1, 0.01],
                                                          [0.12, 0.01], [0.12, 0.02]]}]})
    res = run_scene(validate(poly), None, progress=False)
    assert res["interfaces"][0]["length"] == pytest.approx(0.04, rel=1e-12)
    assert res["interfaces"][0]["mean_D"] == 0.0
    for key in ("kinetic", "strain", "total", "work"):
        assert res["energies"][key] == pytest.approx(ref["energies"][key], rel=1e-10, abs=1e-12)
    a, b = ref.state, res.state
    assert np.max(np.abs(a - b)) < 1e-10 * np.max(np.abs(a))


def test_facet_finder_finds_the_facets_locate_entities_finds():
    """FacetFinder (one pass for all of a rebuild's pieces) against DOLFINx's
    locate_entities per piece with the same marker on a crossed and a right-diagonal
    mesh: segments along mesh edges (chains of facets, one facet, a diagonal), pieces through
    cells, and pieces that end inside a facet give the same facets."""
    from dolfinx import mesh as dmesh
    from mpi4py import MPI

    from fenics_rockfrac.domain import FacetFinder

    def located(msh, seg):
        x0, y0, x1, y1 = seg
        L = float(np.hypot(x1 - x0, y1 - y0))
        t, tol = np.array([x1 - x0, y1 - y0]) / L, 1e-8 * L

        def on(x):
            rx, ry = x[0] - x0, x[1] - y0
            s, dist = rx * t[0] + ry * t[1], np.abs(rx * t[1] - ry * t[0])
            return (dist < tol) & (s > -tol) & (s < L + tol)

        return np.sort(dmesh.locate_entities(msh, 1, on))

    rng = np.random.default_rng(5)
    for diagonal in (dmesh.DiagonalType.crossed, dmesh.DiagonalType.right):
        msh = dmesh.create_unit_square(MPI.COMM_SELF, 8, 6, dmesh.CellType.triangle,
                                       diagonal=diagonal)
        msh.topology.create_entities(1)
        msh.topology.create_connectivity(1, 2)
        x = msh.geometry.x
        g = dmesh.entities_to_geometry(msh, 1, np.arange(
            msh.topology.index_map(1).size_local, dtype=np.int32))
        segs = [(0.0, 0.5, 1.0, 0.5), (0.25, 0.0, 0.25, 1.0), (0.0, 0.0, 1.0, 1.0),
                (0.1, 0.5, 0.6, 0.5)]
        for e in g[rng.choice(len(g), 20, replace=False)]:  # single facets, both ways
            a, b = x[e[0], :2], x[e[1], :2]
            segs += [(*a, *b), (*b, *a), (*a, *(a + 0.7 * (b - a)))]
        segs += [tuple(rng.uniform(0, 1, 4)) for _ in range(20)]
        finder = FacetFinder(msh)
        found = 0
        for seg in segs:
            want = located(msh, seg)
            got = finder.facets(seg)
            assert np.array_equal(got, want), seg
            found += len(got)
        assert found > 40
