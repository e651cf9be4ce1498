"""Terms a user adds to the semi-discrete DG form from Python, and how their energy is booked.

The right-hand side of ``M dq/dt = R(t, q)`` is a named sum of terms (volume, fluxes, boundary
parts, sources, interfaces; see :mod:`fenics_rockfrac.forms.elastodynamics`). A
:class:`Term` adds one more: a function of a :class:`FormContext` (the state's velocity and
stress, the test functions, the material, measures, time, coordinates) returning a UFL
linear form in the tests ``(w, tau)``. Its power, the form with the tests replaced by the state
(``w -> v``, ``tau -> sigma``; with the energy-weighted mass this is exactly its contribution
to dE/dt), is integrated with the time scheme's own weights, and ``energy`` says where it goes:

- ``"work"``: energy supplied from outside (a body force, a prescribed load): booked in
  ``energies.work``, so the health check's bound (energy <= initial + work) follows it;
- ``"dissipation"``: energy taken out (damping): booked in ``energies.dissipated`` (it is part
  of it automatically) and reported alone as ``energies.terms[name]``.

A user flux replaces the bonded Riemann flux on interior facets: pass
``interior_flux(s_p, s_m, v_p, v_m, mat, n) -> FacetFlux`` (see
:func:`~fenics_rockfrac.forms.elastodynamics.bonded_flux`); a non-dissipative flux shows in
``energies.dissipated`` and an unstable one stops the run at the health check.

Example (a body force g per unit mass and mass-proportional damping c)::

    from .user import Extensions, Term
    import ufl

    gravity = Term("gravity", lambda c: c.mat.rho * ufl.dot(ufl.as_vector([0.0, -9.81]), c.w)
                   * c.dx, energy="work")
    damping = Term("damping", lambda c: -0.5 * c.mat.rho * ufl.dot(c.v, c.w) * c.dx,
                   energy="dissipation")
    run_scene(scene, out, extensions=Extensions(terms=(gravity, damping)))
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import ufl

__all__ = ["ENERGY_KINDS", "Extensions", "FormContext", "Term", "term_power"]

ENERGY_KINDS = ("work", "dissipation")


@dataclass(frozen=True)
class FormContext:
    """What a term builder sees.

    Attributes:
        v, sigma: Velocity and stress of the state (UFL, from ``ufl.split``).
        w, tau: The test functions of v and sigma.
        mat: Material coefficients (``rho``, ``lam``, ``mu``, ``Z1``, ``Z2``).
        n: ``ufl.FacetNormal``.
        x: ``ufl.SpatialCoordinate``.
        t: The time (a ``fem.Constant``, updated at every stage).
        dx, ds, dS: Measures with the scheme's quadrature degree (ds: every exterior facet).
        mesh: The DOLFINx mesh.
        degree: The polynomial degree p.
        test: The mixed test function (w, tau are its split).
        state: The mixed state Function (v, sigma are its split).
    """

    v: Any
    sigma: Any
    w: Any
    tau: Any
    mat: Any
    n: Any
    x: Any
    t: Any
    dx: Any
    ds: Any
    dS: Any
    mesh: Any
    degree: int
    test: Any = None
    state: Any = None


@dataclass(frozen=True)
class Term:
    """A user term of the right-hand side.

    Attributes:
        name: Shown in ``summary.json`` (model) as ``user:<name>``.
        form: ``form(ctx) -> UFL linear form`` in ``(ctx.w, ctx.tau)``.
        energy: ``"work"`` or ``"dissipation"`` (see the module docstring).
    """

    name: str
    form: Callable[[FormContext], Any]
    energy: str = "work"

    def __post_init__(self) -> None:
        if self.energy not in ENERGY_KINDS:
            raise ValueError(f"Term {self.name!r}: energy = {self.energy!r}; allowed one of "
                             + ", ".join(repr(e) for e in ENERGY_KINDS))
        if not callable(self.form):
            raise TypeError(f"Term {self.name!r}: form must be callable (ctx -> UFL form)")


@dataclass(frozen=True)
class Extensions:
    """User additions to the DG form.

    Attributes:
        terms: Extra terms of the right-hand side.
        interior_flux: A flux in place of the bonded Riemann flux on interior facets (the
            compiled bulk kernel is then not used: every term is assembled by DOLFINx).
    """

    terms: tuple[Term, ...] = ()
    interior_flux: Callable[..., Any] | None = None

    def __bool__(self) -> bool:
        return bool(self.terms) or self.interior_flux is not None


def term_power(form: Any, ctx: FormContext) -> Any:
    """The term's power: the linear form with the tests replaced by the state."""
    return ufl.replace(form, {ctx.test: ctx.state})
