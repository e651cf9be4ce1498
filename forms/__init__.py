"""The weak-form layer: small term builders whose named sum is the semi-discrete form.

``elastodynamics`` (the DG terms), ``boundary`` (one table from boundary kind to flux, used by
every method), ``spacetime`` (the aSDG element forms), ``cg_newmark`` (the CG baseline's
forms) and ``user`` (terms added from Python, with their energy bookkeeping).
"""

from .elastodynamics import (
    MaterialFields,
    bonded_flux,
    boundary_term,
    compliance,
    energy_density,
    facet_side,
    interface_flux_term,
    interior_flux_term,
    interior_sides,
    mass_term,
    source_term,
    volume_term,
)

__all__ = [
    "MaterialFields",
    "bonded_flux",
    "boundary_term",
    "compliance",
    "energy_density",
    "facet_side",
    "interface_flux_term",
    "interior_flux_term",
    "interior_sides",
    "mass_term",
    "source_term",
    "volume_term",
]
