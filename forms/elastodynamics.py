"""DG velocity-stress elastodynamics with Riemann fluxes, as a sum of named terms.

Unknowns on each cell K: velocity v and symmetric stress sigma (discontinuous Lagrange, degree
p); tests w, tau. The semi-discrete form is

    mass(dv/dt, dsigma/dt; w, tau) = volume(v, sigma; w, tau) + sum of facet terms,

    mass   = int_K rho dv/dt . w + C^-1 dsigma/dt : tau
    volume = int_K div(sigma) . w + sym(grad v) : tau
    facet  = int_dK (t* - sigma n_K) . w + (v* - v) . (tau n_K)

("strong" DG form: every facet term is a difference between the flux and the trace, so a
state the flux reproduces gives exactly zero). ``t*`` and ``v*`` come from a flux function
returning a :class:`~fenics_rockfrac.interface.riemann.FacetFlux`; the interior flux is
replaceable (fracture interfaces pass the target values of MODEL.md section 4 instead).
With w = v, tau = sigma the volume term integrates to boundary traces, so
d/dt [1/2 rho|v|^2 + 1/2 sigma:C^-1 sigma] = boundary power - flux dissipation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import ufl

from ..interface.riemann import FacetFlux, Side, bonded
from ..material import impedances

__all__ = [
    "MaterialFields",
    "bonded_flux",
    "boundary_term",
    "compliance",
    "energy_density",
    "facet_side",
    "interface_flux_term",
    "interior_sides",
    "interior_flux_term",
    "mass_term",
    "source_term",
    "volume_term",
]


@dataclass(frozen=True)
class MaterialFields:
    """UFL coefficients of the material: fem.Constant (one material) or DG0 Functions.

    ``lam`` is the effective 2D Lame constant (plane stress already folded in).
    """

    rho: Any
    lam: Any
    mu: Any

    @property
    def Z1(self) -> Any:
        """Normal impedance rho c_d."""
        return impedances(self.rho, self.lam, self.mu)[0]

    @property
    def Z2(self) -> Any:
        """Tangential impedance rho c_s."""
        return impedances(self.rho, self.lam, self.mu)[1]

    def side(self, s: Any, v: Any, restriction: str | None = None) -> Side:
        """A facet side with traction s, velocity v and these impedances (restricted)."""
        Z1, Z2 = self.Z1, self.Z2
        if restriction is not None:
            Z1, Z2 = Z1(restriction), Z2(restriction)
        return Side(s, v, Z1, Z2)


def compliance(sigma: Any, lam: Any, mu: Any) -> Any:
    """C^-1 sigma for 2D isotropic elasticity (inverse of lam tr(eps) I + 2 mu eps)."""
    d = ufl.shape(sigma)[0]
    return (sigma - lam / (d * lam + 2 * mu) * ufl.tr(sigma) * ufl.Identity(d)) / (2 * mu)


def mass_term(dv: Any, dsigma: Any, w: Any, tau: Any, mat: MaterialFields, dx: Any) -> Any:
    """Energy-weighted DG mass: rho dv.w + C^-1 dsigma : tau."""
    return (mat.rho * ufl.inner(dv, w) + ufl.inner(compliance(dsigma, mat.lam, mat.mu), tau)) * dx


def energy_density(v: Any, sigma: Any, mat: MaterialFields) -> tuple[Any, Any]:
    """Kinetic and strain energy densities 1/2 rho|v|^2 and 1/2 sigma : C^-1 sigma."""
    kin = 0.5 * mat.rho * ufl.inner(v, v)
    strain = 0.5 * ufl.inner(compliance(sigma, mat.lam, mat.mu), sigma)
    return kin, strain


def volume_term(v: Any, sigma: Any, w: Any, tau: Any, dx: Any) -> Any:
    """Cell term of the strong DG form: div(sigma).w + sym(grad v):tau."""
    return (ufl.inner(ufl.div(sigma), w) + ufl.inner(ufl.sym(ufl.grad(v)), tau)) * dx


def facet_side(t_star: Any, t: Any, v_star: Any, v: Any, w: Any, tau_n: Any) -> Any:
    """One side's facet integrand: (t* - t).w + (v* - v).(tau n), n outward of that side."""
    return ufl.inner(t_star - t, w) + ufl.inner(v_star - v, tau_n)


InteriorFlux = Callable[..., FacetFlux]


def interior_sides(v: Any, sigma: Any, mat: MaterialFields, n: Any) -> tuple[Side, Side]:
    """The '+' and '-' sides of interior facets; ``n`` is n('+') (already restricted)."""
    return (mat.side(ufl.dot(sigma("+"), n), v("+"), "+"),
            mat.side(ufl.dot(sigma("-"), n), v("-"), "-"))


def bonded_flux(s_p: Any, s_m: Any, v_p: Any, v_m: Any, mat: MaterialFields, n: Any) -> FacetFlux:
    """The default interior flux: the bonded Riemann solution with each side's impedances."""
    return bonded(mat.side(s_p, v_p, "+"), mat.side(s_m, v_m, "-"), n)


def interior_flux_term(v: Any, sigma: Any, w: Any, tau: Any, mat: MaterialFields, n: Any,
                       dS: Any, flux: InteriorFlux = bonded_flux) -> Any:
    """Interior-facet terms with n = n('+') (pass ufl.FacetNormal); '-' sees -s* and -n."""
    n = n("+")
    s_p, s_m = ufl.dot(sigma("+"), n), ufl.dot(sigma("-"), n)
    v_p, v_m = v("+"), v("-")
    F = flux(s_p, s_m, v_p, v_m, mat, n)
    plus = facet_side(F.s, s_p, F.v_plus, v_p, w("+"), ufl.dot(tau("+"), n))
    minus = facet_side(-F.s, -s_m, F.v_minus, v_m, w("-"), -ufl.dot(tau("-"), n))
    return (plus + minus) * dS


def boundary_term(v: Any, sigma: Any, w: Any, tau: Any, F: FacetFlux, n: Any, ds: Any) -> Any:
    """Exterior-facet term for a boundary flux F (computed from the trace with outward n)."""
    return facet_side(F.s, ufl.dot(sigma, n), F.v_plus, v, w, ufl.dot(tau, n)) * ds


def source_term(f: Any, w: Any, dx: Any) -> Any:
    """Body force density f (N/m^3) in the momentum equation."""
    return ufl.inner(f, w) * dx


def interface_flux_term(v: Any, sigma: Any, w: Any, tau: Any, mat: MaterialFields, n: Any,
                        dS: Any, D: Any, eta: Any, gap: Any, k: Any, S: Any,
                        T0: Any = None) -> Any:
    """Interface facets: the target values (MODEL.md (9)-(10)) replace the bonded flux.

    D, eta and gap are facet fields (restrict them, e.g. ``D("+")``); S is the crack-face
    traction of the separated part (with n = n('+')). Contact or separation and stick or slip
    are decided at every evaluation from the bonded traction of the current traces: separation
    where s_B,1 > 0 or gap > 0 (eta acts only in contact), slip where (6) holds. ``T0``: a
    fault prestress (traction with n('+')), added to both sides' tractions, the bulk's state
    being the perturbation of it: the modes and targets see the total traction, the bulk the
    target less T0 (None: no prestress).
    """
    from ..interface.modes import bonded_parts, interface_modes, target_values

    n = n("+")
    p, m = interior_sides(v, sigma, mat, n)
    pt, mt = (p, m) if T0 is None else (Side(p.s + T0, p.v, p.Z1, p.Z2),
                                        Side(m.s + T0, m.v, m.Z1, m.Z2))
    sB_n, tau_B = bonded_parts(bonded(pt, mt, n).s, n)
    M = interface_modes(sB_n, tau_B, gap, D, eta, k)
    F = target_values(pt, mt, n, D, M.eta, M.gamma, k, S)
    s = F.s if T0 is None else F.s - T0
    plus = facet_side(s, p.s, F.v_plus, p.v, w("+"), ufl.dot(tau("+"), n))
    minus = facet_side(-s, -m.s, F.v_minus, m.v, w("-"), -ufl.dot(tau("-"), n))
    return (plus + minus) * dS
