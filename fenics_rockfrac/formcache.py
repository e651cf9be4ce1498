"""Compiled forms reused across the rebuilds of one run (no JIT after the first mesh).

A crack run rebuilds its system at every crack insertion and remesh: a new mesh, new spaces,
new coefficients, the same UFL forms up to them. ``fem.form`` spends most of its time on the
form's signature (hashing the whole expression graph to find the compiled module), which is
the same every time. :class:`FormCache` compiles a form once per structure key and, for the
next form with that key, builds the DOLFINx form from the cached kernels with the new form's
coefficients, constants, arguments and integration domains: what ``fem.form`` would build,
without the signature and the JIT.

The key is the caller's statement that two forms are the same up to their data (the builder's
name and everything that changes its expression: the terms, the interface flags, the
degree); the cache checks it as far as it can cheaply (the integrals' types, subdomain ids and
metadata, the meshes' coordinate elements, the coefficients' and arguments' elements, the
constants' shapes, in their order) and compiles afresh when any differs. Coefficients are
matched by their order in the form (creation order), which the builders keep fixed.
tests/test_formcache.py checks that crack runs with the cache are bitwise the runs without
it, from a gmsh mesh with an interface (whose first rebuild must recompile: the mirror's
meshes have another coordinate element variant) and from one without.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.forms import _ufl_to_dolfinx_domain, form_cpp_class, get_integration_domains

__all__ = ["ENABLED", "FormCache", "on_entities"]

ENABLED = True  # False: every form compiled by fem.form (the reference the tests compare)


def _layout(form: ufl.Form) -> tuple[Any, ...]:
    """What the compiled kernels depend on besides the expression: a cheap check of a key."""
    integrals = tuple((i.integral_type(), i.subdomain_id(), repr(sorted(i.metadata().items())))
                      for i in form.integrals())
    # the kernels check the coordinate element (degree, variant) of the integration mesh: a
    # gmsh mesh and the crack mirror's rebuilt one differ in it
    meshes = [form.ufl_domain(), *(c.ufl_function_space().ufl_domain()
                                   for c in form.coefficients())]
    coords = tuple(sorted({repr(m.ufl_coordinate_element()) for m in meshes if m is not None}))
    return (integrals, coords,
            tuple(repr(c.ufl_element()) for c in form.coefficients()),
            tuple(repr(a.ufl_element()) for a in form.arguments()),
            tuple(c.ufl_shape for c in form.constants()))


def _create(compiled: fem.Form, form: ufl.Form, subdomains: dict[Any, Any],
            entity_maps: list[Any] | None) -> fem.Form:
    """A DOLFINx form from ``compiled``'s kernels and ``form``'s data on ``subdomains``."""
    ufcx, module = compiled.ufcx_form, compiled.module
    assert module is not None and not isinstance(module, list)  # one form, one module
    msh = form.ufl_domain().ufl_cargo()
    V = [a.ufl_function_space()._cpp_object for a in form.arguments()]
    oc = form.coefficients()
    coeffs = [oc[ufcx.original_coefficient_positions[i]]._cpp_object
              for i in range(ufcx.num_coefficients)]
    constants = [c._cpp_object for c in form.constants()]
    maps = [m._cpp_object for m in (entity_maps or [])]
    f = form_cpp_class(compiled.dtype)(
        [module.ffi.cast("uintptr_t", module.ffi.addressof(ufcx))], V, coeffs, constants,
        subdomains, maps, msh)
    return fem.Form(f, ufcx, compiled.code, module)


def _instantiate(compiled: fem.Form, form: ufl.Form, entity_maps: list[Any] | None) -> fem.Form:
    """``compiled``'s kernels with ``form``'s data (as ``fem.form`` builds it, without JIT)."""
    ufcx = compiled.ufcx_form
    sd = form.subdomain_data()
    (domain,) = list(sd.keys())
    ids: dict[str, list[int]] = {t: [] for t in sd.get(domain).keys()}
    offsets = [ufcx.form_integral_offsets[i] for i in range(len(fem.IntegralType) + 1)]
    for i in range(len(offsets) - 1):
        name = fem.IntegralType(i).name
        for j in range(offsets[i], offsets[i + 1]):
            ids[name].append(ufcx.form_integral_ids[j])
    subdomains = {_ufl_to_dolfinx_domain[t]: get_integration_domains(
        _ufl_to_dolfinx_domain[t], data[0], ids[t]) for t, data in sd.get(domain).items()}
    return _create(compiled, form, subdomains, entity_maps)


def on_entities(compiled: fem.Form, form: ufl.Form, subdomains: dict[Any, list[tuple[int, Any]]],
                entity_maps: list[Any] | None = None) -> fem.Form:
    """``compiled`` (a ``fem.Form`` of ``form``) on other integration entities.

    ``subdomains`` maps each integral type to (subdomain id, integration entities) pairs, as
    ``fem.form`` would have computed them from the measure's subdomain data; integrals whose
    id is missing integrate nothing. For a cluster of local time stepping: the forms of every
    interface facet on the cluster's facets, with no compilation.
    """
    sd = {t: sorted(((int(i), np.ascontiguousarray(e, dtype=np.int32)) for i, e in v),
                    key=lambda x: x[0]) for t, v in subdomains.items()}
    return _create(compiled, form, sd, entity_maps)


class FormCache:
    """Compiled forms of one run by structure key (see the module docstring).

    Attributes:
        hits: Forms built from cached kernels.
        misses: Forms compiled (first of their key, or a layout that did not match).
    """

    def __init__(self) -> None:
        self._store: dict[Any, tuple[fem.Form, tuple[Any, ...]]] = {}
        self.hits = 0
        self.misses = 0

    def form(self, key: Any, form: ufl.Form, entity_maps: list[Any] | None = None) -> fem.Form:
        """``fem.form(form, entity_maps=...)``, from the kernels of an earlier form of ``key``."""
        if not ENABLED:
            return fem.form(form, entity_maps=entity_maps)
        layout = _layout(form)
        hit = self._store.get(key)
        if hit is not None and hit[1] == layout:
            self.hits += 1
            return _instantiate(hit[0], form, entity_maps)
        self.misses += 1
        compiled = fem.form(form, entity_maps=entity_maps)
        self._store[key] = (compiled, layout)
        return compiled
