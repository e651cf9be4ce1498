"""Boundary kinds: one object per kind, one table, used by every method and the validator.

A boundary facet is a Riemann problem between the trace (s = sigma n, v; n outward) and the
kind's data. A :class:`BoundaryKind` holds everything a kind is:

* what it reads from the scene: the ``[[boundary]]`` keys (``fields``), its own parameters
  (``params``, given as ``params = {name = value}`` and checked against the declaration),
  whether it needs the plane-wave initial state (``plane_wave``);
* its data, written once over plain arithmetic so that the same function builds the UFL data
  of DG and the NumPy values at the Gauss points of aSDG's facets: a load (``load``: traction S
  or velocity V from the time functions' values), a constant exterior state (``exterior``:
  the far stress outside an absorbing side) or the scene's plane wave;
* its flux (``riemann``), a function of :mod:`fenics_rockfrac.interface.riemann` of the trace,
  the data and the parameters. Every flux is affine in (trace, data), so the spacetime solver
  splits it into the trace part (the flux at zero data: :attr:`BoundaryKind.self_kind`'s
  flux, a self form of :mod:`fenics_rockfrac.forms.spacetime`) and the data part (the form
  :attr:`BoundaryKind.data_form` applied to the data);
* where its power t* . v* is booked (``energy``: ``"none"``, ``"work"``, ``"radiated"`` or
  ``"dissipated"``; :meth:`BoundaryKind.powers`: a static exterior traction's share is work);
* how CG-Newmark imposes it (``cg``: a natural load, a dashpot, a Dirichlet condition on the
  displacement or on its normal component; None: CG-Newmark cannot);
* which methods run it (``methods``; None: all).

:func:`register_boundary_kind` is the one door, used by the built-in kinds below and by user
code alike. DG (RK and slab, :mod:`fenics_rockfrac.dgsystem`), aSDG, CG-Newmark, the scene
validator and the capabilities read the table; none of them compares kind names.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ..interface import riemann
from ..interface.riemann import FacetFlux
from ..ops import ops_for

__all__ = ["BOUNDARY_KINDS", "ENERGIES", "BoundaryKind", "KindParam", "boundary_flux",
           "boundary_kind", "pressure_load", "register_boundary_kind", "scene_kind_names",
           "traction_load", "velocity_load"]

ENERGIES = ("none", "work", "radiated", "dissipated")
CG_WAYS = ("natural", "dashpot", "dirichlet", "normal-dirichlet")
# the spacetime data form of each data kind (forms.spacetime.spacetime_forms)
DATA_FORMS = {"traction": "vertical:traction-data", "velocity": "vertical:velocity-data",
              "exterior": "vertical:data"}
FIELDS = frozenset({"value", "pressure", "time", "pressure_time", "far_stress"})
# a kind's parameters reach the compiled spacetime forms through the material constant's
# neighbour entries (3..7), unused on a boundary facet
MAX_PARAMS = 5


@dataclass(frozen=True)
class KindParam:
    """One parameter of a boundary kind, given in the ``[[boundary]]`` entry's ``params``.

    Attributes:
        name: Its key in ``params``.
        unit: Its SI unit (shown in errors and the docs).
        ge, gt, le, lt: Bounds (None: none).
        default: Its value when absent (None: it must be given).
        doc: What it means.
    """

    name: str
    unit: str
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    default: float | None = None
    doc: str = ""

    def allowed(self) -> str:
        """The allowed range as an error shows it, e.g. ``>= 0 (Pa s/m)``."""
        parts = [f"{op} {b:g}" for op, b in ((">=", self.ge), (">", self.gt), ("<=", self.le),
                                             ("<", self.lt)) if b is not None]
        return f"{' and '.join(parts) or 'any number'} ({self.unit})"

    def ok(self, x: float) -> bool:
        """Whether x lies within the bounds."""
        return not ((self.ge is not None and not x >= self.ge)
                    or (self.gt is not None and not x > self.gt)
                    or (self.le is not None and not x <= self.le)
                    or (self.lt is not None and not x < self.lt))


# load(spec, g, gp, n, vec) -> traction S or velocity V; g, gp: the time functions' values
# (gp None: no pressure time function), vec(tuple) -> a constant vector in the namespace of n
Load = Callable[[Any, Any, Any, Any, Callable[[Sequence[float]], Any]], Any]


@dataclass(frozen=True)
class BoundaryKind:
    """One boundary kind: its scene keys, data, flux, energy booking and CG imposition.

    Attributes:
        name: The scene's ``kind``.
        riemann: ``riemann(s, v, Z1, Z2, n, data, params) -> FacetFlux``: the one-sided Riemann
            solution; ``data`` is None (zero data), a traction S, a velocity V or an exterior
            state (s_ext, v_ext) as ``data`` says; ``params`` the kind's parameter values in
            declaration order. It must be affine in (trace, data) and the same arithmetic
            must serve UFL and NumPy (:mod:`fenics_rockfrac.ops`).
        data: None, ``"traction"``, ``"velocity"`` or ``"exterior"``.
        energy: Where the flux's power goes: one of :data:`ENERGIES`.
        cg: How CG-Newmark imposes it (one of ``CG_WAYS``; None: it cannot).
        trace_part: The kind whose flux equals this one's at zero data (None: itself; then
            its flux must not depend on the data).
        fields: The ``[[boundary]]`` keys it reads (besides side, interval, kind, params).
        plane_wave: Its exterior state is the scene's plane wave (needs that initial state).
        params: Its parameters (at most :data:`MAX_PARAMS`).
        load: ``load(spec, g, gp, n, vec)``: the traction or velocity data from the time
            functions' values (data "traction" or "velocity").
        exterior: ``exterior(spec) -> (vx, vy, sxx, syy, sxy)`` or None: a static exterior
            state (data "exterior" without ``plane_wave``); its traction's power is work.
        scene: A kind a scene may name (False: internal, e.g. a trace part).
        methods: The methods that run it (None: every method; CG-Newmark also needs ``cg``).
    """

    name: str
    riemann: Callable[..., FacetFlux]
    data: str | None = None
    energy: str = "none"
    cg: str | None = None
    trace_part: str | None = None
    fields: frozenset[str] = frozenset()
    plane_wave: bool = False
    params: tuple[KindParam, ...] = ()
    load: Load | None = None
    exterior: Callable[[Any], tuple[float, ...] | None] | None = None
    scene: bool = True
    methods: frozenset[str] | None = None

    @property
    def self_kind(self) -> str:
        """The kind whose flux is this one's at zero data (its spacetime self form)."""
        return self.trace_part or self.name

    @property
    def data_form(self) -> str | None:
        """The spacetime form of the data part of the flux (None: no data)."""
        return DATA_FORMS[self.data] if self.data is not None else None

    @property
    def time_functions(self) -> bool:
        """Whether the part has load time functions (``time``, a traction's pressure's)."""
        return "time" in self.fields

    def flux(self, s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None,
             params: Sequence[Any] = ()) -> FacetFlux:
        """The flux for trace (s, v), the data (None: zero) and the parameter values."""
        return self.riemann(s, v, Z1, Z2, n, data, tuple(params))

    def param_values(self, spec: Any) -> tuple[float, ...]:
        """The parameter values of a (validated) ``[[boundary]]`` entry, declaration order."""
        given = dict(getattr(spec, "params", None) or {})
        out = []
        for p in self.params:
            val = given.get(p.name, p.default)
            assert val is not None, f"boundary kind {self.name!r}: {p.name} not validated"
            out.append(float(val))
        return tuple(out)

    def runs_under(self, method: str) -> bool:
        """Whether the method can impose this kind."""
        if self.methods is not None:
            return method in self.methods
        return method != "cg-newmark" or self.cg is not None

    def powers(self, F: FacetFlux, static: Any = None) -> dict[str, Any]:
        """The flux's power into the body t* . v*, by booking (``{energy: power}``).

        ``static``: the traction of a static exterior state (the far stress), whose power is
        work (a load held in place); the rest is booked as ``energy``. UFL or NumPy alike.
        """
        if self.energy == "none":
            return {}
        dot = ops_for(F.s, F.v_plus).dot
        if static is None:
            return {self.energy: dot(F.s, F.v_plus)}
        return {"work": dot(static, F.v_plus), self.energy: dot(F.s - static, F.v_plus)}


BOUNDARY_KINDS: dict[str, BoundaryKind] = {}


def register_boundary_kind(kind: BoundaryKind, replace: bool = False) -> BoundaryKind:
    """Add a boundary kind to the table (the door the built-in kinds use too).

    Raises:
        ValueError: if the name is taken (without ``replace``) or the declaration is
            inconsistent (unknown energy, CG way, data, field; too many parameters; a trace
            part that is not registered).
    """
    if kind.name in BOUNDARY_KINDS and not replace:
        raise ValueError(f"boundary kind {kind.name!r} is already registered")
    if kind.energy not in ENERGIES:
        raise ValueError(f"boundary kind {kind.name!r}: energy {kind.energy!r}; use one of "
                         + ", ".join(ENERGIES))
    if kind.cg is not None and kind.cg not in CG_WAYS:
        raise ValueError(f"boundary kind {kind.name!r}: cg {kind.cg!r}; use one of "
                         + ", ".join(CG_WAYS) + " or None")
    if kind.data is not None and kind.data not in DATA_FORMS:
        raise ValueError(f"boundary kind {kind.name!r}: data {kind.data!r}; use None or one "
                         "of " + ", ".join(DATA_FORMS))
    if not kind.fields <= FIELDS:
        raise ValueError(f"boundary kind {kind.name!r}: unknown fields "
                         + ", ".join(sorted(kind.fields - FIELDS)))
    if len(kind.params) > MAX_PARAMS:
        raise ValueError(f"boundary kind {kind.name!r}: at most {MAX_PARAMS} parameters")
    if kind.trace_part not in (None, kind.name, *BOUNDARY_KINDS):
        raise ValueError(f"boundary kind {kind.name!r}: trace part {kind.trace_part!r} is "
                         "not registered")
    if kind.data is not None and kind.trace_part is None:
        raise ValueError(f"boundary kind {kind.name!r}: a kind with data needs its trace part")
    BOUNDARY_KINDS[kind.name] = kind
    return kind


def boundary_kind(name: str) -> BoundaryKind:
    """The registered kind of a name.

    Raises:
        KeyError: naming the registered kinds.
    """
    try:
        return BOUNDARY_KINDS[name]
    except KeyError:
        raise KeyError(f"boundary kind {name!r} is not registered; registered: "
                       + ", ".join(BOUNDARY_KINDS)) from None


def scene_kind_names() -> tuple[str, ...]:
    """The kinds a scene may name, in registration order."""
    return tuple(k.name for k in BOUNDARY_KINDS.values() if k.scene)


def boundary_flux(kind: str, s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None,
                  params: Sequence[Any] = ()) -> FacetFlux:
    """The flux of boundary ``kind`` for trace (s, v) and the kind's data (None: zero)."""
    return BOUNDARY_KINDS[kind].flux(s, v, Z1, Z2, n, data, params)


# --- the data of the built-in kinds, written once for UFL and NumPy -------------------------


def traction_load(spec: Any, g: Any, gp: Any, n: Any, vec: Callable[[Sequence[float]], Any]
                  ) -> Any:
    """S = g(t) value - gp(t) p n (gp None: no pressure)."""
    S = g * vec(spec.value)
    if gp is not None:
        S = S - gp * float(spec.pressure) * n
    return S


def pressure_load(spec: Any, g: Any, gp: Any, n: Any, vec: Callable[[Sequence[float]], Any]
                  ) -> Any:
    """S = -g(t) p n."""
    return -g * float(spec.pressure) * n


def velocity_load(spec: Any, g: Any, gp: Any, n: Any, vec: Callable[[Sequence[float]], Any]
                  ) -> Any:
    """V = g(t) value."""
    return g * vec(spec.value)


def _far_state(spec: Any) -> tuple[float, ...] | None:
    """The in-situ state (v = 0, sigma_far) outside an absorbing side (None: at rest)."""
    return (0.0, 0.0, *map(float, spec.far_stress)) if any(spec.far_stress) else None


# --- the fluxes of the built-in kinds --------------------------------------------------------


def _free(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None,
          params: Any = ()) -> FacetFlux:
    return riemann.traction(s, v, Z1, Z2, 0.0 * s, n)


def _traction(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None,
              params: Any = ()) -> FacetFlux:
    return riemann.traction(s, v, Z1, Z2, 0.0 * s if data is None else data, n)


def _velocity(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None,
              params: Any = ()) -> FacetFlux:
    return riemann.velocity(s, v, Z1, Z2, 0.0 * v if data is None else data, n)


def _exterior(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None,
              params: Any = ()) -> FacetFlux:
    if data is None:
        return riemann.absorbing(s, v, Z1, Z2, n)
    return riemann.exterior_state(s, v, Z1, Z2, data[0], data[1], n)


def _symmetry(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None,
              params: Any = ()) -> FacetFlux:
    return riemann.symmetry(s, v, Z1, Z2, n)


_LOAD = frozenset({"value", "time"})
# internal: a prescribed zero velocity, the trace part of "velocity"
register_boundary_kind(BoundaryKind("clamped", _velocity, cg="dirichlet", scene=False))
register_boundary_kind(BoundaryKind("free", _free, cg="natural"))
register_boundary_kind(BoundaryKind(
    "traction", _traction, data="traction", energy="work", cg="natural", trace_part="free",
    fields=_LOAD | {"pressure", "pressure_time"}, load=traction_load))
register_boundary_kind(BoundaryKind(
    "pressure", _traction, data="traction", energy="work", cg="natural", trace_part="free",
    fields=frozenset({"pressure", "time"}), load=pressure_load))
register_boundary_kind(BoundaryKind(
    "velocity", _velocity, data="velocity", energy="work", cg="dirichlet",
    trace_part="clamped", fields=_LOAD, load=velocity_load))
register_boundary_kind(BoundaryKind(
    "absorbing", _exterior, data="exterior", energy="radiated", cg="dashpot",
    trace_part="absorbing", fields=frozenset({"far_stress"}), exterior=_far_state))
register_boundary_kind(BoundaryKind("symmetry", _symmetry, cg="normal-dirichlet"))
register_boundary_kind(BoundaryKind(
    "exact", _exterior, data="exterior", energy="radiated", cg="dirichlet",
    trace_part="absorbing", plane_wave=True))
