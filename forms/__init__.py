"""The DG weak-form layer: small term builders whose named sum is the semi-discrete form."""

from fenics_rockfrac.forms.elastodynamics import (
    MaterialFields,
    boundary_term,
    compliance,
    energy_density,
    facet_side,
    interface_flux_term,
    interior_flux_term,
    mass_term,
    source_term,
    volume_term,
)

__all__ = [
    "MaterialFields",
    "boundary_term",
    "compliance",
    "energy_density",
    "facet_side",
    "interface_flux_term",
    "interior_flux_term",
    "mass_term",
    "source_term",
    "volume_term",
]
