"""Assemble a validated scene into a semi-discrete DG system M dq/dt = R(t, q).

:class:`Elastodynamics` owns the mesh, the mixed DG space (v, sigma), the compiled right-hand
side (a named sum of terms from :mod:`fenics_rockfrac.forms`), the block-diagonal inverse mass
and the energy/power diagnostics. Time integrators only call :meth:`Elastodynamics.rhs`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem, la
from dolfinx import mesh as dmesh
from mpi4py import MPI

from fenics_rockfrac import forms as F
from fenics_rockfrac import interface as riemann
from fenics_rockfrac.exact import plane_wave
from fenics_rockfrac.interfaces import BONDED_TAG, InterfaceSet
from fenics_rockfrac.kernels import BulkOperator
from fenics_rockfrac.kernels.mass import ReferenceMass
from fenics_rockfrac.material import Material
from fenics_rockfrac.meshes import rectangle_mesh
from fenics_rockfrac.timefunctions import from_spec
from fenics_rockfrac.timestepping.massinv import BlockMass

__all__ = ["Elastodynamics", "material_of", "stability_limit"]

FREE_TAG = 1000


def material_of(m: dict[str, Any], plane: str) -> Material:
    """A :class:`Material` from a validated scene material table."""
    if m.get("E") is not None:
        return Material.from_young(m["E"], m["nu"], m["rho"], plane=plane)
    return Material.from_lame(m["lam"], m["mu"], m["rho"], plane=plane)


# Stable Courant numbers dt c_d,max (2p+1) / h_min (h_min: smallest inscribed-circle diameter)
# per (RK order, degree p). Measured from the eigenvalues of the assembled operator on
# structured and unstructured meshes (the smallest over meshes: RK3 1.13/1.06/1.00/0.91,
# RK4 1.26/1.18/1.12/1.01 for p = 1..4), then times ~0.85 for safety. tests/test_stability.py
# re-measures the true limit and checks that it lies above these values.
CFL_LIMIT = {
    3: {1: 0.95, 2: 0.9, 3: 0.85, 4: 0.77},
    4: {1: 1.05, 2: 1.0, 3: 0.95, 4: 0.85},
}


def stability_limit(h_min: float, c_max: float, degree: int, rk_order: int) -> float:
    """Largest explicit step the solver accepts, from ``CFL_LIMIT`` and the smallest cell."""
    return CFL_LIMIT[rk_order][degree] * h_min / (c_max * (2 * degree + 1))


@dataclass
class BoundaryPart:
    """A tagged boundary part with its flux and load descriptors."""

    index: int
    tag: int
    kind: str
    name: str
    g: Callable[[float], float] | None = None
    g_const: Any = None
    gp: Callable[[float], float] | None = None
    gp_const: Any = None
    facets: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))


class Elastodynamics:
    """The DG velocity-stress system of one scene.

    Args:
        scene: A validated scene (see :mod:`fenics_rockfrac.scene`).
        comm: MPI communicator.
    """

    def __init__(self, scene: dict[str, Any], comm: MPI.Comm = MPI.COMM_WORLD,
                 mesh: dmesh.Mesh | None = None) -> None:
        self.scene = scene
        self.comm = comm
        self._given_mesh = mesh  # reuse (e.g. after cracks were inserted or vertices moved)
        num = scene["numerics"]
        self.degree = p = int(num["degree"])
        self.rk_order = int(num["rk_order"])
        self.terms: list[str] = []
        self._build_mesh()
        self._build_material()
        Ve = basix.ufl.element("DG", "triangle", p, shape=(2,))
        Se = basix.ufl.element("DG", "triangle", p, shape=(2, 2), symmetry=True)
        self.W = fem.functionspace(self.msh, basix.ufl.mixed_element([Ve, Se]))
        self.q = fem.Function(self.W, name="state")
        self.t = fem.Constant(self.msh, 0.0)
        self.dx = ufl.Measure("dx", self.msh, metadata={"quadrature_degree": 2 * p})
        self.dS = ufl.Measure("dS", self.msh, metadata={"quadrature_degree": 2 * p})
        self._tag_boundary()
        self.kernel = num["kernel"]
        self._build_forms()
        self._b = la.vector(self.W.dofmap.index_map, self.W.dofmap.index_map_bs)
        self.c_max = self._c_max
        self.refresh_geometry()

    # --- set-up -------------------------------------------------------------------------
    def _build_mesh(self) -> None:
        g = self.scene["geometry"]
        x0, y0 = g["origin"]
        bps: list[tuple[float, float]] = []
        for b in self.scene["boundary"]:
            if b["interval"] is None:
                continue
            for c in b["interval"]:
                side = b["side"]
                pt = {"left": (x0, c), "right": (x0 + g["width"], c), "bottom": (c, y0),
                      "top": (c, y0 + g["height"])}[side]
                bps.append(pt)
        from fenics_rockfrac.interfaces import pieces_of

        segments = [seg for itf in self.scene["interface"] for seg in pieces_of(itf)]
        if self._given_mesh is not None:
            self.msh = self._given_mesh
        elif g["kind"] == "wellbore":
            from fenics_rockfrac.meshes import wellbore_mesh

            self.msh = wellbore_mesh(self.comm, g["origin"], g["radius"], self.outer_radius,
                                     g["h"], g["h_bore"] or g["h"])
        else:
            self.msh = rectangle_mesh(self.comm, g["origin"], g["width"], g["height"], g["h"],
                                      kind=g["mesh"], diagonal=g["diagonal"],
                                      splits_x=g["splits_x"], splits_y=g["splits_y"],
                                      breakpoints=bps, segments=segments)
        tdim = self.msh.topology.dim
        self.msh.topology.create_entities(tdim - 1)
        self.msh.topology.create_connectivity(tdim - 1, tdim)
        self.num_cells_owned = self.msh.topology.index_map(tdim).size_local
        self.num_cells = self.comm.allreduce(self.num_cells_owned, op=MPI.SUM)
        self.interfaces: InterfaceSet | None = None
        if self.scene["interface"]:
            self.interfaces = InterfaceSet(self.msh, self.scene["interface"],
                                           int(self.scene["numerics"]["degree"]))

    @property
    def outer_radius(self) -> float:
        """A wellbore's outer radius.

        geometry.outer_radius, or where the fastest wave gets by t_end plus 2 h (nothing
        reflected from there returns within the run).
        """
        g = self.scene["geometry"]
        if g["outer_radius"] > 0:
            return float(g["outer_radius"])
        ms = self.scene["material"]
        c = max(material_of(m, ms["plane"]).c_d for m in [ms, *ms["regions"]])
        return float(g["radius"] + c * self.scene["scene"]["t_end"] + 2 * g["h"])

    def _build_material(self) -> None:
        ms = self.scene["material"]
        plane = ms["plane"]
        base = material_of(ms, plane)
        regions = [(r["box"], material_of(r, plane)) for r in ms["regions"]]
        self.materials = [base] + [m for _, m in regions]
        self._c_max = max(m.c_d for m in self.materials)
        if not regions:
            self.mat = F.MaterialFields(
                rho=fem.Constant(self.msh, base.rho), lam=fem.Constant(self.msh, base.lam2d),
                mu=fem.Constant(self.msh, base.mu))
            return
        Q = fem.functionspace(self.msh, ("DG", 0))
        cmap = self.msh.topology.index_map(2)
        ncell = cmap.size_local + cmap.num_ghosts
        mid = dmesh.compute_midpoints(self.msh, 2, np.arange(ncell, dtype=np.int32))
        which = np.zeros(ncell, dtype=np.int32)
        for i, (box, _) in enumerate(regions):
            inside = ((mid[:, 0] >= box[0]) & (mid[:, 0] <= box[2])
                      & (mid[:, 1] >= box[1]) & (mid[:, 1] <= box[3]))
            which[inside] = i + 1
        fields = []
        for name, attr in (("rho", "rho"), ("lambda", "lam2d"), ("mu", "mu")):
            f = fem.Function(Q, name=name)
            vals = np.array([getattr(m, attr) for m in self.materials])
            f.x.array[Q.dofmap.list[:, 0]] = vals[which]
            fields.append(f)
        self.mat = F.MaterialFields(*fields)

    def refresh_geometry(self) -> None:
        """(Re)build what caches the geometry: kernels, mass, smallest cell, step limit.

        Called at set-up and after vertices moved.
        """
        self.mass: BlockMass | ReferenceMass
        if self.kernel == "ufl":
            self.bulk: BulkOperator | None = None
            self.mass = BlockMass(self.W, self._mass_form())
        else:
            rho, lam, mu = self._cell_material()
            if getattr(self, "bulk", None) is not None:  # moved vertices: same facets and dofs
                self.bulk.update_geometry()
            else:
                exclude = self.interfaces.all_facets if self.interfaces is not None else None
                self.bulk = BulkOperator(self.W, np.sqrt(rho * (lam + 2 * mu)),
                                         np.sqrt(rho * mu), backend=self.kernel,
                                         exclude=exclude)
            self.mass = ReferenceMass(self.bulk.ref, self.bulk.dofs, self.bulk.geo.nc_owned,
                                      self.bulk.geo.detJ, rho, lam, mu, self.comm,
                                      backend=self.kernel)
        self.h_min = self._min_size()
        self.dt_limit = stability_limit(self.h_min, self.c_max, self.degree, self.rk_order)

    def _cell_material(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """rho, effective lambda and mu per local cell (owned then ghost)."""
        tdim = 2
        nc = (self.msh.topology.index_map(tdim).size_local
              + self.msh.topology.index_map(tdim).num_ghosts)
        out = []
        for f in (self.mat.rho, self.mat.lam, self.mat.mu):
            if isinstance(f, fem.Constant):
                out.append(np.full(nc, float(f.value)))
            else:
                out.append(f.x.array[f.function_space.dofmap.list[:nc, 0]].copy())
        return out[0], out[1], out[2]

    def _min_size(self) -> float:
        """Smallest inscribed-circle diameter over owned cells, reduced over ranks."""
        x = self.msh.geometry.x
        cells = self.msh.geometry.dofmaps[0][: self.num_cells_owned]
        a, b, c = x[cells[:, 0], :2], x[cells[:, 1], :2], x[cells[:, 2], :2]
        la_, lb, lc = (np.linalg.norm(b - c, axis=1), np.linalg.norm(c - a, axis=1),
                       np.linalg.norm(a - b, axis=1))
        area = 0.5 * np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
        d = 4.0 * area / (la_ + lb + lc)
        local = float(d.min()) if d.size else math.inf
        return float(self.comm.allreduce(local, op=MPI.MIN))

    def _tag_boundary(self) -> None:
        g = self.scene["geometry"]
        x0, y0 = g["origin"]
        x1, y1 = x0 + g["width"], y0 + g["height"]
        tol = 1e-9 * max(g["width"], g["height"])
        tdim = 2
        bfacets = dmesh.exterior_facet_indices(self.msh.topology)
        mid = dmesh.compute_midpoints(self.msh, tdim - 1, bfacets)
        if g["kind"] == "wellbore":  # chords of the circles: split at the mean radius
            r = np.hypot(mid[:, 0] - x0, mid[:, 1] - y0)
            inner = r < 0.5 * (g["radius"] + self.outer_radius)
            on_side = {"bore": (inner, r), "outer": (~inner, r)}
        else:
            on_side = {
                "left": (np.abs(mid[:, 0] - x0) < tol, mid[:, 1]),
                "right": (np.abs(mid[:, 0] - x1) < tol, mid[:, 1]),
                "bottom": (np.abs(mid[:, 1] - y0) < tol, mid[:, 0]),
                "top": (np.abs(mid[:, 1] - y1) < tol, mid[:, 0]),
            }
        tags = np.full(bfacets.size, FREE_TAG, dtype=np.int32)
        self.parts: list[BoundaryPart] = []
        for i, b in enumerate(self.scene["boundary"]):
            mask, s = on_side[b["side"]]
            if b["interval"] is not None:
                lo, hi = b["interval"]
                mask = mask & (s >= lo) & (s <= hi)
            tags[mask] = i + 1
            part = BoundaryPart(index=i, tag=i + 1, kind=b["kind"],
                                name=f"{b['kind']}[{i}]:{b['side']}")
            if b["kind"] in ("traction", "pressure", "velocity"):
                part.g = from_spec(b["time"])
                part.g_const = fem.Constant(self.msh, part.g(0.0))
                pt = b["pressure_time"]
                if b["kind"] == "traction" and b["pressure"] != 0.0:
                    part.gp = part.g if pt["kind"] == "same" else from_spec(pt)
                    part.gp_const = fem.Constant(self.msh, part.gp(0.0))
            self.parts.append(part)
        ent, val = bfacets, tags
        if self.interfaces is not None:  # interior facets: bonded, or one tag per interface
            fmap = self.msh.topology.index_map(tdim - 1)
            nf = fmap.size_local + fmap.num_ghosts
            itag = np.full(nf, BONDED_TAG, dtype=np.int32)
            for facets, tag in self.interfaces.tag_values():
                itag[facets] = tag
            itag[bfacets] = -1
            inner = np.flatnonzero(itag >= 0).astype(np.int32)
            ent = np.concatenate([bfacets, inner])
            val = np.concatenate([tags, itag[inner]])
        order = np.argsort(ent)
        self.facet_tags = dmesh.meshtags(self.msh, tdim - 1, ent[order], val[order])
        self.dS_data: list[tuple[int, np.ndarray]] | None = None
        if self.interfaces is not None:  # one list of interior-facet domains for every dS
            bonded_facets = np.flatnonzero(
                np.isin(np.arange(nf), inner) & (itag == BONDED_TAG)).astype(np.int32)
            data = fem.compute_integration_domains(fem.IntegralType.interior_facet,
                                                   self.msh.topology, bonded_facets)
            self.dS_data = [(BONDED_TAG, np.asarray(data, dtype=np.int32).ravel()),
                            *self.interfaces.integration_data()]
            self.interfaces.set_measure(self.dS_data)
        self.ds = ufl.Measure("ds", self.msh, subdomain_data=self.facet_tags,
                              metadata={"quadrature_degree": 2 * self.degree})
        # Only parts that own facets somewhere contribute terms.
        for part in self.parts:
            part.facets = bfacets[tags == part.tag]
        counts = self.comm.allreduce(np.array([p.facets.size for p in self.parts] +
                                              [int(np.sum(tags == FREE_TAG))]), op=MPI.SUM)
        self._part_counts = counts

    def _exact(self, x: Any, t: Any) -> tuple[Any, Any]:
        ini = self.scene["initial"]
        length = ini["wavelength"] if ini["profile"] == "sine" else ini["width"]
        return plane_wave(x, t, wave=ini["wave"], angle_deg=ini["angle"],
                          amplitude=ini["amplitude"], kind=ini["profile"], length=length,
                          x0=tuple(ini["x0"]), rho=self.mat.rho, lam=self.mat.lam,
                          mu=self.mat.mu)

    def _build_forms(self) -> None:
        w, tau = ufl.TestFunctions(self.W)
        v, sigma = ufl.split(self.q)
        n = ufl.FacetNormal(self.msh)
        mat = self.mat
        Z1, Z2 = mat.Z1, mat.Z2
        p = self.degree
        terms: dict[str, Any] = {}
        terms["volume"] = F.volume_term(v, sigma, w, tau, self.dx)
        itf = self.interfaces
        dS_bonded = self.dS
        if itf is not None:
            dS_bonded = ufl.Measure("dS", self.msh, subdomain_data=self.dS_data,
                                    metadata={"quadrature_degree": 2 * p})(BONDED_TAG)
        terms["interior-flux:bonded"] = F.interior_flux_term(v, sigma, w, tau, mat, n, dS_bonded)
        if itf is not None:
            terms.update(itf.terms(v, sigma, w, tau, mat, n))
            itf.build(v, sigma, mat, n)
        work: list[Any] = []
        radiated: list[Any] = []
        x = ufl.SpatialCoordinate(self.msh)
        s = ufl.dot(sigma, n)
        if self._part_counts[-1] > 0:
            flux = riemann.traction(s, v, Z1, Z2, ufl.as_vector([0.0, 0.0]), n)
            terms["boundary:free"] = F.boundary_term(v, sigma, w, tau, flux, n,
                                                     self.ds(FREE_TAG))
        hi_q = {"quadrature_degree": 2 * p + 4}
        for part, count in zip(self.parts, self._part_counts[:-1], strict=True):
            if count == 0:
                continue
            b = self.scene["boundary"][part.index]
            dsi = self.ds(part.tag)
            if part.kind == "free":
                flux = riemann.traction(s, v, Z1, Z2, ufl.as_vector([0.0, 0.0]), n)
            elif part.kind == "traction":
                S = part.g_const * ufl.as_vector([float(c) for c in b["value"]])
                if part.gp_const is not None:
                    S = S - part.gp_const * float(b["pressure"]) * n
                flux = riemann.traction(s, v, Z1, Z2, S, n)
                work.append(ufl.dot(flux.s, flux.v_plus) * dsi)
            elif part.kind == "pressure":
                S = -part.g_const * float(b["pressure"]) * n
                flux = riemann.traction(s, v, Z1, Z2, S, n)
                work.append(ufl.dot(flux.s, flux.v_plus) * dsi)
            elif part.kind == "velocity":
                V = part.g_const * ufl.as_vector([float(c) for c in b["value"]])
                flux = riemann.velocity(s, v, Z1, Z2, V, n)
                work.append(ufl.dot(flux.s, flux.v_plus) * dsi)
            elif part.kind == "absorbing" and any(b["far_stress"]):
                sxx, syy, sxy = (float(c) for c in b["far_stress"])
                s_far = ufl.dot(ufl.as_matrix([[sxx, sxy], [sxy, syy]]), n)
                flux = riemann.exterior_state(s, v, Z1, Z2, s_far, ufl.as_vector([0.0, 0.0]),
                                              n)
                radiated.append(ufl.dot(flux.s, flux.v_plus) * dsi)
            elif part.kind == "absorbing":
                flux = riemann.absorbing(s, v, Z1, Z2, n)
                radiated.append(ufl.dot(flux.s, flux.v_plus) * dsi)
            elif part.kind == "symmetry":
                flux = riemann.symmetry(s, v, Z1, Z2, n)
            elif part.kind == "exact":
                v_ex, sig_ex = self._exact(x, self.t)
                flux = riemann.exterior_state(s, v, Z1, Z2, ufl.dot(sig_ex, n), v_ex, n)
                dsi = self.ds(part.tag, metadata=hi_q)
                radiated.append(ufl.dot(flux.s, flux.v_plus) * dsi)
            else:  # pragma: no cover - the scene validator refuses other kinds
                raise ValueError(part.kind)
            terms[f"boundary:{part.name}"] = F.boundary_term(v, sigma, w, tau, flux, n, dsi)
        self.sources: list[tuple[Callable[[float], float], Any]] = []
        dxq = ufl.Measure("dx", self.msh, metadata=hi_q)
        for i, src in enumerate(self.scene["source"]):
            g = from_spec(src["time"])
            gc = fem.Constant(self.msh, g(0.0))
            self.sources.append((g, gc))
            r2 = (x[0] - src["x"][0]) ** 2 + (x[1] - src["x"][1]) ** 2
            G = ufl.exp(-r2 / src["radius"] ** 2) / (math.pi * src["radius"] ** 2)
            if src["kind"] == "point-force":
                f = gc * G * ufl.as_vector([float(c) for c in src["force"]])
            else:  # isotropic moment M0 I: equivalent body force -M0 grad G
                f = -gc * float(src["moment"]) * ufl.grad(G)
            terms[f"source:{src['kind']}[{i}]"] = F.source_term(f, w, dxq)
            work.append(ufl.dot(f, v) * dxq)
        self.term_forms = terms
        self.terms = list(terms)
        bulk_terms = ("volume", "interior-flux:bonded")
        em = itf.forms_entity_maps if itf is not None else None
        if self.kernel == "ufl":
            self.L: fem.Form | None = fem.form(sum(terms.values()), entity_maps=em)
        else:  # volume and interior fluxes come from the bulk kernel (same terms, checked)
            rest = [f for k, f in terms.items() if k not in bulk_terms]
            self.L = fem.form(sum(rest), entity_maps=em) if rest else None
        self.work_form = fem.form(sum(work)) if work else None
        self.radiated_form = fem.form(sum(radiated)) if radiated else None
        # Energy-norm error against the exact solution (plane-wave scenes only).
        self.error_form = None
        if self.has_exact_solution:
            v_ex, sig_ex = self._exact(x, self.t)
            kin, strain = F.energy_density(v - v_ex, sigma - sig_ex, mat)
            ek, es = F.energy_density(v_ex, sig_ex, mat)
            self.error_form = (fem.form((kin + strain) * dxq), fem.form((ek + es) * dxq))

    @property
    def has_exact_solution(self) -> bool:
        """True when the plane wave is the exact solution: one material, all sides 'exact'."""
        sc = self.scene
        sides = {b["side"] for b in sc["boundary"]
                 if b["kind"] == "exact" and b["interval"] is None}
        return (sc["initial"]["kind"] == "plane-wave" and not sc["material"]["regions"]
                and not sc["source"] and sides == {"left", "right", "bottom", "top"}
                and all(b["kind"] == "exact" for b in sc["boundary"]))

    def _mass_form(self) -> fem.Form:
        dv, dsig = ufl.TrialFunctions(self.W)
        w, tau = ufl.TestFunctions(self.W)
        return fem.form(F.mass_term(dv, dsig, w, tau, self.mat, self.dx))

    # --- evaluation ---------------------------------------------------------------------
    def set_time(self, t: float) -> None:
        """Update the time constant and every load's time-function value."""
        self.t.value = t
        for part in self.parts:
            if part.g is not None:
                part.g_const.value = part.g(t)
            if part.gp is not None:
                part.gp_const.value = part.gp(t)
        for g, gc in self.sources:
            gc.value = g(t)
        if self.interfaces is not None:
            self.interfaces.set_time(t)

    def new_vector(self) -> la.Vector:
        """A zero ghosted vector shaped like the state."""
        return la.vector(self.W.dofmap.index_map, self.W.dofmap.index_map_bs)

    def rhs(self, t: float, y: np.ndarray, out: la.Vector) -> float:
        """Out = M^-1 R(t, y) on all local dofs (ghosts updated); returns the power y.R."""
        if y is not self.q.x.array:  # integrators may stage directly in the state vector
            self.q.x.array[:] = y
        self.set_time(t)
        b = self._b
        b.array[:] = 0.0
        if self.bulk is not None:
            self.bulk.apply(y, b.array)  # owned cells only, complete: no reverse scatter
            if self.L is not None:  # boundary, source (owned cells) and interface terms
                fem.assemble_vector(b.array, self.L)
                if self.interfaces is not None:  # interface facets also feed ghost cells
                    b.scatter_reverse(la.InsertMode.add)
        else:
            fem.assemble_vector(b.array, self.L)
            b.scatter_reverse(la.InsertMode.add)
        power = self.mass.owned_dot(y, b.array)
        self.mass.solve(b.array, out)
        return power

    def rates(self) -> dict[str, float]:
        """Energy rates at the current state, reduced over ranks.

        Load work (including crack-face pressure), radiated power and, with interfaces, the
        friction dissipation and all dissipation on interface facets.
        """
        w = fem.assemble_scalar(self.work_form) if self.work_form is not None else 0.0
        r = fem.assemble_scalar(self.radiated_form) if self.radiated_form is not None else 0.0
        w, r = self.comm.allreduce(np.array([w, r]), op=MPI.SUM)
        out = {"work": float(w), "radiated": float(r)}
        if self.interfaces is not None:
            ir = self.interfaces.rates()
            out["work"] += ir["crack_work"]
            out["friction"] = ir["friction"]
            out["interface_dissipated"] = ir["interface_dissipated"] + ir["crack_work"]
        return out

    def aux_rate(self) -> np.ndarray | None:
        """Rate of the auxiliary state (the interface gap) at the current stage."""
        return self.interfaces.aux_rate() if self.interfaces is not None else None

    def energies(self, y: np.ndarray) -> tuple[float, float]:
        """Kinetic and strain energy of state y (reduced over ranks)."""
        return self.mass.energies(y, self.comm)

    def initial_state(self) -> np.ndarray:
        """The scene's initial state, L2-projected (energy inner product) onto the space."""
        ini = self.scene["initial"]
        y = self.new_vector()
        if ini["kind"] == "rest":
            return y.array.copy()
        x = ufl.SpatialCoordinate(self.msh)
        if ini["kind"] == "uniform":
            def state(r: dict[str, Any]) -> tuple[Any, Any]:
                sxx, syy, sxy = (float(c) for c in r["sigma"])
                return (ufl.as_vector([float(c) for c in r["v"]]),
                        ufl.as_matrix([[sxx, sxy], [sxy, syy]]))

            v0, s0 = state(ini)
            for r in ini["regions"]:  # later regions override earlier ones
                bx = r["box"]
                inside = ufl.conditional(
                    ufl.And(ufl.And(ufl.ge(x[0], bx[0]), ufl.le(x[0], bx[2])),
                            ufl.And(ufl.ge(x[1], bx[1]), ufl.le(x[1], bx[3]))), 1.0, 0.0)
                vr, sr = state(r)
                v0 = v0 + inside * (vr - v0)
                s0 = s0 + inside * (sr - s0)
        else:
            v0, s0 = self._exact(x, 0.0)
        w, tau = ufl.TestFunctions(self.W)
        dxq = ufl.Measure("dx", self.msh, metadata={"quadrature_degree": 2 * self.degree + 4})
        rhs = fem.form(F.mass_term(v0, s0, w, tau, self.mat, dxq))
        b = la.vector(self.W.dofmap.index_map, self.W.dofmap.index_map_bs)
        fem.assemble_vector(b.array, rhs)
        b.scatter_reverse(la.InsertMode.add)
        self.mass.solve(b.array, y)
        return y.array.copy()

    def error(self, y: np.ndarray, t: float, norm: str = "energy") -> float:
        """Relative error against the plane-wave solution at time t.

        ``norm = "energy"`` (velocity and stress) or ``"velocity"`` (rho-weighted L2 of v).
        """
        if norm == "velocity":
            return self._velocity_error(y, t)
        if self.error_form is None:
            raise ValueError("no exact solution for this scene (initial.kind != 'plane-wave')")
        self.q.x.array[:] = y
        self.t.value = t
        e = self.comm.allreduce(fem.assemble_scalar(self.error_form[0]), op=MPI.SUM)
        r = self.comm.allreduce(fem.assemble_scalar(self.error_form[1]), op=MPI.SUM)
        return math.sqrt(e / r)

    def _velocity_error(self, y: np.ndarray, t: float) -> float:
        x = ufl.SpatialCoordinate(self.msh)
        v_ex, _ = self._exact(x, self.t)
        v, _ = ufl.split(self.q)
        dxq = ufl.Measure("dx", self.msh, metadata={"quadrature_degree": 2 * self.degree + 4})
        if not hasattr(self, "_verr"):
            self._verr = (fem.form(self.mat.rho * ufl.inner(v - v_ex, v - v_ex) * dxq),
                          fem.form(self.mat.rho * ufl.inner(v_ex, v_ex) * dxq))
        self.q.x.array[:] = y
        self.t.value = t
        e = self.comm.allreduce(fem.assemble_scalar(self._verr[0]), op=MPI.SUM)
        r = self.comm.allreduce(fem.assemble_scalar(self._verr[1]), op=MPI.SUM)
        return math.sqrt(e / r)

    @property
    def num_dofs(self) -> int:
        """Global number of degrees of freedom."""
        im = self.W.dofmap.index_map
        return im.size_global * self.W.dofmap.index_map_bs

    def model_terms(self) -> list[str]:
        """Names of the terms the right-hand side assembles, and the kernels the run uses."""
        out = list(self.terms)
        if self.interfaces is not None:
            out.append("interface-fields:D,eta,gap")
            out += [f"damage-ode[{i}]" for i, e in enumerate(self.interfaces.evolving) if e]
        return out

