"""The interface model as pure functions (UFL and NumPy alike): Riemann solutions first."""

from fenics_rockfrac.interface.riemann import (
    FacetFlux,
    absorbing,
    bonded,
    bonded_scalar,
    exterior_state,
    symmetry,
    traction,
    traction_scalar,
    velocity,
    velocity_scalar,
)

__all__ = [
    "FacetFlux",
    "absorbing",
    "bonded",
    "bonded_scalar",
    "exterior_state",
    "symmetry",
    "traction",
    "traction_scalar",
    "velocity",
    "velocity_scalar",
]
