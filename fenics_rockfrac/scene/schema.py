"""The scene format as frozen dataclasses: one declaration per key (type, default, allowed).

Every key of a scene is one field below, with its default and what is allowed in the field's
metadata (``kind``: how a TOML value is read; ``choices`` or bounds; ``allowed``: the text an
error shows; ``doc``: the key's meaning and unit). :mod:`~fenics_rockfrac.scene.validate`
reads TOML tables into these classes with one-line errors, and
:mod:`~fenics_rockfrac.scene.jsonschema` writes the JSON Schema of the same fields, so the
format, its checks and its schema cannot drift apart.

Sections that TOML writes as arrays of tables (``[[boundary]]``) are tuples of dataclasses;
fixed-length number lists (``origin = [x0, y0]``) are tuples of floats.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, overload

__all__ = [
    "REQUIRED", "Adapt", "Boundary", "Friction", "Geometry", "Initial", "InitialRegion",
    "Interface", "MaterialRegion", "MaterialSpec", "NewmarkOptions", "Nucleation", "Numerics",
    "NumericsBase", "Output", "Patch", "Prestress", "PressureTime", "RKOptions",
    "RegisteredMethods", "SlabOptions",
    "Probe", "SceneInfo", "Scene", "Source", "TimeFunction",
]

REQUIRED: Any = object()  # a key without default: it must be given

Vec2 = tuple[float, float]


def _meta(kind: str, default: Any, **meta: Any) -> Any:
    meta["kind"] = kind
    if default is REQUIRED:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


def num(default: Any = REQUIRED, *, gt: float | None = None, ge: float | None = None,
        lt: float | None = None, le: float | None = None, allowed: str = "",
        doc: str = "") -> Any:
    """A finite number (an integer is read as a float) with optional bounds."""
    return _meta("num", default, gt=gt, ge=ge, lt=lt, le=le, allowed=allowed, doc=doc)


def integer(default: Any = REQUIRED, *, ge: int | None = None, le: int | None = None,
            allowed: str = "", doc: str = "") -> Any:
    """An integer with optional bounds."""
    return _meta("int", default, ge=ge, le=le, allowed=allowed, doc=doc)


def choice(default: Any, *options: str, doc: str = "") -> Any:
    """One of a fixed set of strings."""
    return _meta("choice", default, choices=options, doc=doc)


def text(default: Any = REQUIRED, *, doc: str = "", identifier: bool = False) -> Any:
    """A string (``identifier``: letters, digits, '_', '-', '.', starting with a letter)."""
    return _meta("str", default, identifier=identifier, doc=doc)


def flag(default: bool, doc: str = "") -> Any:
    """True / false."""
    return _meta("bool", default, doc=doc)


def vec(default: Any, n: int, shape: str, doc: str = "") -> Any:
    """A list of exactly n finite numbers, read as a tuple; ``shape`` names the entries."""
    return _meta("vec", default, n=n, allowed=shape, doc=doc)


def numbers(default: Any = (), doc: str = "") -> Any:
    """A list of finite numbers of any length (or absent: None where the default is None)."""
    return _meta("numbers", default, doc=doc)


def points(default: Any = None, doc: str = "") -> Any:
    """A list of [x, y] points."""
    return _meta("points", default, allowed="[[x, y], ...]", doc=doc)


def table(cls: type) -> Any:
    """A sub-table with every default filled in."""
    return field(default_factory=cls, metadata={"kind": "table", "cls": cls})


def tables(cls: type, doc: str = "") -> Any:
    """An array of tables (``[[name]]``)."""
    return field(default=(), metadata={"kind": "tables", "cls": cls, "doc": doc})


TIME_KINDS = ("constant", "ramp", "smooth", "ricker", "table")


@dataclass(frozen=True, kw_only=True)
class TimeFunction:
    """A load's time function g(t) (``{kind = ..., ...}``).

    A table is a measured history (e.g. a pressure record) as times t and values, linear
    between them and held constant outside.
    """

    kind: str = choice("constant", *TIME_KINDS, doc="ramp: ramp-and-hold over t_ramp; smooth: "
                       "a C1 ramp over t_ramp from t0; ricker: f0, t0; table: t, value")
    t_ramp: float = num(0.0, ge=0, allowed=">= 0 (s)", doc="ramp duration (s)")
    f0: float = num(0.0, ge=0, allowed=">= 0 (Hz)", doc="Ricker peak frequency (Hz)")
    t0: float = num(0.0, doc="start (smooth) or centre (ricker) time (s)")
    t: tuple[float, ...] | None = numbers(None, doc="table times (s), increasing")
    value: tuple[float, ...] | None = numbers(None, doc="table values")


@dataclass(frozen=True, kw_only=True)
class PressureTime(TimeFunction):
    """The time function of a traction part's pressure ("same": the part's own)."""

    kind: str = choice("same", "same", *TIME_KINDS, doc="'same': the part's time function")


@dataclass(frozen=True, kw_only=True)
class SceneInfo:
    """``[scene]``."""

    name: str = text("unnamed", identifier=True, doc="identifier; the default output folder")
    description: str = text("", doc="one line")
    t_end: float = num(REQUIRED, gt=0, allowed="> 0 (s)", doc="end time (s)")


@dataclass(frozen=True, kw_only=True)
class Geometry:
    """``[geometry]``: a rectangle or a wellbore (a disc with a bore).

    A rectangle has width, height, origin (its lower-left corner) and h; splits_x and
    splits_y embed lines in the mesh (material boundaries); grading = 1 is uniform. A
    wellbore is a disc with a bore centred at origin: radius (the bore), outer_radius (0: as
    far as the fastest wave gets by t_end, plus 2 h), h (the size outside) and h_bore (the size
    at the bore, at most h); its sides are ``bore`` and ``outer``. Lengths (sides, radii, the
    ring's width, interface pieces) are at least 1e-6 m.
    """

    kind: str = choice("rectangle", "rectangle", "wellbore")
    radius: float = num(0.15, gt=0, allowed="> 0 (m; wellbore: the bore radius)")
    outer_radius: float = num(0.0, ge=0, allowed=">= 0 (m; wellbore; 0: as far as the waves "
                              "get by t_end)")
    h_bore: float = num(0.0, ge=0, allowed=">= 0 (m; wellbore: size at the bore, 0: h)")
    width: float = num(1.0, gt=0, allowed="> 0 (m)")
    height: float = num(1.0, gt=0, allowed="> 0 (m)")
    origin: Vec2 = vec((0.0, 0.0), 2, "[x0, y0]", doc="lower-left corner (rectangle) or "
                       "centre (wellbore)")
    h: float = num(0.1, gt=0, allowed="> 0 (m)", doc="target cell size")
    mesh: str = choice("unstructured", "unstructured", "structured",
                       doc="gmsh Frontal-Delaunay or structured triangles")
    diagonal: str = choice("right", "right", "left", "crossed", doc="structured meshes")
    splits_x: tuple[float, ...] = numbers((), doc="vertical lines embedded in the mesh (x)")
    splits_y: tuple[float, ...] = numbers((), doc="horizontal lines embedded in the mesh (y)")
    grading: float = num(1.0, ge=1, le=1e4, allowed="1 <= grading <= 1e4 (unstructured "
                         "rectangles)", doc="largest over smallest cell size: h / grading at "
                         "grading_point, growing linearly to h over 0.3 max(width, height)")
    grading_point: Vec2 | None = vec(None, 2, "[x, y]", doc="where the cells are smallest "
                                     "(default: the centre)")


@dataclass(frozen=True, kw_only=True)
class MaterialRegion:
    """``[[material.regions]]``: a box with its own material."""

    box: tuple[float, float, float, float] = vec(REQUIRED, 4, "[x0, y0, x1, y1]")
    E: float | None = num(None, doc="Young's modulus (Pa)")
    nu: float | None = num(None, doc="Poisson ratio")
    rho: float = num(REQUIRED, doc="density (kg/m^3)")
    lam: float | None = num(None, doc="first Lame constant (Pa)")
    mu: float | None = num(None, doc="shear modulus (Pa)")


@dataclass(frozen=True, kw_only=True)
class MaterialSpec:
    """``[material]``: E, nu, rho or lam, mu, rho.

    ``[[material.regions]]`` are boxes with their own E, nu, rho (or lam, mu, rho).
    """

    E: float | None = num(None, doc="Young's modulus (Pa)")
    nu: float | None = num(None, doc="Poisson ratio")
    rho: float = num(REQUIRED, doc="density (kg/m^3)")
    lam: float | None = num(None, doc="first Lame constant (Pa)")
    mu: float | None = num(None, doc="shear modulus (Pa)")
    plane: str = choice("strain", "strain", "stress")
    regions: tuple[MaterialRegion, ...] = tables(MaterialRegion)


BOUNDARY_SIDES = ("left", "right", "bottom", "top", "bore", "outer")


class _KindNames(Sequence[str]):
    """The registered scene boundary kinds, read when asked (kinds may be registered later)."""

    def _names(self) -> tuple[str, ...]:
        from fenics_rockfrac.forms.boundary import scene_kind_names

        return scene_kind_names()

    def __getitem__(self, i: Any) -> Any:
        return self._names()[i]

    def __len__(self) -> int:
        return len(self._names())

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())

    def __contains__(self, x: object) -> bool:
        return x in self._names()

    def __repr__(self) -> str:
        return repr(self._names())


# the choices of [[boundary]] kind: fenics_rockfrac.forms.boundary's table
BOUNDARY_KIND_NAMES: Sequence[str] = _KindNames()


class Params(dict[str, float]):
    """A ``params`` table (name -> number), hashable like the rest of a scene."""

    def __hash__(self) -> int:  # type: ignore[override]
        return hash(tuple(sorted(self.items())))


def params(doc: str = "") -> Any:
    """A table of named numbers whose names and bounds another key declares."""
    return field(default_factory=Params, metadata={"kind": "params", "doc": doc})



@dataclass(frozen=True, kw_only=True)
class Boundary:
    """``[[boundary]]``: a whole side or an interval of a side, and its kind.

    Sides not listed are free surfaces; where parts overlap the later one wins. An interval
    (a loaded patch, rectangles) is made a part of the mesh, structured or not. ``exact``
    takes the exterior state from the exact plane wave of ``[initial]``. A traction part may
    also carry a pressure, scaled by pressure_time (default: the part's own time function).
    An absorbing part may carry far_stress, the stress of the undisturbed rock outside (the
    in-situ state), so that a run starting in it is in equilibrium.
    """

    side: str = choice(REQUIRED, *BOUNDARY_SIDES, doc="rectangle: left|right|bottom|top; "
                       "wellbore: bore|outer")
    interval: Vec2 | None = vec(None, 2, "[a, b]", doc="along the side (rectangles)")
    kind: str = _meta("choice", REQUIRED, choices=BOUNDARY_KIND_NAMES, doc="a registered "
                      "boundary kind (fenics_rockfrac.forms.boundary.register_boundary_kind)")
    value: Vec2 = vec((0.0, 0.0), 2, "[x, y]", doc="traction (Pa) or velocity (m/s)")
    far_stress: tuple[float, float, float] = vec((0.0, 0.0, 0.0), 3, "[sxx, syy, sxy] (Pa)",
                                                 doc="absorbing: the in-situ stress outside")
    pressure: float = num(0.0, doc="Pa, positive pushes inward")
    time: TimeFunction = table(TimeFunction)
    pressure_time: PressureTime = table(PressureTime)
    params: Params = params(doc="the kind's own parameters ({name = number}), as the kind "
                            "declares them")


@dataclass(frozen=True, kw_only=True)
class Source:
    """``[[source]]``: a point force or an explosive (isotropic moment), spread by a Gaussian.

    Where a side cuts the Gaussian, its kind decides: a ``symmetry`` side is a mirror, so a
    source centred on it is the full model's source on the plane and the domain carries the
    half of it that it holds (a quarter at a corner of two symmetry sides; a point force there
    must lie along the side); a source near it but off it has a mirror source in the full
    model. Any other side (free, absorbing, loaded) does not mirror: the load is scaled back to
    the asked force or moment (a force at a free surface acts whole), with a warning.
    """

    kind: str = choice(REQUIRED, "point-force", "explosive")
    x: Vec2 = vec(REQUIRED, 2, "[x, y]", doc="centre; on a symmetry side: the half model of "
                  "a source on the plane (half of it here)")
    radius: float = num(REQUIRED, gt=0, allowed="> 0 (m)", doc="Gaussian radius")
    force: Vec2 = vec((0.0, 0.0), 2, "[fx, fy]", doc="N/m")
    moment: float = num(0.0, doc="isotropic moment M0 (N)")
    time: TimeFunction = table(TimeFunction)


@dataclass(frozen=True, kw_only=True)
class InitialRegion:
    """``[[initial.regions]]``: a box with its own uniform state."""

    box: tuple[float, float, float, float] = vec(REQUIRED, 4, "[x0, y0, x1, y1]")
    v: Vec2 = vec((0.0, 0.0), 2, "[vx, vy]")
    sigma: tuple[float, float, float] = vec((0.0, 0.0, 0.0), 3, "[sxx, syy, sxy]")


@dataclass(frozen=True, kw_only=True)
class Initial:
    """``[initial]``: rest, a uniform state (with regions), or a plane wave.

    uniform: v and sigma, and ``[[initial.regions]]`` boxes with their own v and sigma;
    plane-wave: wave, angle, amplitude, profile, wavelength (sine) or width (gaussian), x0.
    """

    kind: str = choice("rest", "rest", "uniform", "plane-wave")
    v: Vec2 = vec((0.0, 0.0), 2, "[vx, vy]")
    sigma: tuple[float, float, float] = vec((0.0, 0.0, 0.0), 3, "[sxx, syy, sxy]")
    wave: str = choice("P", "P", "S")
    angle: float = num(0.0, doc="direction of travel (deg)")
    amplitude: float = num(1.0, doc="particle velocity (m/s)")
    profile: str = choice("sine", "sine", "gaussian")
    wavelength: float = num(1.0, gt=0, allowed="> 0 (m)")
    width: float = num(0.1, gt=0, allowed="> 0 (m)")
    x0: Vec2 = vec((0.0, 0.0), 2, "[x, y]", doc="a point on the initial front or centre")
    regions: tuple[InitialRegion, ...] = tables(InitialRegion)


_method_names: Callable[[], Sequence[str]] | None = None


def set_method_names(provider: Callable[[], Sequence[str]]) -> None:
    """Install the method registry's list of names.

    :mod:`fenics_rockfrac.capabilities` does, when it is imported: the scene layer reads the
    registry without importing it.
    """
    global _method_names
    _method_names = provider


class RegisteredMethods(Sequence[str]):
    """The names of the registered methods, read from the registry when asked.

    The choices of ``numerics.method``: a method registered after this module is imported
    (:func:`fenics_rockfrac.methods.register_method`) is accepted like the built-ins. The
    registry provides the names (:func:`set_method_names`); the validator loads it first.
    """

    def _names(self) -> list[str]:
        if _method_names is None:
            raise RuntimeError("numerics.method: the method registry "
                               "(fenics_rockfrac.capabilities) is not loaded")
        return list(_method_names())

    @overload
    def __getitem__(self, i: int) -> str: ...

    @overload
    def __getitem__(self, i: slice) -> Sequence[str]: ...

    def __getitem__(self, i: int | slice) -> str | Sequence[str]:
        return self._names()[i]

    def __len__(self) -> int:
        return len(self._names())

    def __contains__(self, name: object) -> bool:
        return name in self._names()

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())


def method_choice(default: str, doc: str = "") -> Any:
    """One of the registered methods (:class:`RegisteredMethods`)."""
    return _meta("choice", default, choices=RegisteredMethods(), doc=doc)


def extra(doc: str = "") -> Any:
    """The keys of a table that registered methods declare (validated by the chosen method)."""
    return field(default=(), metadata={"kind": "extra", "doc": doc})


@dataclass(frozen=True, kw_only=True)
class NumericsBase:
    """The ``[numerics]`` keys every method reads."""

    degree: int = integer(2, ge=1, le=4, allowed="an integer 1..4")
    cfl: float = num(0.5, gt=0, le=1000, allowed="0 < cfl (fraction of the explicit limit; <= "
                     "1 for dg-rk)")
    dt: float = num(0.0, ge=0, allowed=">= 0 (s; 0 = from cfl)")
    kernel: str = choice("c", "c", "numpy", "ufl", doc="compiled kernels, their NumPy "
                         "reference, or every term assembled by DOLFINx")
    method: str = method_choice("dg-rk", doc="a registered method (rockfrac methods)")


@dataclass(frozen=True, kw_only=True)
class RKOptions:
    """``dg-rk``'s own ``[numerics]`` keys (rk_order also sets dg-slab's explicit limit)."""

    rk_order: int = integer(4, ge=3, le=4, allowed="3 or 4")
    lts: bool = flag(False, doc="dg-rk: clustered local time stepping (cells grouped by their "
                     "own stability limit, fenics_rockfrac.timestepping.lts)")
    lts_rate: int = integer(2, ge=2, le=8, allowed="an integer 2..8", doc="ratio of the steps "
                            "of neighbouring clusters")
    lts_clusters: int = integer(0, ge=0, le=30, allowed="an integer 0..30 (0: as many as the "
                                "grading needs)", doc="most clusters at the start of the run")


@dataclass(frozen=True, kw_only=True)
class SlabOptions:
    """``dg-slab``'s own ``[numerics]`` keys."""

    q: int = integer(1, ge=0, le=3, allowed="an integer 0..3", doc="dg-slab time degree")
    solver: str = choice("direct", "direct", "iterative", doc="dg-slab")


@dataclass(frozen=True, kw_only=True)
class NewmarkOptions:
    """``cg-newmark``'s own ``[numerics]`` keys."""

    time_scheme: str = choice("newmark", "newmark", "generalized-alpha", doc="cg-newmark")
    rho_inf: float = num(0.8, ge=0, le=1, allowed="0 <= rho_inf <= 1", doc="generalized-alpha")
    mass: str = choice("consistent", "consistent", "lumped", doc="cg-newmark")


@dataclass(frozen=True, kw_only=True)
class Numerics(NewmarkOptions, SlabOptions, RKOptions, NumericsBase):
    """``[numerics]``: the method and its parameters.

    dt > 0 is a fixed step, refused above the stability limit. method = dg-rk (explicit RK
    of rk_order; lts = true with kernel c or numpy: clustered local time stepping) | dg-slab
    (spacetime DG slabs of time degree q, implicit, solver direct or iterative) | cg-newmark
    (CG P1/P2 displacement, time_scheme newmark or generalized-alpha with rho_inf, mass
    consistent or lumped) | asdg (asynchronous spacetime DG by tent pitching, serial: cfl < 1
    is the fraction of the causal front slope, dt > 0 the interval of the flat-front output
    times) | a method registered from Python. cfl may exceed 1 for the implicit methods (it
    stays a multiple of the explicit DG limit). The method registry refuses combinations a
    method does not support.

    The keys of :class:`NumericsBase` and those of the built-in methods' option tables (each
    method's own, :attr:`fenics_rockfrac.capabilities.MethodEntry.options`); ``extra`` holds
    the keys of registered methods' option tables, as given (``(key, value)`` pairs, checked
    against the chosen method's table by the validator; TOML writes them as ``[numerics]``
    keys).
    """

    extra: tuple[tuple[str, Any], ...] = extra(doc="registered methods' own keys")


FRICTION_KINDS = ("constant", "slip-weakening", "time-weakening")


@dataclass(frozen=True, kw_only=True)
class Friction:
    """A friction law (``friction = {kind = ..., ...}``, fenics_rockfrac.interface.friction).

    constant: the table's own ``k`` (the Coulomb coefficient, MODEL.md (6)); slip-weakening:
    k falls linearly from k_s to k_d over the accumulated slip d_c; time-weakening (forced
    nucleation): k falls to k_d behind a front s = s0 +- v t within |s - s0| < radius (s: the
    along-fault coordinate), over t_c after it passes, and with slip too where d_c > 0.
    """

    kind: str = text("constant", doc="constant | slip-weakening | time-weakening | a "
                     "registered law")
    k_s: float = num(0.0, ge=0, le=10, allowed="0 <= k_s <= 10", doc="static coefficient")
    k_d: float = num(0.0, ge=0, le=10, allowed="0 <= k_d <= k_s", doc="dynamic coefficient")
    d_c: float = num(0.0, ge=0, allowed=">= 0 (m)", doc="slip-weakening distance (m)")
    s0: float = num(0.0, doc="time-weakening: centre of the front (m along the fault)")
    v: float = num(0.0, ge=0, allowed="> 0 (m/s)", doc="time-weakening: front speed (m/s)")
    radius: float = num(0.0, ge=0, allowed=">= 0 (m; 0: the whole fault)",
                        doc="time-weakening: half-length of the forced patch (m)")
    t_c: float = num(0.0, ge=0, allowed=">= 0 (s; 0: a step)",
                     doc="time-weakening: weakening time after the front passes (s)")


@dataclass(frozen=True, kw_only=True)
class Prestress:
    """An interface's initial traction (``prestress = {normal = ..., shear = ...}``).

    The traction of the fault's initial stress on the side whose outward normal is the piece's
    normal e_n = (-dy, dx)/L: normal (tension positive, Pa) and shear along the piece's
    direction (Pa). It is added to the traction of the bulk's perturbation in the interface
    flux, so the bulk starts at rest, unstressed.
    """

    normal: float = num(0.0, doc="initial normal traction (Pa, tension positive)")
    shear: float = num(0.0, doc="initial shear traction along the piece (Pa)")


@dataclass(frozen=True, kw_only=True)
class Patch:
    """``[[interface.patches]]``: an interval along the fault with its own prestress."""

    interval: Vec2 = vec(REQUIRED, 2, "[s0, s1] (m along the fault, s0 < s1)")
    normal: float | None = num(None, doc="normal prestress there (Pa; absent: the fault's)")
    shear: float | None = num(None, doc="shear prestress there (Pa; absent: the fault's)")


@dataclass(frozen=True, kw_only=True)
class Interface:
    """``[[interface]]``: a pre-existing interface with its contact/damage model.

    Give a segment or a polyline; it is meshed conformingly (rectangles and wellbores), lies
    inside the domain and not through the bore; interfaces may cross or meet, not overlap.
    The crack-face pressure acts on the separated part, scaled by time.
    """

    name: str = text("")
    segment: tuple[float, float, float, float] | None = vec(None, 4, "[x0, y0, x1, y1]")
    polyline: tuple[Vec2, ...] | None = points(None)
    D: float = num(0.0, ge=0, le=1, allowed="0 <= D <= 1", doc="initial damage")
    eta: float = num(1.0, ge=0, le=1, allowed="0 <= eta <= 1", doc="initial contact fraction")
    k: float = num(0.3, ge=0, le=10, allowed="0 <= k <= 10",
                   doc="friction coefficient (of the constant law, friction.kind = 'constant')")
    model: str = text("mc", doc="effective stress: l2 | mc | mc-cutoff | a registered name")
    strength: float = num(1.0e6, gt=0, allowed="> 0 (Pa)", doc="s_bar")
    c0: float = num(0.5, ge=0, lt=1, allowed="0 <= c0 < 1", doc="s_lo / s_bar")
    tau: float = num(1.0e-6, gt=0, allowed="> 0 (s)", doc="damage relaxation time")
    a: float = num(10.0, gt=0, allowed="> 0", doc="damage rate shape")
    beta: float = num(0.0, ge=0, allowed=">= 0 (0: 1/k, matched to MC)", doc="l2")
    t_cut: float = num(0.0, ge=0, allowed=">= 0 (Pa; 0: strength / k)", doc="mc-cutoff")
    t_contact: float = num(0.0, ge=0, allowed=">= 0 (s)", doc="contact relaxation time")
    pressure: float = num(0.0, doc="crack-face pressure on the separated part (Pa)")
    time: TimeFunction = table(TimeFunction)
    friction: Friction = table(Friction)
    prestress: Prestress = table(Prestress)
    patches: tuple[Patch, ...] = tables(Patch, doc="intervals with their own prestress")
    origin: Vec2 | None = vec(None, 2, "[x, y]", doc="where the along-fault coordinate s is "
                              "0 (the arc length along the interface; default: its first "
                              "point)")
    rupture: bool = flag(False, doc="write rupture.csv (x = s, rupture time, slip, peak slip "
                         "rate) and, with stations, fault_stations.csv")
    stations: tuple[float, ...] = numbers((), doc="on-fault stations (m along the fault)")


@dataclass(frozen=True, kw_only=True)
class Nucleation:
    """``[nucleation]``: Weibull strengths, the nucleation test and crack growth.

    m, s0, s_min, A0 and seed define the Weibull strengths (paper eq. 22); model, k, c0, tau
    and a the effective stress and damage law of the nucleated cracks, friction their friction
    law (default: constant k).
    """

    enabled: bool = flag(False)
    interval: float = num(0.0, ge=0, allowed=">= 0 (s; 0: half of adapt.h_tip / c_d)",
                          doc="physical time between checks")
    every: int = integer(0, ge=0, allowed=">= 0 steps (0: use interval)",
                         doc="steps between checks, in place of the interval")
    m: float = num(4.0, gt=0, allowed="> 0", doc="Weibull modulus")
    s0: float = num(4.0e6, gt=0, allowed="> 0 (Pa)")
    s_min: float = num(1.1e6, ge=0, allowed=">= 0 (Pa)")
    A0: float = num(0.1, gt=0, allowed="> 0 (m^2)")
    seed: int = integer(0, ge=0, le=2**63 - 1, allowed="an integer 0..2^63 - 1",
                        doc="key of the strength draws (a 64-bit hash)")
    model: str = text("mc", doc="effective stress of the test and of the cracks")
    k: float = num(0.3, ge=0, le=10, allowed="0 <= k <= 10")
    c0: float = num(0.5, ge=0, lt=1, allowed="0 <= c0 < 1")
    tau: float = num(1.0e-6, gt=0, allowed="> 0 (s)")
    a: float = num(10.0, gt=0, allowed="> 0")
    friction: Friction = table(Friction)
    min_angle: float = num(20.0, gt=0, lt=60, allowed="0 < min_angle < 60 (deg)",
                           doc="mesh-quality floor the repairs aim for")
    max_per_check: int = integer(0, ge=0, allowed=">= 0 (0: no cap)",
                                 doc="nucleations per check (a cap that binds is reported)")
    max_speed: float = num(0.0, ge=0, allowed=">= 0 (m/s; 0: the Rayleigh speed)",
                           doc="crack-tip speed")
    zone: float = num(0.0, ge=0, allowed=">= 0 (m; 0: c_R tau, the Rayleigh speed times the "
                      "damage relaxation time)",
                      doc="process-zone length: flaws (potential nuclei) lie one per zone^2 "
                      "with the Weibull strength of that area; a flaw and a tip see the mean "
                      "stress of the disc of this radius; no crack nucleates within it of "
                      "another (see fenics_rockfrac.cracks.zone)")
    length: float = num(0.0, ge=0, allowed=">= 0 (m; 0: nucleation.zone)",
                        doc="initial length of each side of a nucleated crack")
    branch_margin: float = num(1.0, ge=0, allowed=">= 0 (0: branch whenever both planes "
                               "fail)", doc="a tip branches where the other plane's s_eff "
                               "exceeds the strength by this fraction")
    angle_from: str = choice("vertical", "vertical", "horizontal", "radial",
                             doc="reference of the reported crack angles")
    center: Vec2 | None = vec(None, 2, "[x, y]", doc="centre of the radial reference")


@dataclass(frozen=True, kw_only=True)
class Adapt:
    """``[adapt]``: mesh refinement around crack tips (runs with nucleation)."""

    h_tip: float = num(0.0, ge=0, allowed=">= 0 (m; 0: geometry.h / 2)",
                       doc="cell size at active crack tips and along active cracks")
    tip_radius: float = num(0.0, ge=0, allowed=">= 0 (m; 0: the larger of nucleation.zone "
                            "and 4 adapt.h_tip)",
                            doc="radius refined to h_tip around each active tip (a resolution "
                            "setting: the process zone is nucleation.zone)")
    grading: float = num(0.5, gt=0, le=2, allowed="0 < grading <= 2",
                         doc="growth of the cell size per unit distance beyond the radius")
    refine: bool = flag(True, doc="refine at all (false: cracks follow the mesh as it is)")


@dataclass(frozen=True, kw_only=True)
class Probe:
    """``[[probes]]``: a receiver."""

    name: str = text(REQUIRED, identifier=True)
    x: Vec2 = vec(REQUIRED, 2, "[x, y]")


@dataclass(frozen=True, kw_only=True)
class Output:
    """``[output]``.

    fields writes fields.pvd and fields/*.vtu (ParaView or pyvista); checkpoint_every or
    checkpoint_seconds keeps a checkpoint.npz to continue with ``rockfrac run --resume DIR``
    (methods with checkpoints).
    """

    fields: bool = flag(True, doc="velocity and stress for ParaView")
    every: int = integer(0, ge=0, allowed=">= 0 steps", doc="steps between field outputs "
                         "(0: the end only)")
    png: bool = flag(True)
    probe_every: int = integer(1, ge=1, allowed=">= 1 steps",
                               doc="steps between probe rows (probes.csv) and, unless "
                               "interface_interval is set, interface samples (interfaces.csv); "
                               "aSDG reads probes inside its tents, every probe_every tallest "
                               "tents (at most 1/20 of the loads' shortest time scale)")
    interface_interval: float = num(
        0.0, ge=0, allowed=">= 0 s of simulated time (0: every probe_every steps)",
        doc="simulated time between the interface samples of interfaces.csv (one row per "
        "interface at the first step at or past each multiple, and at t = 0 and t_end), so "
        "that its size follows t_end / interval and the crack count, not the step count")
    checkpoint_every: int = integer(0, ge=0, allowed=">= 0 steps (0: off)")
    checkpoint_seconds: float = num(0.0, ge=0, allowed=">= 0 s of wall time (0: off)")


@dataclass(frozen=True, kw_only=True)
class Scene:
    """A validated scene: every section with every default filled in.

    Build one with :func:`~fenics_rockfrac.scene.validate` (a dict as read from TOML) or
    :func:`~fenics_rockfrac.scene.load_scene` (a built-in name or a file); derive variants with
    :func:`~fenics_rockfrac.scene.scene_with`, which validates again.
    """

    scene: SceneInfo = table(SceneInfo)
    geometry: Geometry = table(Geometry)
    material: MaterialSpec = table(MaterialSpec)
    boundary: tuple[Boundary, ...] = tables(Boundary)
    source: tuple[Source, ...] = tables(Source)
    initial: Initial = table(Initial)
    numerics: Numerics = table(Numerics)
    interface: tuple[Interface, ...] = tables(Interface)
    nucleation: Nucleation = table(Nucleation)
    adapt: Adapt = table(Adapt)
    probes: tuple[Probe, ...] = tables(Probe)
    output: Output = table(Output)

    @property
    def name(self) -> str:
        """The scene's name."""
        return self.scene.name

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dicts and lists (absent keys left out), as TOML or JSON would hold it."""
        return _plain(self)


def _plain(obj: Any) -> Any:
    """Dataclasses and tuples as dicts and lists (None fields and empty params dropped)."""
    import dataclasses

    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
               if getattr(obj, f.name) is not None and f.metadata.get("kind") != "extra"
               and not (isinstance(getattr(obj, f.name), Params) and not getattr(obj, f.name))}
        for f in dataclasses.fields(obj):  # registered methods' keys: keys of the table
            if f.metadata.get("kind") == "extra":
                out.update({k: _plain(v) for k, v in getattr(obj, f.name)})
        return out
    if isinstance(obj, tuple | list):
        return [_plain(x) for x in obj]
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    return obj
