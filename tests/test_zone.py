"""The process zone (fenics_rockfrac.cracks.zone): a physical length, not the mesh, decides
nucleation. Disc means against closed forms, point location and DG evaluation exact, flaws
that do not depend on the mesh, and the nucleation count per area of a uniformly stressed
square the same at three resolutions (and set by the zone where the stress saturates)."""

import math

import numpy as np
import pytest
from scipy import stats

from fenics_rockfrac.cracks.network import CrackNetwork
from fenics_rockfrac.cracks.zone import (
    Flaws,
    Locator,
    disc_mean,
    disc_rule,
    segment_distances,
    stress_bound,
    stresses_at,
)
from fenics_rockfrac.interface.strength import critical_planes, effective_stress
from fenics_rockfrac.interface.weibull import weibull_cdf
from fenics_rockfrac.material import Material
from fenics_rockfrac.remesh import TriMesh, rectangle_sides
from fenics_rockfrac.scene import SceneError, validate

ROCK = {"E": 65e9, "nu": 0.27, "rho": 2600.0}
WEIBULL = {"m": 4.0, "s0": 4e6, "s_min": 1.1e6, "A0": 0.01}


def square_mesh(L, h, jitter=0.25, seed=0):
    """An unstructured-looking triangulation of [0, L]^2: a grid with its interior jittered."""
    n = int(round(L / h))
    xs = np.linspace(0.0, L, n + 1)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel()])
    inner = (x[:, 0] > 0) & (x[:, 0] < L) & (x[:, 1] > 0) & (x[:, 1] < L)
    x[inner] += jitter * h * np.random.default_rng(seed).uniform(-1, 1, (inner.sum(), 2))
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    b, c, d = a + n + 1, a + n + 2, a + 1
    cells = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return x, cells


def test_disc_rule_is_the_mean_over_the_disc_for_cubics():
    q, w = disc_rule()
    assert w.sum() == pytest.approx(1.0, rel=1e-14)
    assert np.all(np.linalg.norm(q, axis=1) > 0.2)  # no point at the centre (a tip)
    a, b, R = 0.3, -0.7, 0.25
    x, y = a + R * q[:, 0], b + R * q[:, 1]
    mean = lambda f: float(w @ f)  # noqa: E731
    # closed forms of the mean over the disc of radius R about (a, b)
    assert mean(x) == pytest.approx(a, rel=1e-13)
    assert mean(x * x) == pytest.approx(a * a + R * R / 4, rel=1e-13)
    assert mean(x * y) == pytest.approx(a * b, rel=1e-13)
    assert mean(x ** 3) == pytest.approx(a ** 3 + 3 * a * R * R / 4, rel=1e-13)
    assert mean(x * x * y) == pytest.approx(b * (a * a + R * R / 4), rel=1e-13)


def test_locator_finds_every_point_and_nothing_outside():
    x, cells = square_mesh(1.0, 0.05)
    mesh = TriMesh(x, cells)
    loc = Locator(mesh.x, mesh.cells)
    p = np.random.default_rng(1).uniform(-0.2, 1.2, (4000, 2))
    c, lam = loc.locate(p)
    inside = np.all((p >= 0) & (p <= 1), axis=1)
    np.testing.assert_array_equal(c >= 0, inside)
    P = mesh.x[mesh.cells[c[inside]]]
    np.testing.assert_allclose(np.einsum("ni,nik->nk", lam[inside], P), p[inside], atol=1e-13)
    assert np.all(lam[inside] >= -1e-10)
    # a guess that is right is kept, a wrong one is corrected
    c2, _ = loc.locate(p, guess=np.where(inside, c, 0))
    np.testing.assert_array_equal(c2, c)


@pytest.mark.parametrize("degree", [1, 2])
def test_dg_stress_at_points_and_disc_means_are_exact_for_a_linear_field(degree):
    """A linear stress field, projected onto DG P_p (which holds it), read back at points
    and as disc means: equal to the closed form to round-off."""
    import ufl
    from conftest import dg_problem

    from fenics_rockfrac.cracks import mirror
    from fenics_rockfrac.remesh import reorient

    pb = dg_problem({"scene": {"t_end": 1.0}, "geometry": {"h": 0.2},
                     "material": {"E": 1e9, "nu": 0.25, "rho": 1e3},
                     "numerics": {"degree": degree}})
    x, cells, _, _ = mirror.gather_mesh(pb.domain)
    mesh = TriMesh(x, cells)
    X = ufl.SpatialCoordinate(pb.space.msh)
    sxx, syy, sxy = 1e6 * (1 + X[0]), -2e6 * X[1], 0.5e6 * (X[0] - X[1])
    s0 = ufl.as_matrix([[sxx, sxy], [sxy, syy]])
    y = pb.space.project(ufl.as_vector([0.0 * X[0], 0.0 * X[0]]), s0)
    Y = reorient(mirror.gather_cells(pb.space, y), mesh.input_flipped, degree)
    loc = Locator(mesh.x, mesh.cells)
    lo, hi = mesh.x.min(axis=0), mesh.x.max(axis=0)
    p = lo + (hi - lo) * np.random.default_rng(2).uniform(0.05, 0.95, (300, 2))
    c, lam = loc.locate(p)
    got = stresses_at(Y, degree, c, lam)
    want = np.column_stack([1e6 * (1 + p[:, 0]), -2e6 * p[:, 1], 0.5e6 * (p[:, 0] - p[:, 1])])
    np.testing.assert_allclose(got, want, atol=1e-8 * 2e6)
    centres = lo + (hi - lo) * np.array([[0.5, 0.5], [0.3, 0.6]])
    m, _ = disc_mean(loc, Y, degree, centres, 0.1)
    wc = np.column_stack([1e6 * (1 + centres[:, 0]), -2e6 * centres[:, 1],
                          0.5e6 * (centres[:, 0] - centres[:, 1])])
    np.testing.assert_allclose(m, wc, atol=1e-8 * 2e6)


def test_segment_distances_against_brute_force():
    rng = np.random.default_rng(3)
    p = rng.uniform(0, 1, (500, 2))
    a, b = rng.uniform(0, 1, (40, 2)), rng.uniform(0, 1, (40, 2))
    d = b - a
    t = np.clip(np.einsum("pkj,kj->pk", p[:, None] - a[None], d) / (d * d).sum(axis=1), 0, 1)
    brute = np.linalg.norm(p[:, None] - (a[None] + t[..., None] * d[None]), axis=2).min(axis=1)
    np.testing.assert_allclose(segment_distances(p, a, b), brute, rtol=1e-12)
    near = segment_distances(p, a, b, within=0.05)
    np.testing.assert_allclose(near[brute <= 0.05], brute[brute <= 0.05], rtol=1e-12)
    assert np.all(near[brute > 0.05] > 0.05)


@pytest.mark.parametrize("model", ["l2", "mc", "mc-cutoff"])
def test_mohr_circle_bound_is_at_least_the_critical_plane_value(model):
    from fenics_rockfrac.interface.strength import model_parameters

    s = np.random.default_rng(4).normal(size=(2000, 3))
    f, par = effective_stress(model), model_parameters(model, 0.3)
    _, smax, _ = critical_planes(s[:, 0], s[:, 1], s[:, 2], f, par)
    assert np.all(stress_bound(s, f, par) >= smax - 1e-12)


def _spec(seed, zone):
    return validate({"scene": {"t_end": 1e-5}, "geometry": {"width": 0.1, "height": 0.1,
                                                            "h": 0.01},
                     "material": ROCK, "nucleation": {"enabled": True, "seed": seed,
                                                      "zone": zone, **WEIBULL}}).nucleation


def _flaws(L, h, seed, zone):
    x, cells = square_mesh(L, h, seed=seed)
    mesh = TriMesh(x, cells)
    be, _ = mesh.boundary_edges()
    return Flaws.in_body(Locator(mesh.x, mesh.cells), (mesh.x[be[:, 0]], mesh.x[be[:, 1]]),
                         zone, _spec(seed, zone))


def test_flaws_do_not_depend_on_the_mesh_and_tile_the_body_once():
    """The same flaws (positions, strengths) on three meshes of the body; one per zone^2 at
    least zone/2 inside; their strengths follow (22) for the area zone^2 (weakest link: the
    strength of a union of n squares is (22) for n zone^2)."""
    zone = 0.004
    a = _flaws(0.2, 0.02, 7, zone)
    for h in (0.01, 0.005):
        b = _flaws(0.2, h, 7, zone)
        np.testing.assert_array_equal(a.key, b.key)
        np.testing.assert_allclose(a.x, b.x, rtol=0, atol=0)
        np.testing.assert_allclose(a.sigma_bar, b.sigma_bar, rtol=0, atol=0)
    assert len(a.x) == pytest.approx((0.2 - zone) ** 2 / zone ** 2, rel=0.03)
    assert np.all((a.x >= 0.5 * zone) & (a.x <= 0.2 - 0.5 * zone))
    par = (WEIBULL["m"], WEIBULL["s0"], WEIBULL["s_min"], WEIBULL["A0"])
    u = weibull_cdf(a.sigma_bar, zone ** 2, *par)
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    assert not np.allclose(_flaws(0.2, 0.02, 8, zone).sigma_bar[:50], a.sigma_bar[:50])


def _count(h, seed, p, zone, L=0.1):
    """Nucleations at one check of a uniformly compressed square (uniaxial, p along y).

    The mesh is not refined around the new tips (that is the next steps' business and does
    not change the count of this check); it is repaired as in a run.
    """
    sc = validate({"scene": {"t_end": 1e-5}, "geometry": {"width": L, "height": L, "h": h},
                   "material": ROCK, "adapt": {"refine": False},
                   "nucleation": {"enabled": True, "model": "l2", "k": 0.3, "seed": seed,
                                  "zone": zone, **WEIBULL}})
    x, cells = square_mesh(L, h)
    sides = rectangle_sides(0.0, 0.0, L, L)
    mesh = TriMesh(x, cells, boundary_label=sides)
    mat = Material.from_young(ROCK["E"], ROCK["nu"], ROCK["rho"])
    net = CrackNetwork(mesh, sc, 1, np.array([[mat.rho, mat.lam2d, mat.mu]]), h, mat.c_d,
                       mat.c_R, sides)
    y = np.zeros((mesh.nc, 15))
    y[:, 6:] = np.tile([0.0, 0.0, -p], 3)  # sigma at the 3 nodes: xx, xy, yy
    net.check(1e-6, y, {k: np.zeros((0, 2)) for k in ("D", "eta", "gap", "s_bar")})
    return len(net.events), net


def _ci(x):
    x = np.asarray(x, dtype=float)
    return x.mean(), stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))


def test_nucleations_per_area_do_not_depend_on_h_and_meet_the_closed_form():
    """Uniform uniaxial compression p = 5 MPa (l2, k = 0.3: s_eff = p / (2k) = 8.3 MPa on
    the 45 deg planes), zone 5 mm, 8 seeds at h = 20, 10, 5 mm: the mean count at each
    resolution lies in the 95 % interval of each other's, and in that of the closed form
    sum over flaws of P_zone(s_eff) (few flaws fail, so shielding rarely acts)."""
    p, zone = 5e6, 0.005
    seeds = range(8)
    counts = {h: [_count(h, s, p, zone)[0] for s in seeds] for h in (0.02, 0.01, 0.005)}
    means = {h: _ci(c) for h, c in counts.items()}
    for h1, (m1, half1) in means.items():
        for h2, (m2, _) in means.items():
            assert abs(m1 - m2) <= half1, (h1, h2, means)
    _, net = _count(0.01, 0, p, zone)
    par = (WEIBULL["m"], WEIBULL["s0"], WEIBULL["s_min"], WEIBULL["A0"])
    want = len(net.flaws.x) * float(weibull_cdf(p / 0.6, zone ** 2, *par))
    m, half = _ci(counts[0.005])
    assert abs(m - want) <= half + 1.0, (m, half, want)
    assert 5 <= want <= 20  # the test sits in the sparse regime it describes


def test_the_zone_sets_the_count_where_the_stress_exceeds_most_strengths():
    """At p = 20 MPa nearly every flaw's strength is exceeded: the count is set by the zone
    (one flaw per zone^2, shielded within the zone of each crack), about 4x per halving of
    it, and still not by h."""
    p = 20e6
    fine = [_count(h, 0, p, 0.0025, L=0.05)[0] for h in (0.01, 0.005)]
    coarse = [_count(h, 0, p, 0.005, L=0.05)[0] for h in (0.01, 0.005)]
    assert abs(fine[0] - fine[1]) <= 0.05 * fine[0]
    assert abs(coarse[0] - coarse[1]) <= 0.05 * coarse[0]
    assert 2.5 < fine[0] / coarse[0] < 6.0


def test_no_crack_nucleates_within_the_zone_of_another():
    """Every nucleation point is farther than the zone from every crack nucleated before it
    (cracks of one check shield each other in the order they nucleate, most critical first)."""
    from fenics_rockfrac.cracks.network import END_SNAP

    _, net = _count(0.005, 0, 20e6, 0.0025, L=0.05)
    assert len(net.events) > 20
    ev = np.array([[e["x"], e["y"]] for e in net.events])
    m = net.mesh
    ce, lab = m.crack_edges()
    x0, c0 = square_mesh(0.05, 0.005)
    # a chain ends at an edge crossing up to END_SNAP of the local edge past the asked end
    snap = END_SNAP * float(np.linalg.norm(x0[c0] - x0[np.roll(c0, 1, axis=1)], axis=2).max())
    for k in range(1, len(net.events)):
        before = np.isin(lab, [c.label for c in net.cracks[:k]])
        d = segment_distances(ev[k][None], m.x[ce[before, 0]], m.x[ce[before, 1]])
        assert d[0] > net.zone - snap, (k, d[0])
        # and from the segments as asked, exactly
        a = ev[:k] - net.length * np.column_stack([np.cos(np.radians(
            [e["theta_deg"] for e in net.events[:k]])), np.sin(np.radians(
                [e["theta_deg"] for e in net.events[:k]]))])
        b = 2 * ev[:k] - a
        assert segment_distances(ev[k][None], a, b)[0] > net.zone


def test_a_zone_too_small_for_the_body_is_refused_before_work():
    with pytest.raises(SceneError, match=r"nucleation.zone = 1e-06 m: the body would hold"):
        validate({"scene": {"t_end": 1e-5}, "geometry": {"width": 0.1, "height": 0.1,
                                                         "h": 0.01},
                  "material": ROCK, "nucleation": {"enabled": True, "zone": 1e-6}})
    with pytest.raises(SceneError, match=r"nucleation.zone = 0 \(c_R tau = .* nucleation.tau"):
        validate({"scene": {"t_end": 1e-5}, "geometry": {"width": 0.1, "height": 0.1,
                                                         "h": 0.01},
                  "material": ROCK, "nucleation": {"enabled": True, "tau": 1e-10}})


def test_default_zone_is_the_rayleigh_speed_times_the_relaxation_time():
    _, net = _count(0.02, 0, 1e5, 0.0)
    mat = Material.from_young(ROCK["E"], ROCK["nu"], ROCK["rho"])
    assert net.zone == pytest.approx(mat.c_R * 1e-6, rel=1e-12)
