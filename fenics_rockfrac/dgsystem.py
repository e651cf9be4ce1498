"""The semi-discrete DG system M dq/dt = R(t, q) of a domain: named terms, rhs, energy rates.

R is a named sum of the terms of :mod:`fenics_rockfrac.forms` (volume, bonded interior flux,
the interface targets, one term per boundary part with its kind's data and flux
(:class:`~fenics_rockfrac.forms.boundary.BoundaryKind`), sources, and the user's terms of
:mod:`fenics_rockfrac.forms.user`). With ``numerics.kernel = "c"`` (or ``"numpy"``) the volume
and bonded-flux terms come from the bulk kernel (equal to the UFL terms to round-off) and the
rest is assembled by DOLFINx; ``"ufl"`` (or a user interior flux) assembles everything.
Time schemes only call :meth:`DGSystem.rhs` and :meth:`DGSystem.rates`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import ufl
from dolfinx import fem, la
from mpi4py import MPI

from fenics_rockfrac import forms as F
from fenics_rockfrac.compat import assemble_into, set_constant
from fenics_rockfrac.dgspace import DGSpace, plane_wave_state
from fenics_rockfrac.domain import BONDED_TAG, FREE_TAG, BoundaryPart
from fenics_rockfrac.formcache import FormCache, Recipe, data_roles, record, replay
from fenics_rockfrac.forms.boundary import BoundaryKind, boundary_flux, boundary_kind
from fenics_rockfrac.forms.user import Extensions, FormContext, term_power
from fenics_rockfrac.interface_set import InterfaceForms, InterfaceSet
from fenics_rockfrac.kernels import BulkOperator
from fenics_rockfrac.material import impedances
from fenics_rockfrac.sources import source_force
from fenics_rockfrac.symmetry import source_images
from fenics_rockfrac.timefunctions import from_spec

__all__ = ["CFL_LIMIT", "DGSystem", "RateForms", "UFLForms", "stability_limit"]

# Stable Courant numbers dt c_d,max (2p+1) / h_min (h_min: smallest inscribed-circle diameter)
# per (RK order, degree p). Measured from the eigenvalues of the assembled operator on
# structured and unstructured meshes (the smallest over meshes: RK3 1.13/1.06/1.00/0.91,
# RK4 1.26/1.18/1.12/1.01 for p = 1..4), then times ~0.85 for safety. tests/test_stability.py
# re-measures the true limit and checks that it lies above these values.
CFL_LIMIT = {
    3: {1: 0.95, 2: 0.9, 3: 0.85, 4: 0.77},
    4: {1: 1.05, 2: 1.0, 3: 0.95, 4: 0.85},
}
BULK_TERMS = ("volume", "interior-flux:bonded")


def _form_sum(forms: list[Any]) -> Any:
    """The sum of UFL forms as one Form (``sum`` builds, and analyses, every partial sum)."""
    if not forms:
        return None
    return ufl.Form([itg for f in forms for itg in f.integrals()])


def stability_limit(h_min: Any, c_max: Any, degree: int, rk_order: int) -> Any:
    """Largest explicit step the solver accepts, from ``CFL_LIMIT`` and the smallest cell.

    Elementwise for arrays (each cell's own limit from its size and wave speed).
    """
    return CFL_LIMIT[rk_order][degree] * h_min / (c_max * (2 * degree + 1))


@dataclass
class UFLForms:
    """The UFL sums behind the compiled forms (local time stepping restricts them to clusters).

    Attributes:
        L: Every term the bulk kernel does not evaluate (None: none).
        work: Power of the loads (boundary parts, sources, user work terms).
        radiated: Power through absorbing / exact / far-stress boundaries.
        dissipation: (name, power) of each user dissipation term and each boundary part whose
            kind books its power as dissipated (``boundary:<part name>``).
    """

    L: Any = None
    work: Any = None
    radiated: Any = None
    dissipation: list[tuple[str, Any]] = field(default_factory=list)


@dataclass
class RateForms:
    """Compiled power forms whose integrals are the energy rates (None: nothing there)."""

    work: fem.Form | None = None
    radiated: fem.Form | None = None
    dissipation: list[tuple[str, fem.Form | None]] = field(default_factory=list)


class DGSystem:
    """The right-hand side, loads and energy rates of the DG form on a space.

    Args:
        space: The DG space (its domain gives boundary parts, sources, interfaces).
        extensions: User terms and an optional interior flux.
        cache: Compiled forms of earlier systems of the same run (a method's rebuilds on
            new meshes, :mod:`~fenics_rockfrac.formcache`); None compiles every form.
    """

    def __init__(self, space: DGSpace, extensions: Extensions | None = None,
                 cache: FormCache | None = None) -> None:
        self.space, self.domain = space, space.domain
        self.cache = cache or FormCache()
        self.extensions = extensions or Extensions()
        self.degree = p = space.degree
        self.comm = space.comm
        msh = space.msh
        self.q = space.q
        self._q_addr = self.q.x.array.ctypes.data  # (x.array is a new view at every call)
        self.t = fem.Constant(msh, 0.0)
        self.dx = ufl.Measure("dx", msh, metadata={"quadrature_degree": 2 * p})
        self.ds = ufl.Measure("ds", msh, subdomain_data=self.domain.facet_tags,
                              metadata={"quadrature_degree": 2 * p})
        self.interfaces = (InterfaceSet(self.domain, p, self.cache)
                           if self.domain.interfaces is not None else None)
        self._loads: list[tuple[Callable[[float], float], Any]] = []  # (g, its Constant)
        kernel = space.kernel
        if self.extensions.interior_flux is not None:
            kernel = "ufl"  # the compiled bulk kernel implements the bonded flux only
        self.kernel = kernel
        self._part_loads = self._make_part_loads()
        self._build_forms()
        self._b = space.new_vector()
        self.bulk: BulkOperator | None = None
        if kernel != "ufl":
            d = self.domain
            exclude = self.interfaces.all_facets if self.interfaces is not None else None
            self.bulk = BulkOperator(space.W, *impedances(d.cell_rho, d.cell_lam, d.cell_mu),
                                     backend=kernel,
                                     exclude=exclude)

    # --- forms ------------------------------------------------------------------------------
    def _constant(self, g: Callable[[float], float] | None) -> Any:
        assert g is not None, "a load part without its time function"
        c = fem.Constant(self.space.msh, g(0.0))
        self._loads.append((g, c))
        return c

    def _make_part_loads(self) -> dict[str, tuple[Any, Any]]:
        """Each load part's time-function Constants (g, g' or None), made before any UFL.

        The forms' data exist without their UFL, so a rebuild can replay its forms.
        """
        out: dict[str, tuple[Any, Any]] = {}
        for part in self.domain.active_parts():
            if boundary_kind(part.kind).load is not None:
                g = self._constant(part.g)
                out[part.name] = (g, self._constant(part.gp) if part.gp is not None else None)
        return out

    def _boundary_data(self, part: BoundaryPart, kind: BoundaryKind, x: Any,
                       n: Any) -> tuple[Any, Any]:
        """The kind's data for a part (None: none) and a static exterior traction (or None).

        A load's time functions become Constants updated by :meth:`set_time`.
        """
        b = part.spec
        if kind.load is not None:
            g, gp = self._part_loads[part.name]
            return kind.load(b, g, gp, n, lambda c: ufl.as_vector([float(a) for a in c])), None
        if kind.plane_wave:
            v_ex, sig_ex = plane_wave_state(self.domain.scene, x, self.t, self.domain.mat)
            return (ufl.dot(sig_ex, n), v_ex), None
        ext = kind.exterior(b) if kind.exterior is not None else None
        if ext is not None:
            vx, vy, sxx, syy, sxy = ext
            s_ext = ufl.dot(ufl.as_matrix([[sxx, sxy], [sxy, syy]]), n)
            return (s_ext, ufl.as_vector([vx, vy])), s_ext
        return None, None

    def context(self) -> FormContext:
        """What term builders see (the state, tests, material, measures, time)."""
        test = ufl.TestFunction(self.space.W)
        w, tau = ufl.split(test)
        v, sigma = ufl.split(self.q)
        msh = self.space.msh
        return FormContext(v=v, sigma=sigma, w=w, tau=tau, mat=self.domain.mat,
                           n=ufl.FacetNormal(msh), x=ufl.SpatialCoordinate(msh), t=self.t,
                           dx=self.dx, ds=ufl.Measure("ds", msh, metadata={
                               "quadrature_degree": 2 * self.degree}),
                           dS=ufl.Measure("dS", msh, metadata={
                               "quadrature_degree": 2 * self.degree}),
                           mesh=msh, degree=self.degree, test=test, state=self.q)

    def _boundary_terms(self, c: FormContext, terms: dict[str, Any], work: list[Any],
                        radiated: list[Any], dissipation: list[tuple[str, Any]]) -> None:
        mat, n = self.domain.mat, c.n
        s = ufl.dot(c.sigma, n)
        if self.domain.free_count > 0:
            flux = boundary_flux("free", s, c.v, mat.Z1, mat.Z2, n)
            terms["boundary:free"] = F.boundary_term(c.v, c.sigma, c.w, c.tau, flux, n,
                                                     self.ds(FREE_TAG))
        hi_q = {"quadrature_degree": 2 * self.degree + 4}
        for part in self.domain.active_parts():
            kind = boundary_kind(part.kind)
            # a plane wave is no polynomial: a higher quadrature
            dsi = self.ds(part.tag, metadata=hi_q) if kind.plane_wave else self.ds(part.tag)
            data, static = self._boundary_data(part, kind, c.x, n)
            flux = kind.flux(s, c.v, mat.Z1, mat.Z2, n, data, kind.param_values(part.spec))
            # a static exterior traction (a far stress) is a load: its power is work
            for booked, power in kind.powers(flux, static).items():
                if booked == "dissipated":
                    dissipation.append((f"boundary:{part.name}", power * dsi))
                else:
                    {"work": work, "radiated": radiated}[booked].append(power * dsi)
            terms[f"boundary:{part.name}"] = F.boundary_term(c.v, c.sigma, c.w, c.tau, flux, n,
                                                             dsi)

    def _build_forms(self) -> None:
        """The compiled forms: replayed from the run's recipes, else built from UFL."""
        self._ufl_forms: UFLForms | None = None
        self._term_forms: dict[str, Any] = {}
        # (type, subdomain id) of each integral of L, work, radiated and each dissipation
        # form, by name (how LTS restricts them to clusters); the forms' recipes (None: the
        # forms are not replayable)
        self.integrals: dict[str, list[tuple[str, Any]]] = {}
        self.recipes: dict[str, Recipe | None] | None = None
        key = self._replay_key()
        if key is not None and self._replay(key):
            return
        self._build_ufl()
        u, itf = self.ufl_forms, self.interfaces
        em = self.entity_maps
        # the structure of these forms: their terms, the interface flags, the degree
        self.form_key = fkey = (self.degree, self.kernel, tuple(self.terms), None if itf is None
                                else (itf.prestressed, itf.weakening))
        form = self.cache.form
        self.L: fem.Form | None = form(("L", fkey), u.L, em) if u.L is not None else None
        self.rate_forms = RateForms(
            work=form(("work", fkey), u.work) if u.work is not None else None,
            radiated=form(("radiated", fkey), u.radiated) if u.radiated is not None else None,
            dissipation=[(name, form(("dissipation", name, fkey), f))
                         for name, f in u.dissipation])
        if itf is not None:
            itf.compile()
        if key is not None:
            self._keep_recipes(key)

    def _build_ufl(self) -> None:
        """The UFL terms and power forms (compiled by :meth:`_build_forms`, or on demand)."""
        c = self.context()
        mat, msh = self.domain.mat, self.space.msh
        terms: dict[str, Any] = {"volume": F.volume_term(c.v, c.sigma, c.w, c.tau, self.dx)}
        itf = self.interfaces
        dS = ufl.Measure("dS", msh, metadata={"quadrature_degree": 2 * self.degree})
        if itf is not None:
            dS = ufl.Measure("dS", msh, subdomain_data=self.domain.dS_data,
                             metadata={"quadrature_degree": 2 * self.degree})(BONDED_TAG)
        flux = self.extensions.interior_flux or F.bonded_flux
        user = self.extensions.interior_flux is not None
        name = "interior-flux:user" if user else "interior-flux:bonded"
        terms[name] = F.interior_flux_term(c.v, c.sigma, c.w, c.tau, mat, c.n, dS, flux)
        if itf is not None:
            terms.update(itf.terms(c.v, c.sigma, c.w, c.tau, mat, c.n))
            itf.build(c.v, c.sigma, mat, c.n)
        work: list[Any] = []
        radiated: list[Any] = []
        dissipation: list[tuple[str, Any]] = []
        self._boundary_terms(c, terms, work, radiated, dissipation)
        dxq = ufl.Measure("dx", msh, metadata={"quadrature_degree": 2 * self.degree + 4})
        for i, src in enumerate(self.domain.scene.source):
            f = source_force(src, msh, self.degree, self._constant(from_spec(src.time)), i,
                             source_images(self.domain.scene, src, i))
            terms[f"source:{src.kind}[{i}]"] = F.source_term(f, c.w, dxq)
            work.append(ufl.dot(f, c.v) * dxq)
        for term in self.extensions.terms:
            form = term.form(c)
            terms[f"user:{term.name}"] = form
            power = term_power(form, c)
            (work.append(power) if term.energy == "work" else dissipation.append(
                (term.name, power)))
        self._term_forms = terms
        self.terms = list(terms)
        self.entity_maps = itf.forms_entity_maps if itf is not None else None
        rest = [f for k, f in terms.items() if self.kernel == "ufl" or k not in BULK_TERMS]
        self._ufl_forms = u = UFLForms(L=_form_sum(rest), work=_form_sum(work),
                                       radiated=_form_sum(radiated), dissipation=dissipation)
        forms = {"L": u.L, "work": u.work, "radiated": u.radiated,
                 **{f"dissipation:{name}": f for name, f in u.dissipation}}
        self.integrals = {k: [(i.integral_type(), i.subdomain_id()) for i in f.integrals()]
                          for k, f in forms.items() if f is not None}

    @property
    def ufl_forms(self) -> UFLForms:
        """The UFL sums behind the compiled forms (built on first use after a replay)."""
        if self._ufl_forms is None:
            self._build_ufl()
        assert self._ufl_forms is not None
        return self._ufl_forms

    @property
    def term_forms(self) -> dict[str, Any]:
        """The named UFL terms of R (built on first use after a replay)."""
        self.ufl_forms  # noqa: B018 (builds them when a replay did not)
        return self._term_forms

    # --- recipes: a rebuild without UFL (formcache module docstring) ------------------------
    def _replay_key(self) -> Any:
        """The structure of this system's forms without building them (None: no replay).

        Sources and user terms make data objects of their own while their UFL is built, so a
        system with any of them always builds its UFL.
        """
        ext = self.extensions
        if self.domain.scene.source or ext.terms or ext.interior_flux is not None:
            return None
        itf = self.interfaces
        parts = tuple((p.name, p.kind, p.gp is not None) for p in self.domain.active_parts())
        return ("system", self.degree, self.kernel, self.domain.free_count > 0, parts,
                None if itf is None else (itf.qdeg, itf.prestressed, itf.weakening))

    def roles(self) -> dict[str, Any]:
        """The data objects this system's forms refer to, by name."""
        sp, itf = self.space, self.interfaces
        owners: dict[str, Any] = {"system": self, "space": sp, "domain": self.domain,
                                  "mat": self.domain.mat,
                                  "spaces": {"W": sp.W, "q": sp.q, "msh": sp.msh},
                                  "loads": {str(i): c for i, (_, c) in enumerate(self._loads)}}
        if itf is not None:
            owners["itf"] = itf
        return data_roles(**owners)

    def _named_forms(self) -> dict[str, tuple[fem.Form | None, Any, bool]]:
        """Every compiled form with its UFL form and whether it takes the entity maps."""
        u, r = self.ufl_forms, self.rate_forms
        out: dict[str, tuple[fem.Form | None, Any, bool]] = {
            "L": (self.L, u.L, True), "work": (r.work, u.work, False),
            "radiated": (r.radiated, u.radiated, False)}
        for k, ((name, f), (_, g)) in enumerate(zip(r.dissipation, u.dissipation, strict=True)):
            out[f"dissipation[{k}]:{name}"] = (f, g, False)
        if self.interfaces is not None:
            out.update(self.interfaces.named_forms())
        return out

    def _keep_recipes(self, key: Any) -> None:
        """Record every form's recipe (all of them, or none) for the next system of ``key``."""
        roles = self.roles()
        recipes: dict[str, Recipe | None] = {}
        maps: set[str] = set()
        for name, (compiled, form, takes_maps) in self._named_forms().items():
            if compiled is None:
                recipes[name] = None
                continue
            got = record(compiled, form, roles)
            if got is None:
                return  # an object that is no role: this structure always builds its UFL
            recipes[name] = got
            if takes_maps:
                maps.add(name)
        dissipation = [name for name, _ in self.rate_forms.dissipation]
        self.cache.keep(key, (recipes, maps, self.terms, self.form_key, dissipation,
                              self.integrals))
        self.recipes = recipes
        if self.interfaces is not None:
            self.interfaces.recipes = (recipes, self.roles)

    def _replay(self, key: Any) -> bool:
        """Build every form from the recipes of ``key``; False where one does not apply."""
        kept = self.cache.recipes(key)
        if kept is None:
            return False
        recipes, maps, terms, form_key, dissipation, integrals = kept
        roles = self.roles()
        itf = self.interfaces
        em = itf.forms_entity_maps if itf is not None else None
        built: dict[str, fem.Form | None] = {}
        for name, rec in recipes.items():
            f = None if rec is None else replay(rec, roles, em if name in maps else None)
            if rec is not None and f is None:
                return False
            built[name] = f
        self.terms, self.form_key, self.entity_maps = list(terms), form_key, em
        self.integrals, self.recipes = integrals, recipes
        if itf is not None:
            itf.recipes = (recipes, self.roles)
        self.L = built["L"]
        self.rate_forms = RateForms(
            work=built["work"], radiated=built["radiated"],
            dissipation=[(name, built[f"dissipation[{k}]:{name}"])
                         for k, name in enumerate(dissipation)])
        if itf is not None:
            itf.set_forms(built, self._build_ufl)
        self.cache.replays += sum(f is not None for f in built.values())
        return True

    # --- evaluation -------------------------------------------------------------------------
    def set_time(self, t: float) -> None:
        """Update the time constant and every load's time-function value."""
        set_constant(self.t, t)
        for g, gc in self._loads:
            set_constant(gc, g(t))
        if self.interfaces is not None:
            self.interfaces.set_time(t)

    def rhs(self, t: float, y: np.ndarray, out: la.Vector) -> float:
        """Out = M^-1 R(t, y) on all local dofs (ghosts updated); returns the power y.R."""
        if y.ctypes.data != self._q_addr:  # integrators may stage in the state's own memory
            self.q.x.array[:] = y
        self.set_time(t)
        b = self._b
        b.array[:] = 0.0
        if self.bulk is not None:
            self.bulk.apply(y, b.array)  # owned cells only, complete: no reverse scatter
            if self.L is not None:  # boundary, source (owned cells) and interface terms
                assemble_into(b.array, self.L)
                if self.interfaces is not None:  # interface facets also feed ghost cells
                    b.scatter_reverse(la.InsertMode.add)
        else:
            assert self.L is not None
            assemble_into(b.array, self.L)
            b.scatter_reverse(la.InsertMode.add)
        mass = self.space.mass
        power = mass.owned_dot(y, b.array)
        mass.solve(b.array, out)
        return power

    def load(self, t: float, out: np.ndarray) -> None:
        """Out = R(t, 0) on owned dofs (the load part of the right-hand side)."""
        self.q.x.array[:] = 0.0
        self.set_time(t)
        b = self._b
        b.array[:] = 0.0
        if self.L is not None:
            assemble_into(b.array, self.L)
        b.scatter_reverse(la.InsertMode.add)
        out[:] = b.array[: out.size]

    def jacobian(self) -> Any:
        """dR/dq as a UFL bilinear form (R is linear without interfaces: R = K q + F(t))."""
        du = ufl.TrialFunction(self.space.W)
        return ufl.derivative(sum(self.term_forms.values()), self.q, du)

    def rates(self, forms: RateForms | None = None,
              interfaces: bool | InterfaceForms = True) -> dict[str, float]:
        """Energy rates at the current state, reduced over ranks.

        Load work (including crack-face pressure and user work terms), radiated power, the
        power of each user dissipation term and, with interfaces, the friction dissipation and
        all dissipation on interface facets.

        Args:
            forms: The power forms (default: the whole domain's; local time stepping passes
                a cluster's).
            interfaces: Include the interface rates: True for every interface facet, the
                forms of some of them (a cluster's), False for none.
        """
        f = forms if forms is not None else self.rate_forms
        vals = [fem.assemble_scalar(g) if g is not None else 0.0
                for g in (f.work, f.radiated, *(d for _, d in f.dissipation))]
        red = np.array(vals, dtype=float)
        if self.comm.size > 1:  # (in place on the buffer: no pickling at every stage)
            self.comm.Allreduce(MPI.IN_PLACE, red, op=MPI.SUM)
        out = {"work": float(red[0]), "radiated": float(red[1])}
        for k, (name, _) in enumerate(f.dissipation):
            out[f"term:{name}"] = -float(red[2 + k])  # energy taken out (>= 0 when damping)
        if self.interfaces is not None:
            part = interfaces if isinstance(interfaces, InterfaceForms) else None
            ir = (self.interfaces.rates(part) if interfaces is not False else
                  {"crack_work": 0.0, "friction": 0.0, "interface_dissipated": 0.0,
                   "fracture": 0.0, "prestress_work": 0.0})
            # the prestress releases energy into the bulk as a load would
            out["work"] += ir["crack_work"] + ir["prestress_work"]
            out["friction"] = ir["friction"]
            out["interface_dissipated"] = (ir["interface_dissipated"] + ir["crack_work"]
                                           + ir["prestress_work"])
            if self.interfaces.weakening:
                out["fracture"] = ir["fracture"]
            if self.interfaces.prestressed:
                out["prestress_work"] = ir["prestress_work"]
        return out

    def aux_rate(self, forms: InterfaceForms | None = None) -> np.ndarray:
        """Rate of the auxiliary state (interface gap and slip) at the current stage.

        At every interface point, or at those of ``forms`` (zero elsewhere).
        """
        assert self.interfaces is not None
        return self.interfaces.aux_rate(forms)

    def refresh_geometry(self) -> None:
        """After vertices moved (same topology and dofs): kernels and mass re-read the cells."""
        self.space.refresh()
        if self.bulk is not None:
            self.bulk.update_geometry()

    def model_terms(self) -> list[str]:
        """Names of the terms the right-hand side assembles, and the kernels the run uses."""
        out = list(self.terms)
        if self.interfaces is not None:
            out.append("interface-fields:D,eta,gap")
            out += [f"damage-ode[{i}]" for i, e in enumerate(self.interfaces.evolving) if e]
        return out
