"""The method registry: every method a scene can name, its class, capabilities and options.

One table, :data:`METHODS`, holds for each ``numerics.method`` name a :class:`MethodEntry`:
the class (a ``"module:Class"`` path imported when a run builds one, or the class itself),
what it supports (:class:`Capabilities`) and its own ``[numerics]`` keys (``options``: a
dataclass of fields declared like the scene format's, :mod:`fenics_rockfrac.scene.schema`).
The scene validator reads the names (``numerics.method``), validates the chosen method's
options and calls :func:`refuse_unsupported`, so a scene that asks a method for something it
does not do (a source, an interface, nucleation, checkpoints, several MPI ranks, crack-face
pressure, a boundary kind, a degree, a step above its limit) is refused with one line before
any mesh exists; ``rockfrac schema`` and ``rockfrac methods`` export the same entries.

:func:`register_method` (also :func:`fenics_rockfrac.methods.register_method`) adds a method;
packages can register theirs from the entry point group ``fenics_rockfrac.methods`` (each
entry a callable run once, with no arguments, before the names are first read). The table is
data only, so it sits below the scene layer.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from fenics_rockfrac.errors import SceneError
from fenics_rockfrac.scene.schema import (
    NewmarkOptions,
    Numerics,
    RKOptions,
    SlabOptions,
    set_method_names,
)

if TYPE_CHECKING:
    from fenics_rockfrac.scene.schema import Scene

__all__ = ["ENTRY_POINT_GROUP", "METHODS", "Capabilities", "MethodEntry", "boundary_kinds_of",
           "method_names", "method_options", "option_fields", "refuse_unsupported",
           "register_method", "world_size"]

ENTRY_POINT_GROUP = "fenics_rockfrac.methods"


def boundary_kinds_of(method: str) -> frozenset[str]:
    """The registered scene boundary kinds a method runs (each kind declares it)."""
    from fenics_rockfrac.forms.boundary import BOUNDARY_KINDS

    return frozenset(k.name for k in BOUNDARY_KINDS.values() if k.scene and k.runs_under(method))


@dataclass(frozen=True)
class Capabilities:
    """What a method supports.

    Attributes:
        sources: ``[[source]]`` (point forces, explosives).
        interfaces: ``[[interface]]`` (the contact/damage model).
        nucleation: ``[nucleation] enabled`` (cracks nucleated and grown during the run; the
            method rebuilds itself on every modified mesh).
        checkpoints: ``output.checkpoint_every`` / ``checkpoint_seconds`` and ``--resume``.
        mpi: runs on several MPI ranks.
        crack_pressure: a crack-face ``pressure`` on interfaces.
        user_terms: terms added to the semi-discrete form from Python
            (:mod:`fenics_rockfrac.forms.user`).
        far_stress: an absorbing boundary's ``far_stress`` (the in-situ state outside).
        lts: ``numerics.lts``: clustered local time stepping.
        friction_laws: friction laws other than a constant k (slip- or time-weakening) on
            interfaces and nucleated cracks.
        prestress: an interface's initial traction (``prestress``, ``patches``) and its
            rupture outputs.
        boundaries: the boundary kinds it implements (None: every registered kind that
            declares it runs under the method, :func:`boundary_kinds_of`).
        degrees: the polynomial degrees it implements.
        cfl_max: the largest ``numerics.cfl`` (None: no bound), whether it is allowed, and the
            refusal's message (``{cfl}`` is the value asked for).
    """

    sources: bool
    interfaces: bool
    nucleation: bool
    checkpoints: bool
    mpi: bool
    crack_pressure: bool
    user_terms: bool
    far_stress: bool = True
    lts: bool = False
    friction_laws: bool = False
    prestress: bool = False
    boundaries: frozenset[str] | None = None
    degrees: tuple[int, ...] = (1, 2, 3, 4)
    cfl_max: tuple[float, bool, str] | None = None  # (bound, inclusive, meaning)


@dataclass(frozen=True)
class MethodEntry:
    """A registered method.

    Attributes:
        path: Its class, or the class's ``"package.module:Class"`` (imported on first use).
        capabilities: What it supports.
        summary: One line (``rockfrac methods``).
        options: A dataclass of its own ``[numerics]`` keys (fields declared with the helpers
            of :mod:`fenics_rockfrac.scene.schema`: ``num``, ``integer``, ``choice``, ``flag``,
            ...), or None. The built-ins' are tables of :class:`~.scene.schema.Numerics`; a
            registered method's keys are new ``[numerics]`` keys, read when it is chosen.
    """

    path: str | type
    capabilities: Capabilities
    summary: str = ""
    options: type | None = None

    def load(self) -> type:
        """The method's class (checked by :func:`fenics_rockfrac.methods.method_class`)."""
        if isinstance(self.path, type):
            return self.path
        mod, _, cls = self.path.partition(":")
        out: type = getattr(importlib.import_module(mod), cls)
        return out


METHODS: dict[str, MethodEntry] = {
    "dg-rk": MethodEntry(
        "fenics_rockfrac.methods.dg_rk:DGRK",
        Capabilities(sources=True, interfaces=True, nucleation=True, checkpoints=True, mpi=True,
                     crack_pressure=True, user_terms=True, lts=True, friction_laws=True,
                     prestress=True,
                     cfl_max=(1.0, True, "numerics.cfl = {cfl:g} exceeds the explicit stability "
                              "limit (cfl <= 1 is the fraction of it); use an implicit method "
                              "(numerics.method = 'dg-slab' or 'cg-newmark') for larger steps")),
        "DG in space, explicit Runge-Kutta (3 or 4) with compiled kernels", RKOptions),
    "dg-slab": MethodEntry(
        "fenics_rockfrac.methods.dg_slab:DGSlabMethod",
        Capabilities(sources=True, interfaces=False, nucleation=False, checkpoints=True,
                     mpi=True, crack_pressure=False, user_terms=True),
        "spacetime DG slabs dG(q), implicit (linear scenes)", SlabOptions),
    "cg-newmark": MethodEntry(
        "fenics_rockfrac.methods.cg_newmark:CGNewmark",
        Capabilities(sources=True, interfaces=False, nucleation=False, checkpoints=False,
                     mpi=True, crack_pressure=False, user_terms=False, far_stress=False,
                     degrees=(1, 2)),
        "continuous P1/P2 displacement, Newmark / generalised-alpha (the FEniCS baseline)",
        NewmarkOptions),
    "asdg": MethodEntry(
        "fenics_rockfrac.methods.asdg:ASDG",
        Capabilities(sources=True, interfaces=True, nucleation=True, checkpoints=False,
                     mpi=False, crack_pressure=True, user_terms=False, far_stress=True,
                     cfl_max=(1.0, False, "numerics.cfl = {cfl:g}: for method 'asdg' it is the "
                              "fraction of the causal front slope; use 0 < cfl < 1")),
        "asynchronous spacetime DG by tent pitching (serial)"),
}


_NAME = re.compile(r"[a-z][a-z0-9_.\-]*\Z")
_plugins_loaded = False


def register_method(name: str, cls: str | type, capabilities: Capabilities,
                    summary: str = "", options: type | None = None,
                    replace: bool = False) -> MethodEntry:
    """Add a method to the registry; scenes can then name it in ``numerics.method``.

    Args:
        name: The ``numerics.method`` name (lower case letters, digits, '_', '-', '.').
        cls: The class (a :class:`~fenics_rockfrac.methods.base.Method` whose ``name`` is
            ``name``), or its ``"package.module:Class"`` path.
        capabilities: What it supports (the validator refuses the rest).
        summary: One line for ``rockfrac methods``.
        options: A frozen dataclass of its own ``[numerics]`` keys, fields declared with the
            helpers of :mod:`fenics_rockfrac.scene.schema`; they must not be keys of
            :class:`~fenics_rockfrac.scene.schema.Numerics` or of another method.
        replace: Replace a registered method of the same name (else refused).

    Returns:
        The entry.

    Raises:
        ValueError: a bad name, a name taken, or options that are not such a dataclass.
    """
    if not _NAME.match(name):
        raise ValueError(f"method name {name!r}: allowed lower case letters, digits, '_', '-', "
                         "'.', starting with a letter")
    if name in METHODS and not replace:
        raise ValueError(f"method {name!r} is registered already (replace=True replaces it)")
    own = getattr(cls, "name", name) if isinstance(cls, type) else name
    if own != name:
        raise ValueError(f"method {name!r}: its class's name is {own!r}")
    if options is not None:
        _check_options(name, options)
    entry = MethodEntry(cls, capabilities, summary, options)
    METHODS[name] = entry
    return entry


def _check_options(name: str, options: type) -> None:
    if not dataclasses.is_dataclass(options):
        raise ValueError(f"method {name!r}: options must be a dataclass")
    taken = {f.name for f in dataclasses.fields(Numerics)}
    for other, e in METHODS.items():
        if other != name and e.options is not None:
            taken |= {f.name for f in dataclasses.fields(e.options)}
    for f in dataclasses.fields(options):
        if "kind" not in f.metadata or f.metadata["kind"] in ("table", "tables", "extra"):
            raise ValueError(f"method {name!r}: option {f.name!r} is not declared with a "
                             "scene.schema helper (num, integer, choice, flag, text, vec, ...)")
        if f.name in taken:
            raise ValueError(f"method {name!r}: option {f.name!r} is a [numerics] key already")
        if f.default is dataclasses.MISSING:
            raise ValueError(f"method {name!r}: option {f.name!r} needs a default")


def _load_plugins() -> None:
    """Run the ``fenics_rockfrac.methods`` entry points once (each registers its methods)."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        ep.load()()


def method_names() -> list[str]:
    """The registered names, built-ins first."""
    _load_plugins()
    return list(METHODS)


def option_fields(name: str) -> tuple[dataclasses.Field[Any], ...]:
    """The declarations of a method's own ``[numerics]`` keys (none: an empty tuple)."""
    opts = METHODS[name].options
    return dataclasses.fields(opts) if opts is not None else ()


def method_options(scene: Scene) -> Any:
    """The chosen method's options (an instance of its ``options`` dataclass; None without).

    Built-in methods' keys are read from the scene's ``[numerics]`` fields, a registered
    method's from those given (``Numerics.extra``), defaults filled in.
    """
    num = scene.numerics
    opts = METHODS[num.method].options
    if opts is None:
        return None
    given = dict(num.extra)
    values = {f.name: given[f.name] if f.name in given else getattr(num, f.name)
              for f in dataclasses.fields(opts) if f.name in given or hasattr(num, f.name)}
    return opts(**values)


def world_size() -> int:
    """Ranks of the MPI world this process runs in (1 outside mpiexec), without MPI_Init."""
    import os

    for var in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MPI_LOCALNRANKS"):
        if os.environ.get(var, "").isdigit():
            return int(os.environ[var])
    return 1


def _supporters(what: str) -> str:
    names = [n for n, e in METHODS.items() if getattr(e.capabilities, what)]
    return ", ".join(repr(n) for n in names) or "none"


def refuse_unsupported(sc: Scene, ranks: int | None = None) -> None:
    """Raise SceneError for the first thing the (validated) scene's method does not support."""
    name = sc.numerics.method
    cap = METHODS[name].capabilities
    head = f"numerics.method = {name!r}"
    asks = [("sources", bool(sc.source), "[[source]]"),
            ("interfaces", bool(sc.interface), "[[interface]]"),
            ("nucleation", sc.nucleation.enabled, "nucleation ([nucleation] enabled)"),
            ("crack_pressure", any(i.pressure != 0 for i in sc.interface),
             "crack-face pressure (interface pressure)"),
            ("checkpoints", bool(sc.output.checkpoint_every or sc.output.checkpoint_seconds),
             "checkpoints (output.checkpoint_every / checkpoint_seconds)"),
            ("mpi", (world_size() if ranks is None else ranks) > 1, "several MPI ranks"),
            ("far_stress", any(any(b.far_stress) for b in sc.boundary),  # (validated kinds)
             "an absorbing boundary's far_stress (the in-situ state outside)"),
            ("lts", sc.numerics.lts, "local time stepping (numerics.lts)"),
            ("friction_laws", any(i.friction.kind != "constant" for i in sc.interface)
             or (sc.nucleation.enabled and sc.nucleation.friction.kind != "constant"),
             "a friction law other than 'constant' (interface / nucleation friction.kind)"),
            ("prestress", any(i.prestress.normal or i.prestress.shear or i.patches
                              or i.rupture for i in sc.interface),
             "fault prestress or rupture outputs (interface prestress, patches, rupture)")]
    for what, asked, label in asks:
        if asked and not getattr(cap, what):
            raise SceneError(f"{head} does not support {label}; methods that do: "
                             f"{_supporters(what)}")
    kinds = cap.boundaries if cap.boundaries is not None else boundary_kinds_of(name)
    for i, b in enumerate(sc.boundary):
        if b.kind not in kinds:
            raise SceneError(f"boundary[{i}].kind = {b.kind!r}: method {name!r} supports "
                             + ", ".join(repr(k) for k in sorted(kinds)))
    if sc.numerics.degree not in cap.degrees:
        raise SceneError(f"numerics.degree = {sc.numerics.degree}: method {name!r} supports "
                         + ", ".join(str(d) for d in cap.degrees))
    if cap.cfl_max is not None:
        bound, inclusive, message = cap.cfl_max
        cfl = sc.numerics.cfl
        if cfl > bound or (not inclusive and cfl == bound):
            raise SceneError(message.format(cfl=cfl))


# the scene layer reads the registered names through this provider (it never imports the
# registry): numerics.method accepts every method registered here
set_method_names(method_names)
