"""The domain of a run: mesh, tags, boundary parts, materials, cell sizes, interface facets.

:meth:`Domain.from_scene` builds it once from a validated scene; every method (DG-RK,
DG-slab, CG-Newmark, aSDG) and the crack machinery take a Domain. A crack check that moves
vertices calls :meth:`Domain.refresh`; one that inserts cracks builds a new Domain of the
scene with the cracks as further interfaces on the new mesh
(:class:`~fenics_rockfrac.cracks.driver.CrackDriver`), which the method is handed to rebuild
itself.

Interfaces (MODEL.md section 4) are straight pieces of mesh edges. Their '+' side is fixed by
the piece's normal e_n = (-dy, dx)/L (:meth:`InterfaceGeometry.integration_data`), so no
point value depends on mesh numbering or on the partition.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from dolfinx import fem
from dolfinx import mesh as dmesh
from mpi4py import MPI

from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.forms import MaterialFields
from fenics_rockfrac.forms.boundary import boundary_kind
from fenics_rockfrac.material import Material, material_from_spec
from fenics_rockfrac.scene.schema import Boundary, Interface, Scene
from fenics_rockfrac.timefunctions import from_spec

__all__ = ["BONDED_TAG", "FREE_TAG", "IFACE_TAG", "BoundaryPart", "Domain", "InterfaceGeometry",
           "cell_sizes", "pieces_of"]

FREE_TAG = 1000  # exterior facets of no listed part: free surfaces
BONDED_TAG = 2000  # interior facets that are not on an interface
IFACE_TAG = 3000  # interior facets on an interface


@dataclass
class BoundaryPart:
    """A tagged boundary part: its kind, the scene table, its load time functions, its facets.

    Attributes:
        index: Position in the scene's ``[[boundary]]`` list.
        tag: Facet tag (index + 1).
        kind: Boundary kind (a name of :data:`fenics_rockfrac.forms.boundary.BOUNDARY_KINDS`).
        name: ``kind[index]:side``.
        spec: The scene's table.
        g: Time function of the load (kinds that read ``time``).
        gp: Time function of a traction part's pressure (kinds that read ``pressure_time``).
        facets: Local exterior facets of the part.
        count: Its facets over all ranks (a part without facets adds no term).
    """

    index: int
    tag: int
    kind: str
    name: str
    spec: Boundary
    g: Callable[[float], float] | None = None
    gp: Callable[[float], float] | None = None
    facets: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))
    count: int = 0


def pieces_of(spec: Interface) -> list[tuple[float, float, float, float]]:
    """The straight pieces (x0, y0, x1, y1) of an interface (a segment or a polyline)."""
    if spec.polyline:
        pts = spec.polyline
        return [(*pts[k], *pts[k + 1]) for k in range(len(pts) - 1)]
    assert spec.segment is not None
    return [spec.segment]


class FacetFinder:
    """The facets of straight pieces: those whose both vertices lie on the piece.

    The facets' two vertex coordinates are read once and sorted by their smaller x; a piece
    tests only the facets inside its x range, so a crack mesh's hundreds of pieces cost one
    pass, not one ``dolfinx.mesh.locate_entities`` over every vertex per piece (the same
    facets: tests/test_interfaces.py). Local facets, owned and ghost, in increasing order.
    """

    def __init__(self, msh: dmesh.Mesh) -> None:
        msh.topology.create_connectivity(1, 2)
        fmap = msh.topology.index_map(1)
        nf = fmap.size_local + fmap.num_ghosts
        g = dmesh.entities_to_geometry(msh, 1, np.arange(nf, dtype=np.int32))
        x = msh.geometry.x
        self._a, self._b = x[g[:, 0], :2], x[g[:, 1], :2]
        lo = np.minimum(self._a[:, 0], self._b[:, 0])
        self._order = np.argsort(lo, kind="stable")
        self._lo = lo[self._order]

    def facets(self, seg: tuple[float, ...]) -> np.ndarray:
        """Local facets whose both vertices lie within 1e-8 of its length of the segment."""
        x0, y0, x1, y1 = seg
        d = np.array([x1 - x0, y1 - y0])
        L = float(np.hypot(*d))
        t = d / L
        tol = 1e-8 * L
        # a facet's vertices on the segment lie within tol of it: its smaller x is in range
        hi = np.searchsorted(self._lo, max(x0, x1) + 2 * tol, side="right")
        lo = np.searchsorted(self._lo, min(x0, x1) - 2 * tol, side="left")
        cand = self._order[lo:hi]

        def on(p: np.ndarray) -> np.ndarray:
            rx, ry = p[:, 0] - x0, p[:, 1] - y0
            s = rx * t[0] + ry * t[1]
            dist = np.abs(rx * t[1] - ry * t[0])
            return (dist < tol) & (s > -tol) & (s < L + tol)

        hit = on(self._a[cand]) & on(self._b[cand])
        return np.sort(cand[hit]).astype(np.int32)


def facet_lengths(msh: dmesh.Mesh, facets: np.ndarray) -> np.ndarray:
    """Lengths of the given local facets."""
    if facets.size == 0:
        return np.zeros(0)
    g = dmesh.entities_to_geometry(msh, 1, facets.astype(np.int32))
    x = msh.geometry.x
    return np.linalg.norm(x[g[:, 1]] - x[g[:, 0]], axis=1)


class InterfaceGeometry:
    """Where the interfaces of a scene lie on a mesh (facets, pieces, '+' sides).

    Args:
        msh: The mesh (interfaces meshed conformingly).
        specs: The scene's interfaces (and cracks).
        structured: The mesh is the scene's structured one (an interface must lie on its grid
            lines).

    Raises:
        SetupError: if the mesh does not resolve an interface, naming why.
    """

    def __init__(self, msh: dmesh.Mesh, specs: tuple[Interface, ...],
                 structured: bool = False) -> None:
        self.msh, self.specs, self.comm = msh, specs, msh.comm
        self.pieces = [pieces_of(s) for s in specs]
        self.piece_facets: list[list[np.ndarray]] = []
        self.facets: list[np.ndarray] = []
        fmap = msh.topology.index_map(1)
        owner = np.full(fmap.size_local + fmap.num_ghosts, -1, dtype=np.int64)
        finder = FacetFinder(msh)
        for i, spec in enumerate(specs):
            pf = []
            others: set[int] = set()  # interfaces that took facets of this one
            for seg in self.pieces[i]:  # a facet belongs to one piece of one interface only
                f = finder.facets(seg)
                others.update(int(j) for j in np.unique(owner[f]) if 0 <= j < i)
                f = f[owner[f] < 0].astype(np.int32)
                owner[f] = i
                pf.append(f)
            self.piece_facets.append(pf)
            f = np.concatenate(pf) if pf else np.zeros(0, dtype=np.int32)
            self.facets.append(f)
            length = self.comm.allreduce(float(facet_lengths(msh, f[f < fmap.size_local]).sum()),
                                         op=MPI.SUM)
            want = sum(math.hypot(s[2] - s[0], s[3] - s[1]) for s in self.pieces[i])
            key = "polyline" if spec.polyline else "segment"
            if abs(length - want) > 1e-8 * want:
                others = set(self.comm.allreduce(sorted(others), op=MPI.SUM))
                if others:
                    why = ("it overlaps interface[" + "], interface[".join(map(str, sorted(others)))
                           + "] (a facet carries one interface: join them into one)")
                elif structured:
                    why = ("put it on grid lines of the structured mesh or use geometry.mesh = "
                           "'unstructured'")
                else:
                    why = ("the mesh does not conform to it: it must lie inside the domain, and "
                           "a mesh given to the run must have it as element edges")
                raise SetupError(f"interface[{i}].{key}: the mesh resolves {length:.6g} m of "
                                 f"its {want:.6g} m; {why}")
        self.all_facets = np.unique(np.concatenate(self.facets)).astype(np.int32)
        own = self.all_facets[self.all_facets < fmap.size_local]
        local_min = float(facet_lengths(msh, own).min()) if own.size else math.inf
        self.shortest = float(self.comm.allreduce(local_min, op=MPI.MIN))

    def integration_data(self) -> np.ndarray:
        """Interior-facet integration entities (cell+, lf+, cell-, lf-) of every interface.

        The '+' cell is the one on the side opposite to the fixed normal e_n = (-dy, dx)/L of
        the facet's straight piece, so n('+') = e_n on every facet: the '+' side, the sign of
        n and so the slip direction and gap of every point do not depend on mesh numbering or
        ranks.
        """
        msh = self.msh
        msh.topology.create_connectivity(2, 1)
        x = msh.geometry.x
        g = msh.geometry.dofmaps[0]
        out = []
        for i, pf in enumerate(self.piece_facets):
            for j, f in enumerate(pf):
                ent = fem.compute_integration_domains(fem.IntegralType.interior_facet,
                                                      msh.topology, f.astype(np.int32))
                ent = np.asarray(ent).reshape(-1, 4).copy()
                x0, y0, x1, y1 = self.pieces[i][j]
                e_n = np.array([-(y1 - y0), x1 - x0])
                cen = x[g[ent[:, 0]]].mean(axis=1)[:, :2]
                swap = (cen - np.array([x0, y0])) @ e_n > 0
                ent[swap] = ent[swap][:, [2, 3, 0, 1]]
                out.append(ent)
        data = np.concatenate(out) if out else np.zeros((0, 4), dtype=np.int32)
        return data.ravel().astype(np.int32)


def check_patch_cover(msh: dmesh.Mesh, index: int, spec: Boundary,
                      facets: np.ndarray) -> None:
    """The facets picked for a patch must cover its interval exactly (its ends mesh vertices).

    Facets are picked by midpoint: on a mesh whose vertices miss the ends, a narrow patch
    would get no facet and a partly covered facet the full load.
    """
    assert spec.interval is not None
    a, b = spec.interval
    got = msh.comm.allreduce(float(facet_lengths(msh, facets).sum()), op=MPI.SUM)
    want = b - a
    if abs(got - want) > 1e-8 * max(want, 1e-300) + 1e-12 * abs(b):
        raise SetupError(f"boundary[{index}].interval = {[a, b]!r}: the mesh's facets on side "
                         f"{spec.side} cover {got:.6g} m of its {want:.6g} m (its ends are "
                         "not mesh vertices); put the ends on mesh vertices")


def cell_sizes(msh: dmesh.Mesh, ncells: int) -> np.ndarray:
    """Inscribed-circle diameter 4 |K| / perimeter of the first ncells local cells."""
    x = msh.geometry.x
    cells = msh.geometry.dofmaps[0][:ncells]
    a, b, c = x[cells[:, 0], :2], x[cells[:, 1], :2], x[cells[:, 2], :2]
    per = (np.linalg.norm(b - c, axis=1) + np.linalg.norm(c - a, axis=1)
           + np.linalg.norm(a - b, axis=1))
    area = 0.5 * np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    return 4.0 * area / per


class Domain:
    """Mesh, tags, boundary parts, material fields and sizes of one scene.

    Build with :meth:`from_scene`. Attributes: ``scene``, ``comm``, ``msh``, ``materials``
    (base first, then regions), ``mat`` (UFL material coefficients), ``cell_rho``,
    ``cell_lam``, ``cell_mu`` (per local cell, owned then ghost; lam is the 2D effective
    constant), ``c_max``, ``parts``, ``free_count``, ``facet_tags``, ``interfaces``
    (:class:`InterfaceGeometry` or None), ``dS_data`` (interior-facet domains by tag, with
    interfaces), ``h_min`` (smallest inscribed diameter), ``num_cells``/``num_cells_owned``.
    """

    def __init__(self, scene: Scene, comm: MPI.Comm, msh: dmesh.Mesh) -> None:
        self.scene, self.comm, self.msh = scene, comm, msh
        tdim = msh.topology.dim
        msh.topology.create_entities(tdim - 1)
        msh.topology.create_connectivity(tdim - 1, tdim)
        self.num_cells_owned = msh.topology.index_map(tdim).size_local
        self.num_cells_local = self.num_cells_owned + msh.topology.index_map(tdim).num_ghosts
        self.num_cells = comm.allreduce(self.num_cells_owned, op=MPI.SUM)
        g = scene.geometry
        self.interfaces = (InterfaceGeometry(msh, scene.interface, structured=g.kind ==
                                             "rectangle" and g.mesh == "structured")
                           if scene.interface else None)
        self._material()
        self._tag_facets()
        self.refresh()

    @classmethod
    def from_scene(cls, scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD,
                   mesh: dmesh.Mesh | None = None) -> Domain:
        """Mesh the scene's geometry (or take ``mesh``) and build the domain on it."""
        return cls(scene, comm, mesh if mesh is not None else build_mesh(scene, comm))

    # --- set-up -----------------------------------------------------------------------------
    def _material(self) -> None:
        ms = self.scene.material
        base = material_from_spec(ms, ms.plane)
        regions = [(r.box, material_from_spec(r, ms.plane)) for r in ms.regions]
        self.materials: list[Material] = [base] + [m for _, m in regions]
        self.c_max = max(m.c_d for m in self.materials)
        nc = self.num_cells_local
        which = np.zeros(nc, dtype=np.int32)
        if regions:
            mid = dmesh.compute_midpoints(self.msh, 2, np.arange(nc, dtype=np.int32))
            for i, (box, _) in enumerate(regions):
                inside = ((mid[:, 0] >= box[0]) & (mid[:, 0] <= box[2])
                          & (mid[:, 1] >= box[1]) & (mid[:, 1] <= box[3]))
                which[inside] = i + 1
        self.cell_region = which  # material index per local cell (0: base, i: region i)
        vals = {a: np.array([getattr(m, a) for m in self.materials])[which]
                for a in ("rho", "lam2d", "mu")}
        self.cell_rho, self.cell_lam, self.cell_mu = vals["rho"], vals["lam2d"], vals["mu"]
        if not regions:
            self.mat = MaterialFields(rho=fem.Constant(self.msh, base.rho),
                                      lam=fem.Constant(self.msh, base.lam2d),
                                      mu=fem.Constant(self.msh, base.mu))
            return
        Q = fem.functionspace(self.msh, ("DG", 0))
        fields = []
        for name, arr in (("rho", self.cell_rho), ("lambda", self.cell_lam),
                          ("mu", self.cell_mu)):
            f = fem.Function(Q, name=name)
            f.x.array[Q.dofmap.list[:nc, 0]] = arr
            fields.append(f)
        self.mat = MaterialFields(*fields)

    def _side_masks(self, mid: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        g = self.scene.geometry
        x0, y0 = g.origin
        if g.kind == "wellbore":  # chords of the circles: split at the mean radius
            r = np.hypot(mid[:, 0] - x0, mid[:, 1] - y0)
            inner = r < 0.5 * (g.radius + outer_radius(self.scene))
            return {"bore": (inner, r), "outer": (~inner, r)}
        x1, y1 = x0 + g.width, y0 + g.height
        tol = 1e-9 * max(g.width, g.height)
        return {"left": (np.abs(mid[:, 0] - x0) < tol, mid[:, 1]),
                "right": (np.abs(mid[:, 0] - x1) < tol, mid[:, 1]),
                "bottom": (np.abs(mid[:, 1] - y0) < tol, mid[:, 0]),
                "top": (np.abs(mid[:, 1] - y1) < tol, mid[:, 0])}

    def _tag_facets(self) -> None:
        msh = self.msh
        bfacets = dmesh.exterior_facet_indices(msh.topology)
        on_side = self._side_masks(dmesh.compute_midpoints(msh, 1, bfacets))
        tags = np.full(bfacets.size, FREE_TAG, dtype=np.int32)
        self.parts: list[BoundaryPart] = []
        for i, b in enumerate(self.scene.boundary):
            mask, s = on_side[b.side]
            if b.interval is not None:
                mask = mask & (s >= b.interval[0]) & (s <= b.interval[1])
                check_patch_cover(msh, i, b, bfacets[mask])
            tags[mask] = i + 1
            part = BoundaryPart(index=i, tag=i + 1, kind=b.kind, name=f"{b.kind}[{i}]:{b.side}",
                                spec=b)
            kind = boundary_kind(b.kind)
            if kind.time_functions:
                part.g = from_spec(b.time)
                if "pressure_time" in kind.fields and b.pressure != 0.0:
                    pt = b.pressure_time
                    part.gp = part.g if pt.kind == "same" else from_spec(pt)
            self.parts.append(part)
        for part in self.parts:  # later parts win where they overlap
            part.facets = bfacets[tags == part.tag]
        counts = self.comm.allreduce(np.array([p.facets.size for p in self.parts]
                                              + [int(np.sum(tags == FREE_TAG))]), op=MPI.SUM)
        for part, c in zip(self.parts, counts[:-1], strict=True):
            part.count = int(c)
            if part.count == 0 and part.g is not None:
                raise SetupError(f"boundary[{part.index}] ({part.kind} on {part.spec.side}) "
                                 "gets no facet of the mesh (later parts cover it); a load "
                                 "is never dropped: remove it or change the intervals")
        self.free_count = int(counts[-1])
        ent, val = bfacets, tags
        self.dS_data: list[tuple[int, np.ndarray]] | None = None
        if self.interfaces is not None:  # interior facets: bonded, or on an interface
            fmap = msh.topology.index_map(1)
            nf = fmap.size_local + fmap.num_ghosts
            itag = np.full(nf, BONDED_TAG, dtype=np.int32)
            itag[self.interfaces.all_facets] = IFACE_TAG
            itag[bfacets] = -1
            inner = np.flatnonzero(itag >= 0).astype(np.int32)
            ent = np.concatenate([bfacets, inner])
            val = np.concatenate([tags, itag[inner]])
            bonded = inner[itag[inner] == BONDED_TAG]
            data = fem.compute_integration_domains(fem.IntegralType.interior_facet,
                                                   msh.topology, bonded)
            self.dS_data = [(BONDED_TAG, np.asarray(data, dtype=np.int32).ravel()),
                            (IFACE_TAG, self.interfaces.integration_data())]
        order = np.argsort(ent)
        self.facet_tags = dmesh.meshtags(msh, 1, ent[order], val[order])

    # --- geometry that vertex moves change ------------------------------------------------
    def refresh(self) -> None:
        """Recompute the cell sizes (after vertices moved; the topology is unchanged)."""
        self.cell_size = cell_sizes(self.msh, self.num_cells_local)
        own = self.cell_size[: self.num_cells_owned]
        self.h_min = float(self.comm.allreduce(float(own.min()) if own.size else math.inf,
                                               op=MPI.MIN))

    @property
    def cell_material(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rho, lam, mu) per local cell (owned then ghost; lam: the 2D effective constant)."""
        return self.cell_rho, self.cell_lam, self.cell_mu

    def active_parts(self) -> list[BoundaryPart]:
        """The boundary parts that own facets somewhere (the only ones that add terms)."""
        return [p for p in self.parts if p.count > 0]

    @property
    def has_exact_solution(self) -> bool:
        """True when the plane wave is the exact solution: one material, all sides 'exact'."""
        return has_exact_solution(self.scene)


def has_exact_solution(sc: Scene) -> bool:
    """One material, a plane-wave initial state, no source, every side 'exact'."""
    exact = [boundary_kind(b.kind).plane_wave for b in sc.boundary]
    sides = {b.side for b, e in zip(sc.boundary, exact, strict=True) if e and b.interval is None}
    return (sc.initial.kind == "plane-wave" and not sc.material.regions and not sc.source
            and sides == {"left", "right", "bottom", "top"} and all(exact))


def outer_radius(sc: Scene) -> float:
    """A wellbore's outer radius.

    geometry.outer_radius, else where the fastest wave gets by t_end plus 2 h (nothing
    reflected from there returns within the run).
    """
    g = sc.geometry
    if g.outer_radius > 0:
        return float(g.outer_radius)
    ms = sc.material
    c = max(material_from_spec(m, ms.plane).c_d for m in [ms, *ms.regions])
    return float(g.radius + c * sc.scene.t_end + 2 * g.h)


def build_mesh(sc: Scene, comm: MPI.Comm) -> dmesh.Mesh:
    """The scene's mesh: conforming to patch ends, material lines and interfaces."""
    from fenics_rockfrac.meshes import rectangle_mesh, wellbore_mesh

    g = sc.geometry
    if g.kind == "wellbore":
        return wellbore_mesh(comm, g.origin, g.radius, outer_radius(sc), g.h, g.h_bore or g.h,
                             segments=[seg for itf in sc.interface for seg in pieces_of(itf)])
    x0, y0 = g.origin
    bps: list[tuple[float, float]] = []
    for b in sc.boundary:
        for c in b.interval or ():
            bps.append({"left": (x0, c), "right": (x0 + g.width, c), "bottom": (c, y0),
                        "top": (c, y0 + g.height)}[b.side])
    segments = [seg for itf in sc.interface for seg in pieces_of(itf)]
    return rectangle_mesh(comm, g.origin, g.width, g.height, g.h, kind=g.mesh,
                          diagonal=g.diagonal, splits_x=g.splits_x, splits_y=g.splits_y,
                          breakpoints=bps, segments=segments, grading=g.grading,
                          grading_point=g.grading_point)
