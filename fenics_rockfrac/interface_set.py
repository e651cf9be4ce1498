"""Pre-existing interfaces in a run: facet fields, their forms and their evolution.

Interface facets (straight segments or polylines, meshed conformingly) form one facet submesh
Gamma. On it a
quadrature space Q (points = the facet Gauss points of the interface integrals) holds the
facet fields D (damage), eta (contact fraction), gap (normal displacement jump, the only
displacement the model needs) and s_bar (strength). The interface term of the right-hand side
is :func:`fenics_rockfrac.forms.interface_flux_term`, assembled by DOLFINx with entity maps.

Values of any UFL expression at the points are read by assembling ``g q('+') dS`` with q the
Q test function and dividing by the weights ``q('+') dS`` (quadrature functions have a
diagonal mass). Between steps (explicitly staggered, as the damage ODE is stiff only in D):

- the gap and the slip advance with the RK stages (``aux_rate``: d gap/dt = (v*- - v*+) . n,
  d slip/dt = a_SL |v_SL+ - v_SL-|, the tangential velocity jump while sliding);
- eta drops to 0 on separation and relaxes toward 1 in contact (t_contact);
- D follows (11)-(13) under the bonded traction of the new state, integrated exactly;
- k follows the point's friction law (:mod:`fenics_rockfrac.interface.friction`) from its slip,
  its along-fault coordinate and the time (a constant law never touches it).

A fault prestress T0 (normal and shear traction, MODEL.md section 9) is added to both sides'
perturbation tractions before the modes and targets are formed; the bulk receives the target
traction minus T0. Mode decisions, damage, friction and the sampled tractions all see the
total traction.

Everything here is invariant under swapping the '+' and '-' sides of a facet (n, the gap and
the slip direction all flip consistently), so no result depends on DOLFINx's choice of '+'.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import basix
import basix.ufl
import numpy as np
import ufl
from dolfinx import fem, la
from dolfinx import mesh as dmesh
from mpi4py import MPI

from fenics_rockfrac import forms as F
from fenics_rockfrac.compat import assemble_into, quadrature
from fenics_rockfrac.domain import IFACE_TAG, Domain
from fenics_rockfrac.formcache import FormCache, on_entities, replay
from fenics_rockfrac.interface.friction import FrictionLaw, friction_law
from fenics_rockfrac.interface.modes import bonded_parts, interface_modes, target_values
from fenics_rockfrac.interface.points import DamageLaw, advance_points, damage_targets
from fenics_rockfrac.interface.riemann import Side, bonded, separation, slip
from fenics_rockfrac.interface.strength import effective_stress, model_parameters
from fenics_rockfrac.timefunctions import from_spec


@dataclass
class InterfaceForms:
    """The compiled point-value and energy forms of a set of interface facets.

    Attributes:
        point: Forms ``g q('+') dS`` of the point values (weights ``w``, bonded normal and
            tangential tractions ``sn``, ``tb``, ``gap_rate``, target tractions ``tsn``,
            ``tst``, ``slip_rate``).
        rates: Energy rates (``friction``, ``crack_work``, ``interface_dissipated``,
            ``fracture``, ``prestress_work``; None where the set has no such term).
        points: Boolean mask of the set's points (None: every point).
        weights: Quadrature weights of the set's points (zero elsewhere).
    """

    point: dict[str, fem.Form]
    rates: dict[str, fem.Form | None]
    points: np.ndarray | None
    weights: np.ndarray


def law_of(spec: Any) -> DamageLaw:
    """The damage law of an interface table: its effective stress with matched parameters."""
    f = effective_stress(spec.model)
    params = model_parameters(spec.model, float(spec.k), float(spec.strength), spec.beta,
                              spec.t_cut)
    return DamageLaw(f, params, float(spec.tau), float(spec.a))

__all__ = ["GAP_TOL", "RUPTURE_RATE", "InterfaceForms", "InterfaceSet", "along_fault"]

GAP_TOL = 1e-10  # relative to the shortest interface facet
RUPTURE_RATE = 1e-3  # m/s: the slip rate whose first crossing is the rupture time (SCEC)


def along_fault(xy: np.ndarray, pieces: list[tuple[float, float, float, float]],
                origin: tuple[float, float] | None) -> np.ndarray:
    """The along-fault coordinate s (m) of points on a polyline: arc length from ``origin``.

    Each point is placed on its nearest piece; s counts from the first point, shifted so that
    the projection of ``origin`` (default: the first point) has s = 0.
    """
    a = np.array([p[:2] for p in pieces], dtype=float).reshape(-1, 2)
    b = np.array([p[2:] for p in pieces], dtype=float).reshape(-1, 2)
    d = b - a
    L = np.hypot(d[:, 0], d[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(L)[:-1]])

    def arc(p: np.ndarray) -> np.ndarray:
        t = np.clip(np.einsum("kij,ij->ki", p[:, None, :] - a[None], d) / (L * L), 0.0, 1.0)
        foot = a[None] + t[..., None] * d[None]
        j = np.argmin(np.sum((p[:, None, :] - foot) ** 2, axis=2), axis=1)
        i = np.arange(len(p))
        return np.asarray(cum[j] + t[i, j] * L[j])

    p = np.asarray(xy, dtype=float).reshape(-1, 2)
    s0 = 0.0 if origin is None else float(arc(np.array([origin], dtype=float))[0])
    return arc(p) - s0 if len(p) else np.zeros(0)


class InterfaceSet:
    """The interface fields of a domain for a DG space of degree p.

    Args:
        domain: The domain (its :class:`~fenics_rockfrac.domain.InterfaceGeometry` says where
            the interfaces lie).
        degree: Polynomial degree p of the DG space (Gauss points: p + 1 per facet).
        cache: Compiled forms of earlier interface sets of the run (None: compile them).
    """

    def __init__(self, domain: Domain, degree: int, cache: FormCache | None = None) -> None:
        self.cache = cache or FormCache()
        geo = domain.interfaces
        assert geo is not None
        msh = domain.msh
        self.msh, self.specs, self.comm = msh, domain.scene.interface, msh.comm
        specs = self.specs
        self.geometry = geo
        self.facets = geo.facets
        self.all_facets = allf = geo.all_facets
        fmap = msh.topology.index_map(1)
        self.qdeg = 2 * degree + 1  # p + 1 Gauss points, exact for the trace products
        sub = dmesh.create_submesh(msh, 1, allf)
        self.gamma, self.emap = sub[0], sub[1]
        qe = basix.ufl.quadrature_element(self.gamma.basix_cell(), value_shape=(),
                                          degree=self.qdeg)
        self.Q = Q = fem.functionspace(self.gamma, qe)
        self.D = fem.Function(Q, name="D")
        self.eta = fem.Function(Q, name="eta")
        self.gap = fem.Function(Q, name="gap")
        self.s_bar = fem.Function(Q, name="s_bar")
        # which interface each point belongs to: submesh cell -> parent facet -> interface
        parent = self.emap.sub_topology_to_topology(
            np.arange(self.gamma.topology.index_map(1).size_local
                      + self.gamma.topology.index_map(1).num_ghosts, dtype=np.int32), False)
        which_facet = np.full(fmap.size_local + fmap.num_ghosts, -1, dtype=np.int64)
        for i, f in enumerate(self.facets):
            which_facet[f] = i
        cell_iface = which_facet[parent]
        dofs = Q.dofmap.list
        self.iface = np.full(Q.dofmap.index_map.size_local + Q.dofmap.index_map.num_ghosts, -1)
        self.iface[dofs.ravel()] = np.repeat(cell_iface, dofs.shape[1])
        self.n_owned = Q.dofmap.index_map.size_local
        par = {key: np.array([getattr(s, key) for s in specs], dtype=float)
               for key in ("D", "eta", "k", "strength", "c0", "tau", "a", "t_contact")}
        self.par = {k: v[self.iface] for k, v in par.items()}
        self.D.x.array[:] = self.par["D"]
        self.eta.x.array[:] = self.par["eta"]
        self.s_bar.x.array[:] = self.par["strength"]
        self.evolving = [s.D < 1.0 for s in specs]
        self.pressure_g = [from_spec(s.time) for s in specs]
        # k and the crack-face pressure are point fields too, so the compiled forms are the
        # same for any number of interfaces and pieces (a crack added in a run reuses them)
        self.k = fem.Function(Q, name="k")
        self.k.x.array[:] = self.par["k"]
        self.pressure = fem.Function(Q, name="pressure")
        self._t = 0.0
        self._init_friction()
        # A closed interface has gap 0 exactly, numerically a round-off ~1e-16 |v| dt. Opening
        # counts from GAP_TOL x the shortest interface facet (round-off is 10^8 below that, any
        # physical opening far above), so noise never decides contact against separation.
        self.gap_tol = GAP_TOL * geo.shortest
        self._gap_tol = fem.Constant(msh, self.gap_tol)
        self._p0 = np.array([float(s.pressure) for s in specs])[self.iface]
        self.set_time(0.0)
        self._weights: np.ndarray | None = None
        self.laws = [law_of(s) for s in specs]
        # interfaces with the same law are advanced together
        groups: dict[tuple[Any, ...], tuple[DamageLaw, list[int]]] = {}
        for i, law in enumerate(self.laws):
            if self.evolving[i]:
                groups.setdefault(law.key(), (law, []))[1].append(i)
        self._groups = [(np.isin(self.iface, idx), law) for law, idx in groups.values()]
        self.dS = ufl.Measure("dS", msh, subdomain_data=domain.dS_data,
                              metadata={"quadrature_degree": self.qdeg})
        self._ufl: dict[str, Any] | None = None  # the UFL forms (:meth:`build`)
        self._ufl_source: Callable[[], None] | None = None
        # the system's recipes of these forms (by :meth:`named_forms`' names) and its roles
        self.recipes: tuple[dict[str, Any], Callable[[], dict[str, Any]]] | None = None

    def _init_friction(self) -> None:
        """Slip, friction laws, the along-fault coordinate, prestress and rupture records."""
        Q, specs = self.Q, self.specs
        self.slip = fem.Function(Q, name="slip")
        self.k_d = fem.Function(Q, name="k_d")  # residual friction: work above it is fracture
        self.t0n = fem.Function(Q, name="prestress_normal")
        self.t0t = fem.Function(Q, name="prestress_shear")
        xy = self.point_coordinates()
        self.s_along = np.zeros(len(self.iface))
        for i, sp in enumerate(specs):
            m = self.iface == i
            self.s_along[m] = along_fault(xy[m], self.geometry.pieces[i], sp.origin)
            self.t0n.x.array[m] = sp.prestress.normal
            self.t0t.x.array[m] = sp.prestress.shear
            for p in sp.patches:  # later patches win where they overlap
                inside = m & (self.s_along >= p.interval[0]) & (self.s_along <= p.interval[1])
                if p.normal is not None:
                    self.t0n.x.array[inside] = p.normal
                if p.shear is not None:
                    self.t0t.x.array[inside] = p.shear
        self.prestressed = bool(self.comm.allreduce(
            bool(np.any(self.t0n.x.array) or np.any(self.t0t.x.array)), op=MPI.LOR))
        self.friction: list[FrictionLaw] = [friction_law(sp.friction, float(sp.k))
                                            for sp in specs]
        self.k_d.x.array[:] = np.array([f.residual() for f in self.friction]
                                       + [0.0])[self.iface]
        groups: dict[FrictionLaw, list[int]] = {}
        for i, law in enumerate(self.friction):
            if law.weakening:
                groups.setdefault(law, []).append(i)
        self._fgroups = [(np.isin(self.iface, idx), law) for law, idx in groups.items()]
        self.weakening = bool(self.comm.allreduce(bool(self._fgroups), op=MPI.LOR))
        npts = len(self.iface)
        self.rupture_time = np.full(npts, np.nan)
        self.peak_rate = np.zeros(npts)
        self.slip_rate = np.zeros(npts)  # over the last step
        self.update_friction()
        self._init_stations()

    def _init_stations(self) -> None:
        """The rupture interface and, per on-fault station, its nearest point on this rank.

        A station is kept by the rank owning the nearest point (on a tie in distance, the
        point of smaller s), so serial and parallel runs record the same point.
        """
        self.rupture_index = next((i for i, sp in enumerate(self.specs) if sp.rupture), None)
        self.stations: list[tuple[float, int | None]] = []  # (s, local point or None)
        self.station_times: list[float] = []
        self.station_rows: list[np.ndarray] = []
        if self.rupture_index is None:
            return
        n = self.n_owned
        mine = np.flatnonzero(self.iface[:n] == self.rupture_index)
        s_mine = self.s_along[mine]
        for st in self.specs[self.rupture_index].stations:
            # the nearest point, ties (a station midway between two points) to the smaller s:
            # the same point whatever the partition and the local numbering
            d = np.round(np.abs(s_mine - st), 6)
            j = int(np.lexsort((s_mine, d))[0]) if len(d) else -1
            best = (float(d[j]), float(s_mine[j])) if len(d) else (math.inf, math.inf)
            owner = min(range(self.comm.size), key=self.comm.allgather(best).__getitem__)
            self.stations.append((float(st), int(mine[j]) if owner == self.comm.rank else None))

    def update_friction(self, t: float | None = None, points: np.ndarray | None = None) -> None:
        """K of every weakening law's points (those in ``points``) from slip, s and time."""
        t = self._t if t is None else t
        for g, law in self._fgroups:
            m = g if points is None else g & points
            self.k.x.array[m] = law.k(self.slip.x.array[m], self.s_along[m], t)

    # --- forms ------------------------------------------------------------------------------
    @property
    def dS_all(self) -> Any:
        """The measure of all interface facets."""
        return self.dS(IFACE_TAG)

    def terms(self, v: Any, sigma: Any, w: Any, tau: Any, mat: F.MaterialFields,
              n: Any) -> dict[str, Any]:
        """The interface term of the right-hand side (every interface, point fields)."""
        S = -self.pressure("+") * n("+")
        return {"interface:targets": F.interface_flux_term(
            v, sigma, w, tau, mat, n, self.dS_all, self.D("+"), self.eta("+"), self.opening(),
            self.k("+"), S, T0=self.prestress_traction(n("+")))}

    def prestress_traction(self, nn: Any) -> Any:
        """The prestress T0 (UFL vector with n('+') = ``nn``), None on a fault without it."""
        if not self.prestressed:
            return None
        e = ufl.as_vector([nn[1], -nn[0]])
        return self.t0n("+") * nn + self.t0t("+") * e

    def opening(self) -> Any:
        """The gap the contact test sees: gap minus the round-off tolerance (UFL)."""
        return self.gap("+") - self._gap_tol

    def build(self, v: Any, sigma: Any, mat: F.MaterialFields, n: Any) -> None:
        """The UFL point-value and energy forms of every interface facet (:meth:`compile`)."""
        q = ufl.TestFunction(self.Q)
        nn = n("+")
        P, M = F.interior_sides(v, sigma, mat, nn)
        T0 = self.prestress_traction(nn)
        if T0 is not None:  # the total traction of the fault: prestress + perturbation
            P, M = (Side(X.s + T0, X.v, X.Z1, X.Z2) for X in (P, M))
        s_p, s_m = P.s, M.s
        sB_n, tau_B = bonded_parts(bonded(P, M, nn).s, nn)
        k = self.k("+")
        S = -self.pressure("+") * nn
        modes = interface_modes(sB_n, tau_B, self.opening(), self.D("+"), self.eta("+"), k)
        T = target_values(P, M, nn, self.D("+"), modes.eta, modes.gamma, k, S)
        SL = slip(P, M, k, nn)
        SE = separation(P, M, S, nn)
        a_SL, a_S = modes.a_SL, modes.a_S
        fric_density = -a_SL * ufl.dot(SL.s, SL.v_plus - SL.v_minus)
        # all energy lost on the interface facet: interface work minus its power change (the
        # bulk sees the target traction less the prestress)
        s_bulk = T.s if T0 is None else T.s - T0
        lost = (-ufl.dot(s_bulk, T.v_plus - T.v_minus)
                + ufl.dot(T.s - s_p, T.v_plus - v("+"))
                - ufl.dot(T.s - s_m, T.v_minus - v("-")))
        jump = SL.v_plus - SL.v_minus  # tangential only: the normal velocity is continuous
        e = ufl.as_vector([nn[1], -nn[0]])
        # point values (times q('+')): the gap rate as the right-hand side sees it; target
        # tractions on the side whose outward normal is the piece's fixed normal e_n = n('+')
        # (integration_data), with e = (e_n,y, -e_n,x) along the piece: signed normal and
        # shear tractions
        self._point_integrands = {
            "w": q("+"), "sn": sB_n * q("+"), "tb": tau_B * q("+"),
            "gap_rate": ufl.dot(T.v_minus - T.v_plus, nn) * q("+"),
            "tsn": ufl.dot(T.s, nn) * q("+"), "tst": ufl.dot(T.s, e) * q("+"),
            "slip_rate": a_SL * ufl.sqrt(ufl.dot(jump, jump)) * q("+")}
        fracture = None
        if self.weakening:  # the friction work above the residual k_d is fracture energy
            kd = self.k_d("+")
            ratio = ufl.conditional(ufl.gt(k, 0.0), (k - kd) / ufl.max_value(k, 1e-300), 0.0)
            fracture = ratio * fric_density
        self._rate_integrands = {
            "friction": fric_density,
            "crack_work": a_S * ufl.dot(SE.s, SE.v_plus - SE.v_minus),
            "interface_dissipated": lost, "fracture": fracture,
            # the prestress's work on the bulk: -T0 . (v*+ - v*-)
            "prestress_work": None if T0 is None else -ufl.dot(T0, T.v_plus - T.v_minus)}
        dS = self.dS_all
        self._ufl = {k: f * dS for k, f in {**self._point_integrands,
                                            **self._rate_integrands}.items() if f is not None}

    def compile(self) -> None:
        """The forms of every interface facet (from the run's cache of compiled kernels)."""
        em = [self.emap]
        key = (self.qdeg, self.prestressed, self.weakening)
        u = self._ufl
        assert u is not None, "build() first"

        def compiled(k: str) -> fem.Form:
            return self.cache.form(("interface", k, key), u[k], em)

        point = {k: compiled(k) for k in self._point_integrands}
        rates = {k: compiled(k) if k in u else None for k in self._rate_integrands}
        self._set(point, rates)

    def _set(self, point: dict[str, fem.Form], rates: dict[str, fem.Form | None]) -> None:
        self._vec = la.vector(self.Q.dofmap.index_map, 1)
        self.forms = InterfaceForms(point, rates, None,
                                    self._point_values(point["w"], divide=False))
        self._weights = self.forms.weights

    def named_forms(self) -> dict[str, tuple[fem.Form | None, Any, bool]]:
        """Every compiled form with its UFL form (all take the entity maps), by name."""
        out: dict[str, tuple[fem.Form | None, Any, bool]] = {}
        assert self._ufl is not None
        for group, forms in (("point", self.forms.point), ("rate", self.forms.rates)):
            for k, f in forms.items():
                out[f"itf.{group}.{k}"] = (f, self._ufl.get(k), True)
        return out

    def set_forms(self, built: dict[str, fem.Form | None],
                  ufl_source: Callable[[], None]) -> None:
        """The forms a system replayed (:meth:`named_forms`' names); UFL from ``ufl_source``.

        ``ufl_source`` builds the UFL forms (calling :meth:`build`) when they are needed
        (:meth:`part`).
        """
        point = {k[len("itf.point."):]: f for k, f in built.items() if k.startswith("itf.point.")}
        rates = {k[len("itf.rate."):]: f for k, f in built.items() if k.startswith("itf.rate.")}
        assert all(f is not None for f in point.values())
        self._ufl_source = ufl_source
        self._set(point, rates)  # type: ignore[arg-type]

    def part(self, rows: np.ndarray) -> InterfaceForms:
        """The forms of the interface facets ``rows`` (integration entities, (n, 4)).

        For local time stepping: the facets of one cluster. The compiled forms of every
        interface facet on other integration entities (no new compilation). Its ``points``
        are the points of those facets (on every rank that holds them); its point values
        and weights are zero elsewhere.
        """
        sd = {fem.IntegralType.interior_facet: [(IFACE_TAG, np.asarray(rows).ravel())]}
        em = [self.emap]
        got = self._part_from_recipes(sd, em)
        if got is not None:
            point, rates = got
        else:
            if self._ufl is None:
                assert self._ufl_source is not None
                self._ufl_source()
            u = self._ufl
            assert u is not None
            point = {k: on_entities(f, u[k], sd, em) for k, f in self.forms.point.items()}
            rates = {k: None if f is None else on_entities(f, u[k], sd, em)
                     for k, f in self.forms.rates.items()}
        weights = self._point_values(point["w"], divide=False)
        return InterfaceForms(point, rates, weights > 0, weights)

    def _part_from_recipes(self, sd: dict[Any, Any], em: list[Any]) -> tuple[
            dict[str, fem.Form], dict[str, fem.Form | None]] | None:
        """The forms of :meth:`part` from the system's recipes (None: none apply)."""
        if self.recipes is None:
            return None
        recipes, roles_of = self.recipes
        roles = roles_of()
        out: list[dict[str, Any]] = [{}, {}]
        groups: tuple[tuple[str, dict[str, Any]], ...] = (("point", self.forms.point),
                                                          ("rate", self.forms.rates))
        for j, (group, forms) in enumerate(groups):
            for k, f in forms.items():
                rec = recipes.get(f"itf.{group}.{k}")
                if f is None:
                    out[j][k] = None
                    continue
                g = None if rec is None else replay(rec, roles, em, sd)
                if g is None:
                    return None
                out[j][k] = g
        return out[0], out[1]

    @property
    def forms_entity_maps(self) -> list[Any]:
        """Entity maps to pass to fem.form for forms that involve facet fields."""
        return [self.emap]

    # --- evaluation --------------------------------------------------------------------------
    def _point_values(self, form: fem.Form, divide: bool = True) -> np.ndarray:
        b = self._vec
        b.array[:] = 0.0
        assemble_into(b.array, form)
        b.scatter_reverse(la.InsertMode.add)
        b.scatter_forward()
        if not divide:
            return b.array.copy()
        assert self._weights is not None
        return b.array / np.where(self._weights > 0, self._weights, 1.0)

    def set_time(self, t: float) -> None:
        """Update the crack-face pressures and time-dependent friction."""
        self._t = t
        if any(law.time_dependent for _, law in self._fgroups):
            self.update_friction(t)
        if not self._p0.any():  # none: the point field stays zero (this runs every stage)
            return
        g = np.array([gi(t) for gi in self.pressure_g])
        self.pressure.x.array[:] = self._p0 * g[self.iface]

    def aux_rate(self, forms: InterfaceForms | None = None) -> np.ndarray:
        """Gap rates, then slip rates, at the points (of ``forms``) for the current state."""
        f = (forms or self.forms).point
        return np.concatenate([self._point_values(f["gap_rate"]),
                               self._point_values(f["slip_rate"])])

    def rates(self, forms: InterfaceForms | None = None) -> dict[str, float]:
        """Rates: friction (and its fracture part), crack and prestress work, all dissipation.

        Over every interface facet, or over those of ``forms`` (an LTS cluster's).
        """
        r = (forms or self.forms).rates
        keys = ("friction", "crack_work", "interface_dissipated", "fracture", "prestress_work")
        vals = np.array([0.0 if (f := r[k]) is None else fem.assemble_scalar(f) for k in keys])
        if self.comm.size > 1:
            self.comm.Allreduce(MPI.IN_PLACE, vals, op=MPI.SUM)
        return {k: float(v) for k, v in zip(keys, vals, strict=True)}

    def bonded_tractions(self, forms: InterfaceForms | None = None) -> tuple[np.ndarray,
                                                                              np.ndarray]:
        """Bonded normal traction and tangential magnitude at the points (current state)."""
        f = (forms or self.forms).point
        return self._point_values(f["sn"]), np.abs(self._point_values(f["tb"]))

    def effective_stress(self, i: int, s1: np.ndarray, tb: np.ndarray) -> np.ndarray:
        """s_eff of interface i's model for bonded tractions (s1, tau_B)."""
        law = self.laws[i]
        return np.asarray(law.f(s1, tb, **law.params))

    def after_step(self, dt: float, increment: np.ndarray) -> None:
        """Advance gap, slip, eta, D and k over a completed step (the state is the step's end).

        ``increment``: the integral of :meth:`aux_rate` over the step (gaps, then slips).
        The stations record the step (before D and eta move, as the step's tractions saw them).
        """
        self._advance_slip(dt, increment, None)
        if self.stations:
            self._record_stations()
        self._advance_damage(dt, None)

    def advance_part(self, dt: float, increment: np.ndarray, forms: InterfaceForms) -> None:
        """:meth:`after_step` on the points of ``forms`` only (an LTS cluster's step dt).

        ``increment`` is the integral of ``aux_rate(forms)`` over that step (zero at other
        points); the time (:meth:`set_time`) is the step's end. The stations are recorded
        separately (:meth:`record_stations`, once per coarse step).
        """
        self._advance_slip(dt, increment, forms.points)
        self._advance_damage(dt, forms)

    def record_stations(self) -> None:
        """One row of the on-fault stations at the current time (if there are stations)."""
        if self.stations:
            self._record_stations()

    def _advance_slip(self, dt: float, increment: np.ndarray, m: np.ndarray | None) -> None:
        n = len(self.iface)
        sel = slice(None) if m is None else m
        self.gap.x.array[sel] += increment[:n][sel]
        dslip = np.maximum(increment[n:][sel], 0.0)  # a path length: it never decreases
        self.slip.x.array[sel] += dslip
        self._record_rupture(dslip / dt if dt > 0 else np.zeros_like(dslip), dt, m)
        self.update_friction(points=m)

    def _advance_damage(self, dt: float, forms: InterfaceForms | None) -> None:
        s1, tb = self.bonded_tractions(forms)
        m = slice(None) if forms is None or forms.points is None else forms.points
        D, eta = advance_points(self.D.x.array[m], self.eta.x.array[m], s1[m], tb[m],
                                self.gap.x.array[m], dt, gap_tol=self.gap_tol,
                                t_contact=self.par["t_contact"][m], s_bar=self.s_bar.x.array[m],
                                c0=self.par["c0"][m], laws=[(g[m], law) for g, law in
                                                            self._groups])
        self.D.x.array[m] = D
        self.eta.x.array[m] = eta

    def _record_rupture(self, rate: np.ndarray, dt: float, m: np.ndarray | None) -> None:
        """Rupture time (first crossing of RUPTURE_RATE, interpolated in the step), peak rate.

        ``rate``: the step's slip rate at the points ``m`` (None: every point).
        """
        t = self._t
        sel = slice(None) if m is None else m
        rt, r0 = self.rupture_time[sel], self.slip_rate[sel]
        new = np.isnan(rt) & (rate > RUPTURE_RATE)
        if np.any(new):
            frac = np.clip((RUPTURE_RATE - r0[new]) / np.maximum(rate[new] - r0[new], 1e-300),
                           0.0, 1.0)
            rt[new] = t - dt + frac * dt
            self.rupture_time[sel] = rt
        self.peak_rate[sel] = np.maximum(self.peak_rate[sel], rate)
        self.slip_rate[sel] = rate

    def _record_stations(self) -> None:
        """One row of the on-fault stations: slip, slip rate, shear and normal traction."""
        tst = self._point_values(self.forms.point["tst"])
        tsn = self._point_values(self.forms.point["tsn"])
        row = np.full((len(self.stations), 4), np.nan)
        for i, (_, j) in enumerate(self.stations):
            if j is not None:
                row[i] = (self.slip.x.array[j], self.slip_rate[j], tst[j], tsn[j])
        self.station_times.append(self._t)
        self.station_rows.append(row)

    def damage_means(self) -> tuple[float, float, float]:
        """(length, mean D, mean target D_t) over every interface point (reduced).

        NaN where the set's forms were never built (aSDG keeps only the point fields here).
        """
        if self._weights is None:
            return math.nan, math.nan, math.nan
        n = self.n_owned
        s1, tb = self.bonded_tractions()
        Dt = damage_targets(s1, tb, s_bar=self.s_bar.x.array, c0=self.par["c0"],
                            laws=self._groups)
        w = self._weights[:n]
        L, sD, sDt = self.comm.allreduce(np.array([w.sum(), w @ self.D.x.array[:n],
                                                   w @ Dt[:n]]), op=MPI.SUM)
        return float(L), float(sD / L) if L else 0.0, float(sDt / L) if L else 0.0

    def sample(self) -> np.ndarray:
        """The quantities of interfaces.csv at the current state, a row per interface.

        Columns :data:`~fenics_rockfrac.diagnostics.INTERFACE_QUANTITIES`: the length, the
        length-weighted means of D and of the gap (with its min and max) over the interface's
        points, and the means of the bonded normal traction and of the target tractions s_n,
        s_t. Collective (reduced over ranks); the forms must be built.
        """
        assert self._weights is not None
        n = self.n_owned
        ni = len(self.specs)
        f = self.forms.point
        s1 = self._point_values(f["sn"])[:n]
        tsn = self._point_values(f["tsn"], divide=False)[:n]  # weight x value
        tst = self._point_values(f["tst"], divide=False)[:n]
        idx, w, g = self.iface[:n], self._weights[:n], self.gap.x.array[:n]
        sums = np.stack([np.bincount(idx, weights=v, minlength=ni)
                         for v in (w, w * self.D.x.array[:n], w * g, w * s1, tsn, tst)])
        gmin = np.full(ni, math.inf)
        gmax = np.full(ni, -math.inf)
        np.minimum.at(gmin, idx, g)
        np.maximum.at(gmax, idx, g)
        for arr, op in ((sums, MPI.SUM), (gmin, MPI.MIN), (gmax, MPI.MAX)):  # elementwise
            self.comm.Allreduce(MPI.IN_PLACE, arr, op=op)
        L = sums[0]
        with np.errstate(invalid="ignore", divide="ignore"):  # an interface without points
            mean = sums[1:] / L
        return np.column_stack([L, mean[0], gmin, mean[1], gmax, mean[2], mean[3], mean[4]])

    def point_coordinates(self) -> np.ndarray:
        """Coordinates (n_local_dofs, 2) of the quadrature points of the facet fields."""
        pts, _ = quadrature(basix.CellType.interval, self.qdeg)
        s = pts[:, 0]
        g = self.gamma.geometry.dofmaps[0]
        x = self.gamma.geometry.x[:, :2]
        dofs = self.Q.dofmap.list
        im = self.Q.dofmap.index_map
        out = np.zeros((im.size_local + im.num_ghosts, 2))
        x0, x1 = x[g[:, 0]], x[g[:, 1]]
        out[dofs] = x0[:, None, :] + s[None, :, None] * (x1 - x0)[:, None, :]
        return out

    def point_state(self) -> dict[str, np.ndarray]:
        """Mode state at every local point for the current traces (pb.q).

        D, eta (effective: 0 where separating), gamma (1 = stick), the weights a_B, a_SL, a_S,
        the quadrature weights w and the interface index.
        """
        assert self._weights is not None
        s1, tb = self.bonded_tractions()
        m = interface_modes(s1, tb, self.gap.x.array - self.gap_tol, self.D.x.array,
                            self.eta.x.array, self.k.x.array)
        return {"D": self.D.x.array.copy(), "eta": m.eta, "gamma": m.gamma, "a_B": m.a_B,
                "a_SL": m.a_SL, "a_S": m.a_S, "w": self._weights.copy(), "iface": self.iface}

    def stats(self) -> list[dict[str, Any]]:
        """Per interface: length, mean D, length fractions sliding, separated, with D = 1."""
        ps = self.point_state()
        a_SL, a_S = ps["a_SL"], ps["a_S"]
        assert self._weights is not None
        n = self.n_owned
        out = []
        one = 1.0 - 1e-9
        for i, spec in enumerate(self.specs):
            m = self.iface[:n] == i
            w = self._weights[:n][m]
            sums = np.array([w.sum(), (w * self.D.x.array[:n][m]).sum(),
                             (w * (a_SL[:n][m] >= one)).sum(), (w * (a_S[:n][m] >= one)).sum(),
                             (w * (self.D.x.array[:n][m] >= one)).sum(),
                             (w * self.gap.x.array[:n][m]).sum()])
            L, sD, sSL, sS, sD1, sg = self.comm.allreduce(sums, op=MPI.SUM)
            out.append({"name": spec.name or f"interface[{i}]", "length": float(L),
                        "mean_D": float(sD / L), "fraction_sliding": float(sSL / L),
                        "fraction_separated": float(sS / L),
                        "fraction_D1": float(sD1 / L), "mean_gap": float(sg / L)})
        return out
