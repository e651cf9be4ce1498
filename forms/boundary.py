"""One table from boundary kind to flux: used by DG-RK/DG-slab, aSDG and CG-Newmark alike.

A boundary facet is a Riemann problem between the trace (s = sigma n, v; n outward) and the
prescribed data. Every kind's flux is one function of :mod:`fenics_rockfrac.interface.riemann`
applied to the trace and the kind's data (none, a traction S, a velocity V, or an exterior
state (s_ext, v_ext)); all are affine in (trace, data), so the spacetime solver splits each
into the part of the trace alone (``trace_part``, the flux at zero data) and the part of the
data. ``energy`` says where the flux's power t* . v* is booked (load work, radiated energy,
none), and ``cg`` how the displacement method imposes the kind (a natural traction load, a
dashpot, a Dirichlet condition on the displacement, or on its normal component).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..interface import riemann
from ..interface.riemann import FacetFlux

__all__ = ["BOUNDARY_KINDS", "BoundaryKind", "boundary_flux"]


@dataclass(frozen=True)
class BoundaryKind:
    """How one boundary kind is imposed.

    Attributes:
        name: The scene's ``kind``.
        data: ``None``, ``"traction"`` (S), ``"velocity"`` (V) or ``"exterior"`` (s_ext, v_ext).
        energy: ``"none"``, ``"work"`` (a load) or ``"radiated"`` (energy leaving/entering
            through an exterior state).
        cg: ``"natural"``, ``"dashpot"``, ``"dirichlet"`` or ``"normal-dirichlet"``.
        trace_part: The kind whose flux equals this one's at zero data (spacetime self term).
        riemann: ``riemann(s, v, Z1, Z2, n, data) -> FacetFlux``.
    """

    name: str
    data: str | None
    energy: str
    cg: str
    trace_part: str
    riemann: Callable[..., FacetFlux]


def _free(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None) -> FacetFlux:
    return riemann.traction(s, v, Z1, Z2, 0.0 * s, n)


def _traction(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None) -> FacetFlux:
    return riemann.traction(s, v, Z1, Z2, 0.0 * s if data is None else data, n)


def _velocity(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None) -> FacetFlux:
    return riemann.velocity(s, v, Z1, Z2, 0.0 * v if data is None else data, n)


def _exterior(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None) -> FacetFlux:
    if data is None:
        return riemann.absorbing(s, v, Z1, Z2, n)
    return riemann.exterior_state(s, v, Z1, Z2, data[0], data[1], n)


def _symmetry(s: Any, v: Any, Z1: Any, Z2: Any, n: Any, data: Any = None) -> FacetFlux:
    return riemann.symmetry(s, v, Z1, Z2, n)


BOUNDARY_KINDS: dict[str, BoundaryKind] = {
    "free": BoundaryKind("free", None, "none", "natural", "free", _free),
    "traction": BoundaryKind("traction", "traction", "work", "natural", "free", _traction),
    "pressure": BoundaryKind("pressure", "traction", "work", "natural", "free", _traction),
    "velocity": BoundaryKind("velocity", "velocity", "work", "dirichlet", "clamped", _velocity),
    "absorbing": BoundaryKind("absorbing", "exterior", "radiated", "dashpot", "absorbing",
                              _exterior),
    "symmetry": BoundaryKind("symmetry", None, "none", "normal-dirichlet", "symmetry",
                             _symmetry),
    "exact": BoundaryKind("exact", "exterior", "radiated", "dirichlet", "absorbing", _exterior),
    # not a scene kind: a prescribed zero velocity, the trace part of "velocity"
    "clamped": BoundaryKind("clamped", None, "none", "dirichlet", "clamped", _velocity),
}


def boundary_flux(kind: str, s: Any, v: Any, Z1: Any, Z2: Any, n: Any,
                  data: Any = None) -> FacetFlux:
    """The flux of boundary ``kind`` for trace (s, v) and the kind's data (None: zero)."""
    return BOUNDARY_KINDS[kind].riemann(s, v, Z1, Z2, n, data)
