"""Spacetime DG forms of velocity-stress elastodynamics on one tetrahedron (x, y, t).

The aSDG solver (:mod:`fenics_rockfrac.asdg`) works on spacetime tetrahedra whose third
coordinate is time. On each tetrahedron K the unknown is U = (v_x, v_y, s_xx, s_yy, s_xy) in
DG P_p (a 5-vector); the system is

    A0 U_t + A_i U_{x_i} = 0,   A0 U = (rho v, C^-1 sigma),  A_i U = (-sigma e_i, -sym(v (x) e_i)),

and on a facet with outward spacetime normal N = (n_x, n_t) the normal flux is
F_N(U) = n_t A0 U + A(n_x) U. The element equation is written in the "strong" DG form, like the
semi-discrete form of :mod:`fenics_rockfrac.forms.elastodynamics`:

    int_K W.(A0 U_t + A_i U_{x_i}) + sum over facets int_f W.(F^_N - F_N(U)) = 0.

The upwind flux F^_N depends on the facet:

* old front (inflow, n_t < 0 and c |n_x| < |n_t|, the cone condition): every characteristic
  enters, F^_N = F_N(U_earlier): :func:`front_term` gives int W.F_N(U), used with the earlier
  side's trace and with U (the difference is the facet term);
* new front (outflow): F^_N = F_N(U), no term;
* vertical facets (n_t = 0; in a tent they contain the tent's vertical edge): the spatial
  Riemann flux of MODEL.md section 2, split by linearity into the tetrahedron's own trace
  (:func:`vertical_self_term`) and the neighbour's (:func:`vertical_neighbour_term`);
  boundary kinds use the same functions of :mod:`fenics_rockfrac.interface.riemann`.

Each builder returns a bilinear form (trial U, test W) on a single-tetrahedron domain; FFCx
compiles them (:mod:`fenics_rockfrac.asdg.kernels`). The material enters as one constant vector
c = (rho, lambda, mu, rho_-, lambda_-, mu_-, k, s) (the '-' entries: the neighbour across a
vertical facet; k, s: friction and slip direction on interfaces), so one compiled kernel serves
every material.

Interface facets (MODEL.md section 4) mix bonded, slip and separation with weights a_B, a_SL,
a_S that the solver fixes per facet from the current iterate (contact or separation, stick or
slip, slip direction); for fixed modes each target value is linear in the two traces:
separation with zero crack-face traction is the "free" self term, slip is
:func:`fenics_rockfrac.interface.riemann.separation` under the traction
S = s_B,1 n + k <-s_B,1>+ e_tau with the bonded normal traction s_B,1 (linear in the traces in
contact, where -s_B,1 >= 0) and the given direction e_tau.
"""

from __future__ import annotations

from typing import Any

import basix.ufl
import ufl

from ..interface import riemann
from .boundary import BOUNDARY_KINDS as TABLE
from .boundary import boundary_flux
from .elastodynamics import MaterialFields, compliance, facet_side

__all__ = [
    "BOUNDARY_KINDS",
    "SpacetimeSpaces",
    "front_term",
    "kind_params",
    "load_data_term",
    "self_kinds",
    "slip_flux",
    "slip_terms",
    "spacetime_forms",
    "split_state",
    "vertical_neighbour_term",
    "vertical_self_term",
    "volume_term",
]

NCOMP = 5
# constants: rho, lambda, mu (this side), rho, lambda, mu (the other side), friction k, and the
# sign s of the slip direction e_tau = s (-n_y, n_x) (interface slip only)
NCONST = 8
# The built-in boundary kinds whose flux depends on the trace only (no data): their self term;
# the trace part of every built-in kind is one of them (BoundaryKind.self_kind). Kinds
# registered later add theirs (self_kinds()).
BOUNDARY_KINDS = tuple(sorted({k.self_kind for k in TABLE.values()}))


def self_kinds() -> tuple[str, ...]:
    """Every registered kind's self kind (the built-ins' first, as in ``BOUNDARY_KINDS``)."""
    extra = sorted({k.self_kind for k in TABLE.values()} - set(BOUNDARY_KINDS))
    return (*BOUNDARY_KINDS, *extra)


def kind_params(sp: SpacetimeSpaces, kind: str) -> tuple[Any, ...]:
    """A self kind's parameters in the material constant's neighbour entries c[3], c[4], ...

    On a boundary facet there is no neighbour, so those entries carry the kind's parameters
    (the solver fills them per facet).
    """
    return tuple(sp.c[3 + i] for i in range(len(TABLE[kind].params)))


class SpacetimeSpaces:
    """The single-tetrahedron domain, the DG P_p state space and the material constant."""

    def __init__(self, degree: int, data_degree: int | None = None) -> None:
        self.degree = degree
        self.domain = ufl.Mesh(basix.ufl.element("Lagrange", "tetrahedron", 1, shape=(3,)))
        self.V = ufl.FunctionSpace(
            self.domain, basix.ufl.element("DG", "tetrahedron", degree, shape=(NCOMP,)))
        dd = degree + 1 if data_degree is None else data_degree
        # exterior data (exact solutions at the boundary) interpolated one degree higher
        self.G = ufl.FunctionSpace(
            self.domain, basix.ufl.element("DG", "tetrahedron", dd, shape=(NCOMP,)))
        self.c = ufl.Constant(self.domain, shape=(NCONST,))

    def material(self, side: str = "+") -> MaterialFields:
        """Material of this tetrahedron ('+') or of the neighbour across a facet ('-')."""
        o = 0 if side == "+" else 3
        return MaterialFields(rho=self.c[o], lam=self.c[o + 1], mu=self.c[o + 2])


def split_state(U: Any) -> tuple[Any, Any]:
    """Velocity vector and symmetric stress tensor of a 5-vector (v_x, v_y, s_xx, s_yy, s_xy)."""
    return (ufl.as_vector([U[0], U[1]]),
            ufl.as_matrix([[U[2], U[4]], [U[4], U[3]]]))


def _space_time_grad(U: Any) -> tuple[Any, Any, Any, Any]:
    """grad_x v, div_x sigma, v_t and sigma_t of a state on the spacetime tetrahedron."""
    g = ufl.grad(U)  # (5, 3): columns x, y, t
    grad_v = ufl.as_matrix([[g[0, 0], g[0, 1]], [g[1, 0], g[1, 1]]])
    div_s = ufl.as_vector([g[2, 0] + g[4, 1], g[4, 0] + g[3, 1]])
    v_t = ufl.as_vector([g[0, 2], g[1, 2]])
    s_t = ufl.as_matrix([[g[2, 2], g[4, 2]], [g[4, 2], g[3, 2]]])
    return grad_v, div_s, v_t, s_t


def volume_term(U: Any, W: Any, mat: MaterialFields) -> Any:
    """W.(A0 U_t + A_i U_{x_i}): w.(rho v_t - div sigma) + tau:(C^-1 sigma_t - sym grad v)."""
    w, tau = split_state(W)
    grad_v, div_s, v_t, s_t = _space_time_grad(U)
    return (ufl.inner(mat.rho * v_t - div_s, w)
            + ufl.inner(compliance(s_t, mat.lam, mat.mu) - ufl.sym(grad_v), tau))


def front_term(U: Any, W: Any, mat: MaterialFields, N: Any) -> Any:
    """W.F_N(U) = n_t (rho v.w + tau:C^-1 sigma) - w.(sigma n_x) - (tau n_x).v."""
    v, sigma = split_state(U)
    w, tau = split_state(W)
    n_x = ufl.as_vector([N[0], N[1]])
    return (N[2] * (mat.rho * ufl.inner(v, w) + ufl.inner(compliance(sigma, mat.lam, mat.mu),
                                                          tau))
            - ufl.inner(ufl.dot(sigma, n_x), w) - ufl.inner(ufl.dot(tau, n_x), v))


def _vertical_normal(N: Any) -> Any:
    # n_t = 0 on a vertical facet, so (n_x, n_y) is already the unit spatial normal
    return ufl.as_vector([N[0], N[1]])


def vertical_self_term(U: Any, W: Any, mat: MaterialFields, mat_m: MaterialFields, N: Any,
                       kind: str = "bonded", params: tuple[Any, ...] = ()) -> Any:
    """W.(F^ - F_n(U)) for the tetrahedron's own trace U on a vertical facet.

    ``kind``: "bonded" (an interior facet; the neighbour's part is
    :func:`vertical_neighbour_term`), or a registered boundary kind whose flux at zero data
    is its own (a self kind, :func:`self_kinds`), with its ``params`` (:func:`kind_params`).
    Exterior-state ("exact") boundaries are "bonded" to the data, whose part is the
    neighbour term.
    """
    n = _vertical_normal(N)
    v, sigma = split_state(U)
    w, tau = split_state(W)
    s = ufl.dot(sigma, n)
    zero = ufl.as_vector([0.0, 0.0])
    if kind == "bonded":
        F = riemann.bonded(mat.side(s, v), mat_m.side(zero, zero), n)
    elif kind in self_kinds():  # the boundary table's flux at zero data
        F = boundary_flux(kind, s, v, mat.Z1, mat.Z2, n, None, params)
    else:
        raise ValueError(f"vertical facet kind {kind!r}: use 'bonded' or one of "
                         f"{', '.join(self_kinds())}")
    # F^ - F_n(U) is minus the semi-discrete facet integrand (flux minus trace)
    return -facet_side(F.s, s, F.v_plus, v, w, ufl.dot(tau, n))


def vertical_neighbour_term(Um: Any, W: Any, mat: MaterialFields, mat_m: MaterialFields,
                            N: Any) -> Any:
    """W.F^(0, U_-): the part of the bonded flux from the neighbour's (or data's) trace U_-."""
    n = _vertical_normal(N)
    v_m, sigma_m = split_state(Um)
    w, tau = split_state(W)
    zero = ufl.as_vector([0.0, 0.0])
    F = riemann.bonded(mat.side(zero, zero), mat_m.side(ufl.dot(sigma_m, n), v_m), n)
    return -facet_side(F.s, zero, F.v_plus, zero, w, ufl.dot(tau, n))


def load_data_term(G: Any, W: Any, mat: MaterialFields, N: Any, kind: str) -> Any:
    """The data part of a prescribed traction S or velocity V (in G's first two components).

    Traction: t* = S, v* = v + (S - s)/Z per component; velocity: t* = s + Z (V - v), v* = V;
    both affine, so flux = self part (U; "free" or "clamped") + this part (S or V alone).
    """
    n = _vertical_normal(N)
    w, tau = split_state(W)
    zero = ufl.as_vector([0.0, 0.0])
    data = ufl.as_vector([G[0], G[1]])
    F = boundary_flux(kind, zero, zero, mat.Z1, mat.Z2, n, data)
    return -facet_side(F.s, zero, F.v_plus, zero, w, ufl.dot(tau, n))


def slip_flux(p: riemann.Side, m: riemann.Side, n: Any, k: Any, sign: Any) -> riemann.FacetFlux:
    """Slip of MODEL.md (7) for a given slip direction, in contact (linear in the traces).

    ``sign``: the sign of the bonded tangential traction along (-n_y, n_x), as the mode
    iteration decides it; in contact (s_B,1 < 0) with that sign this equals
    :func:`~fenics_rockfrac.interface.riemann.slip` (checked in tests).
    """
    B = riemann.bonded(p, m, n)
    sB_n = ufl.dot(B.s, n)
    e_tau = sign * ufl.as_vector([-n[1], n[0]])
    S = sB_n * n - k * sB_n * e_tau
    return riemann.separation(p, m, S, n)


def slip_terms(U: Any, Um: Any, W: Any, mat: MaterialFields, mat_m: MaterialFields, N: Any,
               k: Any, sign: Any) -> tuple[Any, Any]:
    """Self (trial U) and neighbour (trial Um) parts of W.(F^ - F_n(U)) for contact-slip."""
    n = _vertical_normal(N)
    w, tau = split_state(W)
    zero = ufl.as_vector([0.0, 0.0])
    v, sigma = split_state(U)
    s = ufl.dot(sigma, n)
    F = slip_flux(mat.side(s, v), mat_m.side(zero, zero), n, k, sign)
    own = -facet_side(F.s, s, F.v_plus, v, w, ufl.dot(tau, n))
    v_m, sigma_m = split_state(Um)
    Fm = slip_flux(mat.side(zero, zero), mat_m.side(ufl.dot(sigma_m, n), v_m), n, k, sign)
    other = -facet_side(Fm.s, zero, Fm.v_plus, zero, w, ufl.dot(tau, n))
    return own, other


def spacetime_forms(degree: int) -> dict[str, ufl.Form]:
    """Every element form of the aSDG solver for spacetime degree ``degree``.

    Returns:
        name -> bilinear form: "volume" (cell), "front" (exterior facet, W.F_N(U)),
        "vertical:bonded", "vertical:<self kind>" for every self kind (:func:`self_kinds`:
        free, absorbing, symmetry, clamped and those of registered kinds; exterior facet,
        own trace), "vertical:neighbour" (trial: the neighbour's state in
        this tetrahedron's basis), "vertical:data" (trial: exterior data in DG P_{p+1}),
        "vertical:traction-data" and "vertical:velocity-data" (trial: a prescribed traction or
        velocity in DG P_{p+1}, first two components),
        "interface:slip" and "interface:slip-neighbour" (contact-slip, own and neighbour).
    """
    sp = SpacetimeSpaces(degree)
    U, W = ufl.TrialFunction(sp.V), ufl.TestFunction(sp.V)
    G = ufl.TrialFunction(sp.G)
    N = ufl.FacetNormal(sp.domain)
    mat, mat_m = sp.material("+"), sp.material("-")
    q = 2 * degree
    dx = ufl.Measure("dx", sp.domain, metadata={"quadrature_degree": q})
    ds = ufl.Measure("ds", sp.domain, metadata={"quadrature_degree": q})
    out = {"volume": volume_term(U, W, mat) * dx, "front": front_term(U, W, mat, N) * ds}
    out["vertical:bonded"] = vertical_self_term(U, W, mat, mat_m, N) * ds
    for kind in self_kinds():
        out[f"vertical:{kind}"] = vertical_self_term(U, W, mat, mat_m, N, kind,
                                                     kind_params(sp, kind)) * ds
    out["vertical:neighbour"] = vertical_neighbour_term(U, W, mat, mat_m, N) * ds
    own, other = slip_terms(U, U, W, mat, mat_m, N, sp.c[6], sp.c[7])
    out["interface:slip"], out["interface:slip-neighbour"] = own * ds, other * ds
    dsd = ufl.Measure("ds", sp.domain, metadata={"quadrature_degree": 2 * degree + 1})
    out["vertical:data"] = vertical_neighbour_term(G, W, mat, mat, N) * dsd
    for kind in ("traction", "velocity"):
        out[f"vertical:{kind}-data"] = load_data_term(G, W, mat, N, kind) * dsd
    return out
