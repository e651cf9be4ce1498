"""The remeshing core: topology edits, crack segments on their ray, refinement, quality repair,
and the conservative transfer of a DG state (and of crack facet fields) onto the new mesh."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.spatial import Delaunay

from fenics_rockfrac.remesh import (
    BOUNDARY,
    CRACK,
    TriMesh,
    clip_triangles,
    coarsen,
    dg_element,
    flip_edges,
    insert_segment,
    rectangle_sides,
    refine_near,
    reorient,
    repair,
    run_neighbours,
    segment_size,
    smooth,
    state_energy,
    transfer,
    transfer_facet_fields,
    triangle_areas,
)
from fenics_rockfrac.remesh.refine import refine_to

LAM, MU, RHO = 1.3, 0.8, 2.1
FLOOR = 20.0


# ---- meshes ------------------------------------------------------------------------------------
@functools.lru_cache
def _gmsh_square(h: float) -> tuple[np.ndarray, np.ndarray]:
    import gmsh

    was = gmsh.isInitialized()
    if not was:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("remesh-square")
    try:
        gmsh.model.occ.addRectangle(0, 0, 0, 1, 1)
        gmsh.model.occ.synchronize()
        for k in ("Mesh.MeshSizeMin", "Mesh.MeshSizeMax"):
            gmsh.option.setNumber(k, h)
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        gmsh.model.mesh.generate(2)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        _, _, enodes = gmsh.model.mesh.getElements(2)
    finally:
        gmsh.model.remove()
        if not was:
            gmsh.finalize()
    idx = np.zeros(int(tags.max()) + 1, dtype=np.int64)
    idx[tags.astype(np.int64)] = np.arange(len(tags))
    return xyz.reshape(-1, 3)[:, :2], idx[np.asarray(enodes[0], dtype=np.int64).reshape(-1, 3)]


def gmsh_square(h: float = 0.05) -> TriMesh:
    x, c = _gmsh_square(h)
    return TriMesh(x, c, boundary_label=rectangle_sides(0, 0, 1, 1))


def jittered(n: int = 12, seed: int = 0, jit: float = 0.25) -> TriMesh:
    """Delaunay of a jittered grid on the unit square (boundary points on the sides)."""
    g = np.linspace(0, 1, n + 1)
    p = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    inner = np.all((p > 0) & (p < 1), axis=1)
    p[inner] += np.random.default_rng(seed).uniform(-jit / n, jit / n, (inner.sum(), 2))
    return TriMesh(p, Delaunay(p).simplices, boundary_label=rectangle_sides(0, 0, 1, 1))


def structured(n: int = 10, diag: str = "right") -> TriMesh:
    g = np.linspace(0, 1, n + 1)
    p = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    cells = []
    for j in range(n):
        for i in range(n):
            a, b, c, d = j * (n + 1) + i, j * (n + 1) + i + 1, (j + 1) * (n + 1) + i + 1, \
                (j + 1) * (n + 1) + i
            if diag == "right" or (diag == "alt" and (i + j) % 2 == 0):
                cells += [(a, b, c), (a, c, d)]
            else:
                cells += [(a, b, d), (b, c, d)]
    return TriMesh(p, np.array(cells), boundary_label=rectangle_sides(0, 0, 1, 1))


def centre_vertex(m: TriMesh, at=(0.5, 0.5)) -> int:
    return int(np.argmin(np.linalg.norm(m.x - np.asarray(at), axis=1)))


# ---- states ------------------------------------------------------------------------------------
def nodes(m: TriMesh, p: int) -> np.ndarray:
    """Physical positions of the DG nodes of every cell (nc, nb, 2)."""
    X = dg_element(p).points
    T = m.triangles()
    return T[:, None, 0] + X[None, :, :1] * (T[:, None, 1] - T[:, None, 0]) \
        + X[None, :, 1:] * (T[:, None, 2] - T[:, None, 0])


def polynomial_state(m: TriMesh, p: int, deg: int, seed: int = 0) -> np.ndarray:
    """A random polynomial field of total degree ``deg`` (5 components, mean about 1) at the
    nodes, in the (v node-major, sigma node-major) layout."""
    rng = np.random.default_rng(seed)
    X = nodes(m, p)
    vals = np.ones(X.shape[:2] + (5,))
    for comp in range(5):
        for i in range(deg + 1):
            for j in range(deg + 1 - i):
                vals[..., comp] += rng.uniform(-1, 1) * X[..., 0] ** i * X[..., 1] ** j
    nc = m.nc
    return np.concatenate([vals[..., :2].reshape(nc, -1), vals[..., 2:].reshape(nc, -1)], axis=1)


def random_state(m: TriMesh, p: int, seed: int = 0) -> np.ndarray:
    """Discontinuous: independent random coefficients per cell (mean 1)."""
    nb = dg_element(p).dim
    return 1.0 + np.random.default_rng(seed).uniform(-1, 1, (m.nc, 5 * nb))


def uniform_state(m: TriMesh, p: int) -> np.ndarray:
    nb = dg_element(p).dim
    row = np.concatenate([np.tile([0.3, -0.4], nb), np.tile([1.0, -2.0, 0.5], nb)])
    return np.tile(row, (m.nc, 1))


def energy(m: TriMesh, U: np.ndarray, p: int) -> dict:
    return state_energy(m, U, p, LAM, MU, RHO)


# ---- checks ------------------------------------------------------------------------------------
def constrained(m: TriMesh) -> dict[tuple[int, int], np.ndarray]:
    """Constrained edges as segments (k, 2, 2), grouped by (kind, label)."""
    c, j = np.nonzero(m.edge_kind != 0)
    a, b = m.cells[c, (j + 1) % 3], m.cells[c, (j + 2) % 3]
    keep = (m.edge_kind[c, j] == BOUNDARY) | (a < b)  # interior edges once
    kind, lab = m.edge_kind[c, j][keep], m.edge_label[c, j][keep]
    seg = np.stack([m.x[a[keep]], m.x[b[keep]]], axis=1)
    return {(int(k), int(lb)): seg[(kind == k) & (lab == lb)]
            for k, lb in {(int(k), int(lb)) for k, lb in zip(kind, lab, strict=True)}}


def on_segments(P: np.ndarray, S: np.ndarray, tol: float) -> np.ndarray:
    """Whether each point P (k, 2) lies on one of the segments S (m, 2, 2)."""
    a, e = S[:, 0], S[:, 1] - S[:, 0]
    r = P[:, None, :] - a[None]
    t = np.sum(r * e, axis=2) / np.sum(e * e, axis=1)
    d = np.linalg.norm(r - np.clip(t, 0, 1)[..., None] * e, axis=2)
    return np.any(d < tol, axis=1)


def assert_valid(old: TriMesh, new: TriMesh, new_cracks: set[int] = frozenset()) -> None:
    """Conforming and valid, area kept, and every old constrained edge a union of new ones."""
    new.check()
    assert abs(new.areas().sum() - old.areas().sum()) <= 1e-14 * old.areas().sum()
    h = float(old.diameters().max())
    before, after = constrained(old), constrained(new)
    for key, S in before.items():
        L_old = np.linalg.norm(S[:, 1] - S[:, 0], axis=1).sum()
        T = after[key]
        if key[0] == CRACK and key[1] in new_cracks:
            T = T[on_segments(T.mean(axis=1), S, 1e-12 * h)]  # the old part of this crack
        L_new = np.linalg.norm(T[:, 1] - T[:, 0], axis=1).sum()
        assert L_new == pytest.approx(L_old, rel=1e-13), key
        for end in (0, 1):
            assert on_segments(T[:, end], S, 1e-12 * h).all(), key


def assert_conservative(old: TriMesh, new: TriMesh, p: int) -> dict:
    """Uniform and degree-p states kept exactly, momentum of any state kept, no energy gained.

    Returns the relative energy change of a random discontinuous and of a smooth state.
    """
    U = uniform_state(old, p)
    V = transfer(old, new, U, p)
    np.testing.assert_allclose(V, uniform_state(new, p), rtol=1e-13, atol=1e-13 * 2.0)
    P = polynomial_state(old, p, p, seed=3)
    np.testing.assert_allclose(transfer(old, new, P, p), polynomial_state(new, p, p, seed=3),
                               rtol=0, atol=1e-12 * np.abs(P).max())
    out = {}
    for name, W in (("random", random_state(old, p, seed=4)),
                    ("smooth", polynomial_state(old, p, p + 2, seed=5))):
        e0 = energy(old, W, p)
        e1 = energy(new, transfer(old, new, W, p), p)
        scale = RHO * old.areas().sum() * np.abs(W).max()
        assert np.abs(e1["momentum"] - e0["momentum"]).max() <= 1e-12 * scale, name
        assert e1["total"] <= e0["total"] * (1 + 1e-13), name
        out[name] = (e1["total"] - e0["total"]) / e0["total"]
    return out


# ---- the mesh and its primitives ---------------------------------------------------------------
def test_build_tags_ids_and_reorientation():
    m = jittered(6)
    m.check()
    _, labels = m.boundary_edges()
    assert set(labels.tolist()) == {1, 2, 3, 4} and len(labels) == 24
    assert np.all(m.areas() > 0)
    # clockwise input is reoriented; ids are the input order
    x, c = m.x.copy(), m.cells[:, ::-1].copy()
    m2 = TriMesh(x, c, vid=np.arange(len(x)) + 100)
    m2.check()
    assert np.all(m2.areas() > 0) and m2.vid[0] == 100
    v = centre_vertex(m)
    ring, cells, closed = m.ring(v)
    assert closed and len(ring) == len(cells) >= 3
    ang = np.unwrap(np.arctan2(*(m.x[ring] - m.x[v]).T[::-1]))
    assert np.all(np.diff(ang) > 0)  # counter-clockwise


@pytest.mark.parametrize("p", [1, 2, 3])
def test_clockwise_input_cells_and_their_coefficients_are_reoriented(p):
    ref = jittered(5, seed=4)
    x = ref.x.copy()
    cells = ref.cells.copy()
    cw = np.arange(len(cells)) % 2 == 0
    cells[cw] = cells[cw][:, ::-1]  # half the cells clockwise, as DOLFINx may give them
    X = dg_element(p).points
    T = x[cells]
    N = T[:, None, 0] + X[None, :, :1] * (T[:, None, 1] - T[:, None, 0]) \
        + X[None, :, 1:] * (T[:, None, 2] - T[:, None, 0])
    f = np.stack([1 + N[..., 0] ** p, N[..., 1], N[..., 0] * N[..., 1], 2 - N[..., 1] ** p,
                  N[..., 0]], axis=-1)  # 5 components at the input cells' nodes
    given = np.concatenate([f[..., :2].reshape(len(cells), -1),
                            f[..., 2:].reshape(len(cells), -1)], axis=1)
    m = TriMesh(x, cells)
    assert np.array_equal(m.input_flipped, cw)
    mine = reorient(given, m.input_flipped, p)
    N = nodes(m, p)
    g = np.stack([1 + N[..., 0] ** p, N[..., 1], N[..., 0] * N[..., 1], 2 - N[..., 1] ** p,
                  N[..., 0]], axis=-1)
    want = np.concatenate([g[..., :2].reshape(m.nc, -1), g[..., 2:].reshape(m.nc, -1)], axis=1)
    np.testing.assert_allclose(mine, want, atol=1e-14)
    np.testing.assert_allclose(reorient(mine, m.input_flipped, p), given, atol=1e-14)


def test_split_edge_interior_boundary_and_crack_keep_tags_and_state():
    m = structured(4)
    m.set_edge_tag(6, 12, CRACK, 5)  # a diagonal of the structured mesh
    old = m.copy()
    v, ch = m.split_edge(6, 12, 0.3 * m.x[6] + 0.7 * m.x[12])
    assert len(ch.removed) == 2 and len(ch.added) == 4 and ch.new_vertices.tolist() == [m.vid[v]]
    assert m.edge_tag(6, v) == (CRACK, 5) and m.edge_tag(v, 12) == (CRACK, 5)
    assert m.edge_parent[(int(m.vid[6]), int(m.vid[v]))] == (6, 12)
    b, ch = m.split_edge(1, 2, [1.5 / 4, 0.0])
    assert m.edge_tag(1, b) == (BOUNDARY, 3) and len(ch.added) == 2
    f, _ = m.split_edge(7, 8, 0.5 * (m.x[7] + m.x[8]))
    assert m.edge_tag(7, f) == (0, 0)
    assert_valid(old, m, {5})
    for p in (1, 2, 3):
        W = random_state(old, p)
        e0, e1 = energy(old, W, p), energy(m, transfer(old, m, W, p), p)
        # every child lies inside its parent: the transfer is exact, energy included
        assert e1["total"] == pytest.approx(e0["total"], rel=1e-13)
        assert_conservative(old, m, p)
    with pytest.raises(ValueError, match="not inside"):
        m.split_edge(0, 1, [0.1, 0.05])


def test_split_cell_flip_and_move_primitives():
    m = jittered(5, seed=2)
    old = m.copy()
    c = 3
    v, ch = m.split_cell(c, m.triangles([c])[0].mean(axis=0))
    assert len(ch.added) == 3 and m.parents(int(ch.added[0])).tolist() == [old.cid[c]]
    a, b = int(m.cells[0, 1]), int(m.cells[0, 2])
    if m.flip_pair(a, b) is not None:
        m.flip(a, b)
    with pytest.raises(ValueError):
        m.flip(0, 1)  # a boundary edge
    w = centre_vertex(m)
    far = m.x[w] + [0.5, 0.0]
    assert m.move_vertex(w, far) is None  # would invert cells: refused, nothing changed
    assert m.move_vertex(w, m.x[w] + [0.01, 0.005]) is not None
    assert_valid(old, m)
    assert_conservative(old, m, 2)


# ---- crack segments ----------------------------------------------------------------------------
def _check_chain(m: TriMesh, start_xy: np.ndarray, theta: float, res, length: float,
                 label: int) -> None:
    d = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-d[1], d[0]])
    h = float(m.diameters().max())
    X = m.x[res.vertices]
    assert np.abs((X - start_xy) @ n).max() <= 1e-12 * h  # every chain vertex on the ray
    assert np.all(np.diff((X - start_xy) @ d) > 0)  # in order, forward
    for a, b in res.edges:
        assert m.edge_tag(a, b) == (CRACK, label)
    assert res.edges == list(zip(res.vertices[:-1], res.vertices[1:], strict=True))
    if res.stop == "length":
        assert abs(res.length - length) <= 0.2 * h
    else:
        assert res.stop == "boundary" and res.length < length + 0.2 * h
        assert m.vertex_constraints(res.vertices[-1])[0]


MESHES = {
    "gmsh": lambda: gmsh_square(0.05),
    "jittered-0": lambda: jittered(16, seed=0),
    "jittered-1": lambda: jittered(16, seed=1),
    "right": lambda: structured(16, "right"),
    "left": lambda: structured(16, "left"),
    "alt": lambda: structured(16, "alt"),
}


CASES = [(mesh, deg) for mesh in MESHES for deg in (45.0, 36.65, 200.0)] + [
    (mesh, deg) for mesh in ("right", "left", "alt") for deg in (0.0, 90.0, 123.4, 315.0)]


@pytest.mark.parametrize("mesh, deg", CASES)
def test_insert_segment_lies_on_the_ray_and_repairs_above_the_floor(mesh, deg):
    m = MESHES[mesh]()
    q0 = float(m.min_angles().min())
    old = m.copy()
    v = centre_vertex(m)
    start, theta = m.x[v].copy(), math.radians(deg)
    res = insert_segment(m, v, theta, 0.3, crack_id=7)
    _check_chain(m, start, theta, res, 0.3, 7)
    repair(m, FLOOR, slide=np.array(res.vertices[1:-1]))
    _check_chain(m, start, theta, res, 0.3, 7)  # sliding kept the chain on its ray
    assert float(m.min_angles().min()) >= min(FLOOR, q0) - 1e-9
    assert_valid(old, m, {7})
    assert_conservative(old, m, 2)


def test_insert_segment_stops_at_the_boundary():
    m = gmsh_square(0.05)
    old = m.copy()
    v = centre_vertex(m)
    res = insert_segment(m, v, math.radians(36.65), 5.0, crack_id=1)
    assert res.stop == "boundary"
    end = m.x[res.vertices[-1]]
    assert min(end.min(), 1 - end.max()) <= 1e-15  # on a side
    _check_chain(m, old.x[v], math.radians(36.65), res, 5.0, 1)
    assert_valid(old, m, {1})


def test_insert_segment_exact_length_and_existing_edges():
    m = structured(10, "right")
    v = centre_vertex(m)
    res = insert_segment(m, v, math.radians(45.0), 0.2 * math.sqrt(2), 1, end_snap=0.0)
    assert res.change.new_vertices.size == 0 and len(res.edges) == 2  # the diagonals
    assert res.length == pytest.approx(0.2 * math.sqrt(2), rel=1e-14)
    m = jittered(10, seed=3)
    v = centre_vertex(m)
    res = insert_segment(m, v, 1.0, 0.237, 2, end_snap=0.0)
    assert res.stop == "length" and res.length == pytest.approx(0.237, rel=1e-13)


def test_a_vertex_near_the_ray_is_moved_onto_it_and_a_boundary_vertex_slides():
    m = structured(10, "right")
    old = m.copy()
    v = centre_vertex(m)
    theta = math.atan2(0.11, 0.5)  # ends on x = 1 at y = 0.61, next to the vertex (1, 0.6)
    res = insert_segment(m, v, theta, 2.0, 1)
    assert res.stop == "boundary" and len(res.moved) >= 1
    last = res.vertices[-1]
    assert m.vid[last] in res.moved and old.x[last].tolist() == pytest.approx([1.0, 0.6])
    assert m.x[last, 0] == 1.0 and m.x[last, 1] == pytest.approx(0.61, abs=1e-15)
    _check_chain(m, old.x[v], theta, res, 2.0, 1)
    moved = np.flatnonzero(np.isin(m.vid, res.moved))
    assert np.all(np.linalg.norm(m.x[moved] - old.x[moved], axis=1) < 0.25 * 0.1 * 1.5)
    assert_valid(old, m, {1})
    assert_conservative(old, m, 2)


def test_a_ray_from_the_boundary_pointing_out_is_blocked():
    m = structured(6)
    v = centre_vertex(m, (0.0, 0.5))
    res = insert_segment(m, v, math.pi, 0.3, 1)
    assert res.stop == "blocked" and res.edges == []


def test_join_angle_joins_a_crack_vertex_instead_of_cutting_next_to_it():
    def two_cracks(join_angle):
        m = structured(10, "right")
        first = insert_segment(m, centre_vertex(m, (0.5, 0.2)), math.pi / 2, 0.6, 1)
        assert first.change.new_vertices.size == 0  # along the vertical edges
        nv = m.nv
        w = centre_vertex(m, (0.2, 0.4))
        return m, nv, insert_segment(m, w, math.atan2(0.01, 0.3), 1.0, 2,
                                     join_angle=join_angle)

    m, nv, cut = two_cracks(0.0)
    assert cut.stop == "coalescence" and cut.joined == 1 and cut.max_offset < 1e-15
    assert m.x[cut.vertices[-1]].tolist() == pytest.approx([0.5, 0.41], abs=1e-15)
    m, nv, joined = two_cracks(5.0)
    assert joined.stop == "coalescence" and joined.joined == 1
    assert m.x[joined.vertices[-1]].tolist() == pytest.approx([0.5, 0.4], abs=1e-15)
    off = 0.3 * math.sin(math.atan2(0.01, 0.3))  # the joined vertex's distance from the ray
    assert joined.max_offset == pytest.approx(off, rel=1e-12)  # reported, as documented


@pytest.mark.parametrize("off_deg", [0.5, 1.4, 3.0])
def test_a_ray_back_along_a_crack_joins_it_and_never_takes_its_edges(off_deg):
    """From a vertex of crack 1, a ray a little off the crack itself (as a tip that meets a
    fresh branch and turns back along it): the join is a coalescence at the start, and every
    edge of crack 1 keeps its label (the chain used to relabel the joined edge, which could
    leave a crack with no edge at all)."""
    m = structured(10, "right")
    insert_segment(m, centre_vertex(m, (0.5, 0.2)), math.pi / 2, 0.6, 1)
    _, lab = m.crack_edges()
    before = int(np.sum(lab == 1))
    res = insert_segment(m, centre_vertex(m, (0.5, 0.5)), math.radians(-90 + off_deg), 0.2, 2,
                         join_angle=5.0)
    assert res.stop == "coalescence" and res.joined == 1 and len(res.vertices) == 1
    _, lab = m.crack_edges()
    assert int(np.sum(lab == 1)) == before == 6 and not np.any(lab == 2)


def _network_insert(m: TriMesh, v: int, theta: float, length: float, label: int,
                    h_tip: float):
    """insert_segment with the options the crack network uses for a tip size h_tip."""
    from fenics_rockfrac.cracks.network import END_SNAP, JOIN_DEG, JOIN_DIST, MIN_EDGE

    return insert_segment(m, v, theta, length, label, join_angle=JOIN_DEG,
                          join_dist=JOIN_DIST * h_tip, end_snap=END_SNAP,
                          min_edge=MIN_EDGE * h_tip)


@pytest.mark.parametrize("start, offset", [((0.495, 0.505), 0.3), ((0.495, 0.505), 0.9),
                                           ((0.4975, 0.5025), 0.1)])
@pytest.mark.parametrize("side", [1, -1])
def test_a_ray_passing_close_to_a_crack_tip_joins_it_and_leaves_no_tiny_cell(start, offset,
                                                                              side):
    """A tip that starts near the tip of another crack (a vertex that cannot move), its ray
    passing it a small offset (fractions of JOIN_DIST h_tip) away, more than the join angle
    off as seen from a start that close: the crossings of the other tip's fan edges used to
    split them as close to it as the offset, leaving cells that small (0.5 mm cells in a run with a
    5 mm h_tip were cut again by later checks, down to 250x below h_tip and a 100x smaller
    time step). Within JOIN_DIST h_tip of a crossing the vertex is joined (a coalescence,
    its offset reported), so no new cell is smaller than that."""
    from fenics_rockfrac.cracks.network import JOIN_DEG, JOIN_DIST

    h_tip = 0.1  # the mesh's cell size
    m = structured(10, "right")
    insert_segment(m, centre_vertex(m, (0.5, 0.2)), math.pi / 2, 0.3, 1)
    q = centre_vertex(m, (0.5, 0.5))  # the tip of crack 1
    P, p = m.triangles(), np.asarray(start)
    e = np.roll(P, -1, axis=1) - P
    r = p - P
    inside = np.all(e[..., 0] * r[..., 1] - e[..., 1] * r[..., 0] > 0, axis=1)
    s, _ = m.split_cell(int(np.flatnonzero(inside)[0]), p)  # the other tip
    old = m.copy()
    d = m.x[q] - m.x[s]
    off = offset * JOIN_DIST * h_tip
    dev = math.asin(off / np.linalg.norm(d))
    assert math.degrees(dev) > JOIN_DEG  # beyond the join angle
    res = _network_insert(m, s, math.atan2(d[1], d[0]) + side * dev, 0.3, 2, h_tip)
    assert_valid(old, m, {2})
    assert m.diameters().min() >= JOIN_DIST * h_tip
    assert res.stop == "coalescence" and res.joined == 1 and res.vertices[-1] == q
    assert res.max_offset == pytest.approx(off, rel=1e-9) and off <= JOIN_DIST * h_tip
    assert_conservative(old, m, 1)


@pytest.mark.parametrize("off_deg", [0.05, 0.5, 1.5])
def test_a_ray_a_little_off_a_crack_edge_to_a_tip_joins_it_without_a_sliver(off_deg):
    """From the start v of a one-edge crack (v, q), a ray within the join angle of that edge:
    q's only crack edge leads back to v, so q was no coalescence and no join was tried: the
    ray cut the far edge of the cell beside (v, q) next to q, a sliver as thin as the angle
    (in a run, 1.6e-6 m beside a 1.5 mm crack edge). Now a join along (v, q): a coalescence
    at v, nothing inserted, crack 1 kept."""
    m = structured(10, "right")
    v = centre_vertex(m, (0.5, 0.5))
    first = insert_segment(m, v, math.pi / 4, math.sqrt(2) * 0.1, 1)  # along a diagonal
    assert len(first.edges) == 1 and first.change.new_vertices.size == 0
    old = m.copy()
    res = _network_insert(m, v, math.radians(45 + off_deg), 0.3, 2, 0.1)
    T = m.triangles()
    assert np.min(2 * triangle_areas(T) / m.diameters()) >= 0.5 * 0.1  # the mesh's own
    assert res.stop == "coalescence" and res.joined == 1 and res.edges == []
    assert m.nv == old.nv and m.nc == old.nc
    _, lab = m.crack_edges()
    assert lab.tolist() == [1]


def test_material_boundaries_are_never_flipped_smoothed_or_mixed():
    m = structured(8, "alt")
    m.x[:] += np.random.default_rng(0).uniform(-0.02, 0.02, m.x.shape) * np.all(
        (m.x > 0) & (m.x < 1) & (np.abs(m.x[:, :1] - 0.5) > 1e-9), axis=1)[:, None]
    mat = (m.triangles().mean(axis=1)[:, 0] > 0.5).astype(int)
    m = TriMesh(m.x, m.cells, mat=mat, boundary_label=rectangle_sides(0, 0, 1, 1))
    on_line = np.flatnonzero(np.abs(m.x[:, 0] - 0.5) < 1e-12)
    old = m.copy()
    insert_segment(m, centre_vertex(m, (0.3, 0.3)), 0.6, 0.5, 1)  # crosses x = 0.5
    flip_edges(m)
    smooth(m)
    np.testing.assert_array_equal(m.x[on_line], old.x[on_line])
    side = m.triangles().mean(axis=1)[:, 0] > 0.5
    np.testing.assert_array_equal(m.mat, side.astype(int))  # every cell one material
    rho_o, rho_n = np.where(old.mat == 1, 3.0, 1.0), np.where(m.mat == 1, 3.0, 1.0)
    for W in (random_state(old, 2), polynomial_state(old, 2, 4)):
        e0 = state_energy(old, W, 2, LAM, MU, rho_o)
        e1 = state_energy(m, transfer(old, m, W, 2), 2, LAM, MU, rho_n)
        assert np.abs(e1["momentum"] - e0["momentum"]).max() <= 1e-12 * np.abs(W).max()
        assert e1["total"] <= e0["total"] * (1 + 1e-13)
    assert_valid(old, m, {1})


def test_coalescence_splits_the_other_crack_and_its_facet_fields_follow():
    p = 2
    m = gmsh_square(0.05)
    v = centre_vertex(m, (0.5, 0.2))
    first = insert_segment(m, v, math.pi / 2, 0.6, crack_id=1)  # vertical, x = 0.5
    repair(m, FLOOR, slide=np.array(first.vertices[1:-1]))
    old = m.copy()
    # facet fields: a linear profile along y (exact under the interpolant), and random values
    xi = np.array([0.5 - math.sqrt(15) / 10, 0.5, 0.5 + math.sqrt(15) / 10])
    edges, _ = old.crack_edges()
    y = old.x[edges[:, 0], 1][:, None] * (1 - xi) + old.x[edges[:, 1], 1][:, None] * xi
    fields = {"D": 0.2 + y, "gap": np.random.default_rng(0).uniform(-1, 1, y.shape)}
    w = centre_vertex(m, (0.2, 0.35))
    second = insert_segment(m, w, math.radians(20.0), 1.0, crack_id=2)
    assert second.stop == "coalescence" and second.joined == 1
    hit = m.x[second.vertices[-1]]
    assert abs(hit[0] - 0.5) <= 1e-15 and hit[1] > 0.35
    assert_valid(old, m, {2})
    new, fresh = transfer_facet_fields(old, m, fields, p)
    ne, labels = m.crack_edges()
    assert np.array_equal(fresh, labels == 2)  # only the new crack has no parent data
    yn = m.x[ne[:, 0], 1][:, None] * (1 - xi) + m.x[ne[:, 1], 1][:, None] * xi
    np.testing.assert_allclose(new["D"][~fresh], 0.2 + yn[~fresh], rtol=1e-13)
    # the interpolant keeps each parent edge's integral: so the whole crack's
    wq = np.array([5, 8, 5]) / 18
    lo = np.linalg.norm(old.x[edges[:, 1]] - old.x[edges[:, 0]], axis=1)
    ln = np.linalg.norm(m.x[ne[:, 1]] - m.x[ne[:, 0]], axis=1)
    assert (new["gap"][~fresh] @ wq) @ ln[~fresh] == pytest.approx((fields["gap"] @ wq) @ lo,
                                                                   rel=1e-12)
    const, _ = transfer_facet_fields(old, m, fields, p, mode="constant")
    assert (const["gap"][~fresh] @ wq) @ ln[~fresh] == pytest.approx((fields["gap"] @ wq) @ lo,
                                                                     rel=1e-12)
    assert const["D"].max() <= fields["D"].max() + 1e-15  # no new extremes


# ---- refinement --------------------------------------------------------------------------------
def test_refine_to_h_over_8_around_a_tip_grades_and_keeps_the_state_exactly():
    m = gmsh_square(0.1)
    h = float(m.diameters().max())
    q0 = float(m.min_angles().min())
    old = m.copy()
    tip, R = np.array([0.43, 0.57]), 0.1
    refine_near(m, tips=tip[None], h_tip=h / 8, radius=R, grading=0.5)
    from fenics_rockfrac.remesh.refine import _point_triangle_distance

    near = _point_triangle_distance(tip, m.triangles()) <= R  # every cell meeting the disk
    assert near.sum() > 100 and m.diameters()[near].max() <= h / 8
    # grading: across every interior edge the two cells' diameters differ by <= 2x
    c, j = np.nonzero(m.nbr >= 0)
    ratio = m.diameters()[c] / m.diameters()[m.nbr[c, j]]
    assert ratio.max() <= 2.0 + 1e-9  # measured: 2.00 for grading 0.25-1, h 0.05-0.2
    # longest-edge bisection keeps every angle >= half the initial smallest one (here: 30 deg)
    assert m.min_angles().min() >= max(q0 / 2, FLOOR)
    assert_valid(old, m)
    for p in (1, 2, 3):
        W = random_state(old, p)
        e0, e1 = energy(old, W, p), energy(m, transfer(old, m, W, p), p)
        assert e1["total"] == pytest.approx(e0["total"], rel=1e-13)  # children in parents
        assert np.allclose(e1["momentum"], e0["momentum"], rtol=1e-13)
        assert_conservative(old, m, p)


def test_refine_along_a_crack_bisects_it_and_carries_the_facet_fields():
    p = 1
    m = gmsh_square(0.1)
    v = centre_vertex(m, (0.3, 0.3))
    res = insert_segment(m, v, math.radians(36.65), 0.4, 3)
    old = m.copy()
    edges, _ = old.crack_edges()
    xi = np.array([0.5 - 0.5 / math.sqrt(3), 0.5 + 0.5 / math.sqrt(3)])
    X = old.x[edges[:, 0]][:, None] * (1 - xi[:, None]) + old.x[edges[:, 1]][:, None] * xi[:, None]
    fields = {"s_bar": 1.0 + X[..., 0] - 2 * X[..., 1]}  # linear: carried exactly
    h = float(old.diameters().max())
    segs = m.x[np.array(res.edges)]
    refine_to(m, segment_size(segs, h / 4, 0.05, 0.5))
    T = m.triangles()
    from fenics_rockfrac.remesh.refine import _segment_triangle_distance

    d = np.min([_segment_triangle_distance(a, b, T) for a, b in segs], axis=0)
    assert m.diameters()[d <= 0.05].max() <= h / 4
    assert_valid(old, m, set())
    new, fresh = transfer_facet_fields(old, m, fields, p)
    ne, _ = m.crack_edges()
    assert len(ne) > len(edges) and not fresh.any()
    Xn = m.x[ne[:, 0]][:, None] * (1 - xi[:, None]) + m.x[ne[:, 1]][:, None] * xi[:, None]
    np.testing.assert_allclose(new["s_bar"], 1.0 + Xn[..., 0] - 2 * Xn[..., 1], rtol=1e-13)


# ---- quality -----------------------------------------------------------------------------------
def test_flips_raise_the_minimum_angle_and_leave_no_improving_flip():
    m = jittered(12, seed=5, jit=0.45)
    # a bad triangulation of the same points: flip some Delaunay edges the wrong way
    rng = np.random.default_rng(1)
    for c in rng.choice(m.nc, 60, replace=False):
        if c < m.nc:
            a, b = int(m.cells[c, 1]), int(m.cells[c, 2])
            if m.flip_pair(a, b) is not None:
                m.flip(a, b)
    q_bad = float(m.min_angles().min())
    old = m.copy()
    ch = flip_edges(m)
    assert len(ch.added) > 0 and m.min_angles().min() > q_bad
    from fenics_rockfrac.remesh.quality import _flip_gain

    assert len(_flip_gain(m, np.arange(m.nc))[0]) == 0  # locally max-min everywhere
    assert_valid(old, m)
    for p in (1, 2, 3):
        assert_conservative(old, m, p)


def test_smoothing_moves_only_free_vertices_and_raises_quality():
    m = jittered(12, seed=6, jit=0.4)
    v = centre_vertex(m, (0.3, 0.6))
    res = insert_segment(m, v, 0.3, 0.4, 1)
    m.locked[centre_vertex(m, (0.7, 0.3))] = True
    fixed = np.array([u for u in range(m.nv) if not m.is_free_vertex(u)])
    x_fixed = m.x[fixed].copy()
    q0 = float(m.min_angles().min())
    old = m.copy()
    ch = smooth(m, min_angle_floor=30.0)
    assert len(ch.moved_vertices) > 0
    np.testing.assert_array_equal(m.x[fixed], x_fixed)
    assert float(m.min_angles().min()) >= q0
    assert_valid(old, m, {1})
    for p in (1, 2, 3):
        assert_conservative(old, m, p)
    assert res.stop == "length"


def test_coarsen_collapses_toward_the_target_size_away_from_cracks():
    m = gmsh_square(0.1)
    refine_near(m, tips=np.array([[0.5, 0.5]]), h_tip=0.02, radius=0.2)
    v = centre_vertex(m, (0.5, 0.5))
    insert_segment(m, v, 0.0, 0.2, 4)
    n_fine = m.nc
    old = m.copy()
    ch, vmap = coarsen(m, lambda T: np.full(len(T), 0.1), min_angle_floor=FLOOR)
    assert m.nc < 0.7 * n_fine and len(ch.removed) > 0
    assert float(m.min_angles().min()) >= min(FLOOR, float(old.min_angles().min())) - 1e-9
    assert_valid(old, m, set())
    kept = vmap >= 0
    assert kept.sum() == m.nv and np.array_equal(np.sort(vmap[kept]), np.arange(m.nv))
    np.testing.assert_array_equal(m.vid[vmap[kept]], old.vid[kept])  # the map follows the ids
    assert_conservative(old, m, 2)


# ---- transfer ----------------------------------------------------------------------------------
# the package's earlier one-polygon-at-a-time clipper, kept here as the reference
def polygon_area(P: np.ndarray) -> float:
    """Signed area of a polygon (n, 2), counter-clockwise positive."""
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(x[:-1] @ y[1:] - y[:-1] @ x[1:] + x[-1] * y[0] - y[-1] * x[0])


def _ccw(T: np.ndarray) -> np.ndarray:
    return T if polygon_area(T) > 0 else T[::-1]


def clip(subject: np.ndarray, clipper: np.ndarray) -> np.ndarray:
    """Intersection of a convex polygon with a convex polygon (Sutherland-Hodgman)."""
    out = _ccw(np.asarray(subject, dtype=float))
    C = _ccw(np.asarray(clipper, dtype=float))
    for k in range(len(C)):
        a, b = C[k], C[(k + 1) % len(C)]
        if len(out) == 0:
            break
        inp, out = out, []
        e = b - a

        def side(p: np.ndarray, a: np.ndarray = a, e: np.ndarray = e) -> float:
            return e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0])

        for i in range(len(inp)):
            p, q = inp[i], inp[(i + 1) % len(inp)]
            sp, sq = side(p), side(q)
            if sq >= 0:
                if sp < 0:
                    out.append(p + (q - p) * (sp / (sp - sq)))
                out.append(q)
            elif sp >= 0:
                out.append(p + (q - p) * (sp / (sp - sq)))
        out = np.array(out) if out else np.zeros((0, 2))
    return out


def test_vectorised_clipping_matches_the_reference_clipper():
    rng = np.random.default_rng(0)
    S = rng.uniform(0, 1, (300, 3, 2))
    C = rng.uniform(0, 1, (300, 3, 2))
    for T in (S, C):  # counter-clockwise
        flip = (T[:, 1, 0] - T[:, 0, 0]) * (T[:, 2, 1] - T[:, 0, 1]) \
            - (T[:, 1, 1] - T[:, 0, 1]) * (T[:, 2, 0] - T[:, 0, 0]) < 0
        T[flip] = T[flip][:, ::-1]
    S[:20], C[20:40] = C[:20], S[20:40] * 0.5 + 0.25 * S[20:40].mean(axis=1, keepdims=True)
    poly, count = clip_triangles(S, C)
    for k in range(len(S)):
        ref = clip(S[k], C[k])
        area = polygon_area(poly[k, : count[k]]) if count[k] >= 3 else 0.0
        assert area == pytest.approx(polygon_area(ref) if len(ref) >= 3 else 0.0, abs=1e-14)


@pytest.mark.parametrize("p", [1, 2, 3])
def test_transfer_on_random_meshes_after_a_combined_sequence(p):
    """Insert a crack, refine at its tip, repair, coarsen elsewhere: one transfer from the
    original mesh to the final one keeps everything it should."""
    m = jittered(14, seed=p)
    old = m.copy()
    v = centre_vertex(m, (0.35, 0.4))
    res = insert_segment(m, v, math.radians(36.65), 0.3, 1)
    refine_near(m, tips=m.x[[res.vertices[-1]]], h_tip=1 / 14 / 8, radius=0.05)
    repair(m, FLOOR, slide=np.array(res.vertices[1:-1]))
    assert_valid(old, m, {1})
    rel = assert_conservative(old, m, p)
    assert rel["smooth"] > -1e-3  # a resolved field loses little


def test_transfer_weights_momentum_density_across_material_maps():
    m = jittered(8, seed=9)
    old = m.copy()
    insert_segment(m, centre_vertex(m), 0.5, 0.3, 1)
    flip_edges(m)
    rho_old = np.where(old.triangles().mean(axis=1)[:, 0] < 0.5, 1.0, 3.0)
    rho_new = np.where(m.triangles().mean(axis=1)[:, 0] < 0.5, 1.0, 3.0)
    W = random_state(old, 2)
    V = transfer(old, m, W, 2, rho_old=rho_old, rho_new=rho_new)
    e0 = state_energy(old, W, 2, LAM, MU, rho_old)
    e1 = state_energy(m, V, 2, LAM, MU, rho_new)
    assert np.abs(e1["momentum"] - e0["momentum"]).max() <= 1e-12 * np.abs(e0["momentum"]).max()


def test_forget_history_keeps_later_transfers_and_refuses_earlier_ones():
    m = jittered(8, seed=1)
    before = m.copy()
    insert_segment(m, centre_vertex(m), 0.3, 0.3, 1)
    flip_edges(m)
    m.forget_history()
    after = m.copy()
    smooth(m)
    refine_near(m, tips=np.array([[0.5, 0.5]]), h_tip=0.02, radius=0.05)
    assert_conservative(after, m, 2)
    with pytest.raises(ValueError, match="descend"):
        transfer(before, m, uniform_state(before, 1), 1)


def test_state_energy_of_a_uniform_state():
    m = jittered(5)
    p = 2
    U = uniform_state(m, p)
    e = state_energy(m, U, p, LAM, MU, RHO)
    s = np.array([1.0, -2.0, 0.5])  # xx, xy, yy
    nu = LAM / (2 * (LAM + MU))
    w = (s[0] ** 2 + 2 * s[1] ** 2 + s[2] ** 2 - nu * (s[0] + s[2]) ** 2) / (2 * MU)
    assert e["strain"] == pytest.approx(0.5 * w, rel=1e-13)
    assert e["kinetic"] == pytest.approx(0.5 * RHO * 0.25, rel=1e-13)
    np.testing.assert_allclose(e["momentum"], RHO * np.array([0.3, -0.4]), rtol=1e-13)


def test_a_refinement_and_insert_on_20k_cells_stay_local():
    """On 2e4 cells, an insert, a refinement around its tip and the repair touch only the
    neighbourhood: every cell farther than 0.2 from the tip keeps its id and vertices (the
    cost of these edits is measured by benchmarks/remesh.py, not here)."""
    m = jittered(100, seed=0, jit=0.2)
    assert m.nc >= 19000
    v = centre_vertex(m)
    cid0, T0, start = m.cid.copy(), m.triangles().copy(), m.x[v].copy()
    res = insert_segment(m, v, math.radians(36.65), 0.1, 1)
    tip = m.x[res.vertices[-1]].copy()
    refine_near(m, tips=tip[None, :], h_tip=0.01 / 8, radius=0.02)
    repair(m, FLOOR, region=np.unique(m.cells[m.min_angles() < FLOOR]))
    centre = T0.mean(axis=1)
    far = ((np.linalg.norm(centre - tip, axis=1) > 0.2)
           & (np.linalg.norm(centre - start, axis=1) > 0.2))
    assert far.sum() > 0.8 * far.size
    slots = m.slot_of_cid(cid0[far])
    assert np.all(slots >= 0)  # every far cell is still there
    np.testing.assert_array_equal(m.triangles()[slots], T0[far])


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_random_crack_networks_stay_valid_exact_and_conservative(seed):
    """Six cracks from random vertices and tips, random directions and lengths, each repaired,
    some tips refined: every chain on its ray, the mesh valid, the transfers conservative and
    a constant facet field kept. (Where cracks meet at small angles, or pass closer to each
    other than h, small angles are the geometry's: no floor is asserted here.)"""
    rng = np.random.default_rng(seed)
    m = [jittered(12, seed=seed), structured(10, "alt"), gmsh_square(0.08),
         jittered(10, seed=seed, jit=0.4)][seed]
    old = m.copy()
    tips: list[int] = []
    h = float(m.diameters().max())
    first = None
    for k in range(6):
        v = tips[int(rng.integers(len(tips)))] if tips and rng.uniform() < 0.3 else \
            int(rng.integers(m.nv))
        theta, join = rng.uniform(0, 2 * math.pi), float(rng.choice([0.0, 3.0]))
        start = m.x[v].copy()
        res = insert_segment(m, v, theta, rng.uniform(0.02, 0.6), k + 1, join_angle=join,
                             end_snap=float(rng.choice([0.0, 0.2])))
        m.check()
        d = np.array([math.cos(theta), math.sin(theta)])
        off = np.abs((m.x[res.vertices] - start) @ np.array([-d[1], d[0]])).max()
        assert off == pytest.approx(res.max_offset, abs=1e-15)
        if join == 0.0:
            assert off <= 1e-12 * h
        if res.vertices[-1] != v:
            tips.append(res.vertices[-1])
        repair(m, FLOOR, region=np.array(res.vertices), slide=np.array(res.vertices[1:-1]))
        if rng.uniform() < 0.5:
            refine_near(m, tips=m.x[[res.vertices[-1]]], h_tip=h / 8, radius=0.03)
        if first is None and len(m.crack_edges()[0]):
            first = m.copy()
    assert_valid(old, m, set(range(1, 7)))
    assert_conservative(old, m, 2)
    if first is not None:  # a constant field on the first cracks stays that constant
        ne = len(first.crack_edges()[0])
        new, fresh = transfer_facet_fields(first, m, {"D": np.full((ne, 3), 0.25)}, 2)
        np.testing.assert_allclose(new["D"][~fresh], 0.25, rtol=1e-13)


# ---- slivers -----------------------------------------------------------------------------------
def _crossing_near_a_crack_vertex(delta: float) -> tuple[TriMesh, int, int]:
    """Crack 1 along y = 0.5 (x 0.2 .. 0.8, through the vertices of a 10 x 10 grid), crack 2
    from (0.5, 0.2) ending on it at x = 0.5 + delta: the split of crack 1 next to its vertex
    F = (0.5, 0.5), which cannot move, leaves cells about delta thin. Returns the mesh and the
    vertex index of F and of the junction."""
    m = structured(10, "right")
    insert_segment(m, centre_vertex(m, (0.2, 0.5)), 0.0, 0.6, 1)
    s = centre_vertex(m, (0.5, 0.2))
    d = np.array([0.5 + delta, 0.5]) - m.x[s]
    res = insert_segment(m, s, math.atan2(d[1], d[0]), 1.0, 2)
    assert res.stop == "coalescence" and res.joined == 1
    return m, centre_vertex(m, (0.5, 0.5)), res.vertices[-1]


def _gauss_values(m: TriMesh, f) -> np.ndarray:
    """f(x, y) at the 3 Gauss points of every crack edge (crack_edges order)."""
    xi = np.array([0.5 - math.sqrt(15) / 10, 0.5, 0.5 + math.sqrt(15) / 10])
    e, _ = m.crack_edges()
    P = m.x[e[:, 0]][:, None] * (1 - xi)[:, None] + m.x[e[:, 1]][:, None] * xi[:, None]
    return f(P[..., 0], P[..., 1])


def _crack_integral(m: TriMesh, vals: np.ndarray) -> float:
    e, _ = m.crack_edges()
    return float((vals @ (np.array([5, 8, 5]) / 18)) @ np.linalg.norm(m.x[e[:, 1]] - m.x[e[:, 0]],
                                                                       axis=1))


def test_a_sliver_between_fixed_crack_vertices_is_collapsed_along_the_straight_run():
    """Crack 2 meets crack 1 0.002 from its vertex F (h_tip 0.1): cells 0.014 h_tip across,
    whose vertices are all on cracks. F lies between two collinear edges of crack 1, so it is
    collapsed along them: no cell is left below SLIVER_AIM h_tip, every crack vertex is still on
    its segment and every crack is the same point set, crack ends and junctions are kept, the
    DG state's transfer is conservative (a degree-p state reproduced, momentum to round-off,
    no energy gained), and the facet fields on the merged edge are the length-weighted
    projection of the two old edges: a constant and a linear field reproduced, the integral
    along the crack of a random one kept."""
    from fenics_rockfrac.remesh import SLIVER_AIM, remove_slivers

    h_tip = 0.1
    m, F, X = _crossing_near_a_crack_vertex(0.002)
    assert m.inscribed_diameters().min() < 0.02 * h_tip
    old = m.copy()
    fixed = {int(m.vid[v]) for v in range(m.nv)
             if m.vertex_constraints(v)[1] and run_neighbours(m, v) is None}
    gone = int(m.vid[F])
    fields = {"c": np.full((len(old.crack_edges()[0]), 3), 0.3),
              "lin": _gauss_values(old, lambda x, y: 0.2 + x + 3 * y),
              "rand": np.random.default_rng(0).uniform(-1, 1, (len(old.crack_edges()[0]), 3))}
    ch = remove_slivers(m, h_tip)
    assert m.inscribed_diameters().min() >= SLIVER_AIM * h_tip
    assert gone not in set(m.vid.tolist()) and len(ch.removed)
    assert fixed <= set(m.vid.tolist())  # ends, junctions (and corners) all kept
    assert_valid(old, m)  # each crack the same point set, its vertices on the old segments
    e, lab = m.crack_edges()
    on1 = np.unique(e[lab == 1])
    np.testing.assert_allclose(m.x[on1, 1], 0.5, rtol=0, atol=1e-12)
    assert_conservative(old, m, 2)
    new, fresh = transfer_facet_fields(old, m, fields, 2)
    assert not fresh.any()
    np.testing.assert_allclose(new["c"], 0.3, rtol=1e-14)
    np.testing.assert_allclose(new["lin"], _gauss_values(m, lambda x, y: 0.2 + x + 3 * y),
                               rtol=1e-13)
    assert _crack_integral(m, new["rand"]) == pytest.approx(_crack_integral(old, fields["rand"]),
                                                            rel=1e-13)
    const, _ = transfer_facet_fields(old, m, fields, 2, mode="constant")
    assert _crack_integral(m, const["rand"]) == pytest.approx(
        _crack_integral(old, fields["rand"]), rel=1e-13)


def test_a_tip_next_to_a_crack_is_never_removed_and_its_sliver_is_left():
    """A crack tip 0.002 below another crack's straight run: every cell between the tip, which
    cannot be removed, and that run is about 0.002 thin, whatever is collapsed along the run.
    The tip stays (with or without ``keep``), the run stays on its line, the mesh is valid:
    the sliver is the geometry's (the network counts it in limits_hit["sliver"])."""
    from fenics_rockfrac.remesh import remove_slivers

    h_tip = 0.1
    m = structured(10, "right")
    insert_segment(m, centre_vertex(m, (0.2, 0.5)), 0.0, 0.6, 1)
    res = insert_segment(m, centre_vertex(m, (0.5, 0.2)), math.pi / 2, 0.298, 2, end_snap=0.0)
    tip = int(m.vid[res.vertices[-1]])
    assert res.stop == "length" and m.x[res.vertices[-1], 1] == pytest.approx(0.498, abs=1e-12)
    old = m.copy()
    remove_slivers(m, h_tip)
    assert tip in set(m.vid.tolist())
    assert m.inscribed_diameters().min() < 0.05 * h_tip  # forced: the tip is 0.002 from it
    assert_valid(old, m)
    e, lab = m.crack_edges()
    np.testing.assert_allclose(m.x[np.unique(e[lab == 1]), 1], 0.5, rtol=0, atol=1e-12)
    assert_conservative(old, m, 1)


def test_a_boundary_sliver_is_collapsed_along_its_side_and_the_rectangle_stays_exact():
    """A boundary edge split 0.001 from its end leaves a sliver on the bottom side; the new
    vertex (or its neighbour) is collapsed along the side: the domain is the same unit square
    (area, side lengths, every boundary vertex on its side, the corners kept), the cells are
    valid and the transfer conservative."""
    from fenics_rockfrac.remesh import remove_slivers

    m = structured(10, "right")
    a, b = centre_vertex(m, (0.3, 0.0)), centre_vertex(m, (0.4, 0.0))
    m.split_edge(a, b, (0.301, 0.0))
    assert m.inscribed_diameters().min() < 0.002
    old = m.copy()
    remove_slivers(m, 0.1)
    assert m.inscribed_diameters().min() >= 0.02
    assert m.nv == old.nv - 1
    assert_valid(old, m)
    assert m.areas().sum() == pytest.approx(1.0, rel=1e-15)
    be, side = m.boundary_edges()
    P = m.x[be]
    for k, (axis, val) in enumerate(((0, 0.0), (0, 1.0), (1, 0.0), (1, 1.0)), start=1):
        np.testing.assert_array_equal(P[side == k][..., axis], val)
        L = np.linalg.norm(P[side == k, 1] - P[side == k, 0], axis=1).sum()
        assert L == pytest.approx(1.0, rel=1e-15)
    for corner in ((0, 0), (1, 0), (1, 1), (0, 1)):
        assert np.min(np.linalg.norm(m.x - np.array(corner), axis=1)) == 0.0
    assert_conservative(old, m, 2)


def _coalescence_near_a_bend(end_join: float, h_tip: float = 0.05):
    """Crack 1 bent 30 deg at B; crack 2 meets its straight part 0.06 h_tip short of B.

    Both inserted with the network's options (``end_join`` as given), then repaired and the
    slivers removed as the network's _adapt does. Returns (mesh before crack 2, mesh after,
    crack 2's chain, whether it ends at B).
    """
    from fenics_rockfrac.cracks.network import insert_options
    from fenics_rockfrac.remesh import remove_slivers

    opts = {**insert_options(h_tip), "end_join": end_join}
    m = gmsh_square(h_tip)
    a = int(np.argmin(np.linalg.norm(m.x - [0.3, 0.5], axis=1)))
    r1 = insert_segment(m, a, 0.0, 0.2, 1, **opts)
    B = r1.vertices[-1]
    r2 = insert_segment(m, B, math.radians(30.0), 0.2, 1, **opts)
    repair(m, 20.0, region=np.array(r1.vertices + r2.vertices))
    xb = m.x[B].copy()
    p = xb - [0.06 * h_tip, 0.0]  # where crack 2 meets crack 1
    q = p - [0.0, 0.05]  # the start: B seen from it 3.4 deg off the ray, no join_angle join
    P = m.x[m.cells]
    e = [P[:, (i + 2) % 3] - P[:, (i + 1) % 3] for i in range(3)]
    r = [q - P[:, (i + 1) % 3] for i in range(3)]
    lam = np.stack([e[i][:, 0] * r[i][:, 1] - e[i][:, 1] * r[i][:, 0] for i in range(3)], axis=1)
    s, _ = m.split_cell(int(np.flatnonzero((lam > 0).all(axis=1))[0]), q)
    before = m.copy()
    res = insert_segment(m, s, p - m.x[s], 0.3, 2, **opts)
    end = int(m.vid[res.vertices[-1]])
    repair(m, 20.0, region=np.array(res.vertices))
    tips = [int(m.vid[r2.vertices[-1]]), int(m.vid[r1.vertices[0]])]
    remove_slivers(m, h_tip, min_angle_floor=20.0, keep=tips)
    return before, m, res, end == int(before.vid[B])


def test_a_coalescence_next_to_a_bend_ends_at_the_bend_and_leaves_no_sliver():
    """Crack 2 meets crack 1 0.06 h_tip short of its bend B (a vertex no sliver pass can
    remove). With END_JOIN it ends at B: no cell below SLIVER_LIMIT h_tip, the last edge bent
    by less than END_JOIN h_tip, crack 1 the same point set, the state transferred
    conservatively. Without it the 0.06 h_tip crack edge left between the junction and B keeps
    a cell below the bound."""
    from fenics_rockfrac.cracks.network import END_JOIN, SLIVER_LIMIT

    h_tip = 0.05
    before, m, res, at_b = _coalescence_near_a_bend(END_JOIN * h_tip, h_tip)
    assert res.stop == "coalescence" and at_b
    assert 0 < res.max_offset <= END_JOIN * h_tip
    assert m.inscribed_diameters().min() >= SLIVER_LIMIT * h_tip
    assert_valid(before, m, new_cracks={2})  # crack 1 and the square kept exactly
    assert_conservative(before, m, 2)
    _, m0, res0, at_b0 = _coalescence_near_a_bend(0.0, h_tip)
    assert res0.stop == "coalescence" and not at_b0  # crack 1 split beside its bend
    assert m0.inscribed_diameters().min() < SLIVER_LIMIT * h_tip
