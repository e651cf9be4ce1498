"""The methods a scene can name, what each supports, and the refusal of everything else.

Each method declares its capabilities as data here (:class:`Capabilities`, the table
:data:`METHODS`); the scene validator calls :func:`refuse_unsupported`, so a scene that asks a
method for something it does not do (a source, an interface, nucleation, checkpoints, several
MPI ranks, crack-face pressure, a boundary kind, a degree, a step above its limit) is refused
with one line before any mesh exists. The table is data only, so it sits below the scene layer;
:mod:`fenics_rockfrac.methods.registry` (the method classes' side) imports a class from it
when a run builds one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from fenics_rockfrac.errors import SceneError

__all__ = ["METHODS", "Capabilities", "MethodEntry", "boundary_kinds_of", "refuse_unsupported",
           "register_method", "world_size"]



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
    boundaries: frozenset[str] | None = None
    degrees: tuple[int, ...] = (1, 2, 3, 4)
    cfl_max: tuple[float, bool, str] | None = None  # (bound, inclusive, meaning)


@dataclass(frozen=True)
class MethodEntry:
    """A registered method: its dotted class path and capabilities."""

    path: str
    capabilities: Capabilities
    summary: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


METHODS: dict[str, MethodEntry] = {
    "dg-rk": MethodEntry(
        "fenics_rockfrac.methods.dg_rk:DGRK",
        Capabilities(sources=True, interfaces=True, nucleation=True, checkpoints=True, mpi=True,
                     crack_pressure=True, user_terms=True, lts=True,
                     cfl_max=(1.0, True, "numerics.cfl = {cfl:g} exceeds the explicit stability "
                              "limit (cfl <= 1 is the fraction of it); use an implicit method "
                              "(numerics.method = 'dg-slab' or 'cg-newmark') for larger steps")),
        "DG in space, explicit Runge-Kutta (3 or 4) with compiled kernels"),
    "dg-slab": MethodEntry(
        "fenics_rockfrac.methods.dg_slab:DGSlabMethod",
        Capabilities(sources=True, interfaces=False, nucleation=False, checkpoints=True,
                     mpi=True, crack_pressure=False, user_terms=True),
        "spacetime DG slabs dG(q), implicit (linear scenes)"),
    "cg-newmark": MethodEntry(
        "fenics_rockfrac.methods.cg_newmark:CGNewmark",
        Capabilities(sources=True, interfaces=False, nucleation=False, checkpoints=False,
                     mpi=True, crack_pressure=False, user_terms=False, far_stress=False,
                     degrees=(1, 2)),
        "continuous P1/P2 displacement, Newmark / generalised-alpha (the FEniCS baseline)"),
    "asdg": MethodEntry(
        "fenics_rockfrac.methods.asdg:ASDG",
        Capabilities(sources=True, interfaces=True, nucleation=True, checkpoints=False,
                     mpi=False, crack_pressure=True, user_terms=False, far_stress=True,
                     cfl_max=(1.0, False, "numerics.cfl = {cfl:g}: for method 'asdg' it is the "
                              "fraction of the causal front slope; use 0 < cfl < 1")),
        "asynchronous spacetime DG by tent pitching (serial)"),
}


def register_method(name: str, path: str, capabilities: Capabilities, summary: str = "") -> None:
    """Add a method (``path``: ``"package.module:Class"``) to the registry."""
    METHODS[name] = MethodEntry(path, capabilities, summary)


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


def refuse_unsupported(sc: Any, ranks: int | None = None) -> None:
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
            ("lts", sc.numerics.lts, "local time stepping (numerics.lts)")]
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
