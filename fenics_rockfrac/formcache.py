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

**Recipes: rebuilds without UFL.** Building the UFL expressions themselves (the Riemann
modes of every interface form, the measures' domain analysis) costs more than the
instantiation the cache saves. A :class:`Recipe` records, for a compiled form, which of the
builder's named data objects (its *roles*: the state, the material and interface fields, the
load constants, the function spaces, the measures' tags, the mesh; :func:`data_roles`) fill
each of its slots. A builder whose forms are all recorded (every object a form refers to is a
role) builds the forms of its next, same-structure system from the recipes and the new
system's roles (:func:`replay`), constructing no UFL at all; the objects it passes are the
ones ``fem.form`` would have read from the UFL form, so the assembled numbers are the same
bits. A role whose element, shape or mesh coordinate element differs from the recorded one
fails the replay, and the builder goes the UFL way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from dolfinx import mesh as dmesh
from dolfinx.fem.forms import _ufl_to_dolfinx_domain, form_cpp_class, get_integration_domains

__all__ = ["ENABLED", "FormCache", "Recipe", "data_roles", "on_entities", "record", "replay"]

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


def _from_objects(compiled: fem.Form, msh: Any, spaces: list[Any], coefficients: list[Any],
                  constants: list[Any], subdomains: dict[Any, Any],
                  entity_maps: list[Any] | None) -> fem.Form:
    """A DOLFINx form from ``compiled``'s kernels and the given (Python) data objects.

    ``coefficients`` in the compiled form's order (``original_coefficient_positions``).
    """
    ufcx, module = compiled.ufcx_form, compiled.module
    assert module is not None and not isinstance(module, list)  # one form, one module
    maps = [m._cpp_object for m in (entity_maps or [])]
    f = form_cpp_class(compiled.dtype)(
        [module.ffi.cast("uintptr_t", module.ffi.addressof(ufcx))],
        [V._cpp_object for V in spaces], [c._cpp_object for c in coefficients],
        [c._cpp_object for c in constants], subdomains, maps, msh)
    return fem.Form(f, ufcx, compiled.code, module)


def _coefficients(compiled: fem.Form, form: ufl.Form) -> list[Any]:
    """``form``'s coefficients in the order of ``compiled``'s kernels."""
    ufcx, oc = compiled.ufcx_form, form.coefficients()
    return [oc[ufcx.original_coefficient_positions[i]] for i in range(ufcx.num_coefficients)]


def _create(compiled: fem.Form, form: ufl.Form, subdomains: dict[Any, Any],
            entity_maps: list[Any] | None) -> fem.Form:
    """A DOLFINx form from ``compiled``'s kernels and ``form``'s data on ``subdomains``."""
    return _from_objects(compiled, form.ufl_domain().ufl_cargo(),
                         [a.ufl_function_space() for a in form.arguments()],
                         _coefficients(compiled, form), list(form.constants()), subdomains,
                         entity_maps)


def _integral_ids(compiled: fem.Form) -> dict[str, list[int]]:
    """The subdomain ids of ``compiled``'s integrals, per UFL integral type name."""
    ufcx = compiled.ufcx_form
    ids: dict[str, list[int]] = {}
    offsets = [ufcx.form_integral_offsets[i] for i in range(len(fem.IntegralType) + 1)]
    for i in range(len(offsets) - 1):
        name = fem.IntegralType(i).name
        for j in range(offsets[i], offsets[i + 1]):
            ids.setdefault(name, []).append(ufcx.form_integral_ids[j])
    return ids


def _instantiate(compiled: fem.Form, form: ufl.Form, entity_maps: list[Any] | None) -> fem.Form:
    """``compiled``'s kernels with ``form``'s data (as ``fem.form`` builds it, without JIT)."""
    sd = form.subdomain_data()
    (domain,) = list(sd.keys())
    ids = _integral_ids(compiled)
    subdomains = {_ufl_to_dolfinx_domain[t]: get_integration_domains(
        _ufl_to_dolfinx_domain[t], data[0], ids.get(t, [])) for t, data in sd.get(domain).items()}
    return _create(compiled, form, subdomains, entity_maps)


# --- recipes: forms from named data objects (module docstring) --------------------------------
_ROLE_TYPES = (fem.Function, fem.Constant, fem.FunctionSpace, dmesh.MeshTags, dmesh.Mesh)


def data_roles(**owners: Any) -> dict[str, Any]:
    """The data objects forms can refer to, by name: ``<owner>.<attribute>``.

    Every attribute of each owner (an object, or a dict) that is a Function, Constant,
    FunctionSpace, MeshTags or Mesh, or a list of (id, entities) pairs (a measure's explicit
    integration entities). Two builders of the same structure give the same names to the
    objects in the same places.
    """
    out: dict[str, Any] = {}
    for prefix, obj in owners.items():
        items = obj.items() if isinstance(obj, dict) else vars(obj).items()
        for name, v in items:
            if isinstance(v, _ROLE_TYPES) or (isinstance(v, list) and v and all(
                    isinstance(e, tuple) and len(e) == 2 for e in v)):
                out[f"{prefix}.{name}"] = v
    return out


def _coordinates(msh: dmesh.Mesh) -> str:
    """The mesh's coordinate element (degree, variant), as the kernels check it."""
    d = msh.ufl_domain()
    assert d is not None
    return repr(d.ufl_coordinate_element())


def _role_layout(obj: Any) -> Any:
    """What a compiled kernel assumes of a data object (its element, shape, mesh's element)."""
    if isinstance(obj, fem.Function | fem.FunctionSpace):
        V = obj.function_space if isinstance(obj, fem.Function) else obj
        return (repr(V.ufl_element()), _coordinates(V.mesh))
    if isinstance(obj, fem.Constant):
        return obj.ufl_shape
    if isinstance(obj, dmesh.Mesh):
        return _coordinates(obj)
    return type(obj).__name__


@dataclass(frozen=True)
class Recipe:
    """Which named data objects fill the slots of a compiled form (see :func:`record`).

    Attributes:
        compiled: The compiled form (its kernels).
        mesh: Role of the integration mesh.
        spaces: Roles of the arguments' function spaces, in order.
        coefficients: Roles of the coefficients, in the kernels' order.
        constants: Roles of the constants, in order.
        subdomains: Per integral type: (its DOLFINx type, role of its tags or None, its ids).
        layout: (role, layout) of every role above, as recorded.
    """

    compiled: fem.Form
    mesh: str
    spaces: tuple[str, ...]
    coefficients: tuple[str, ...]
    constants: tuple[str, ...]
    subdomains: tuple[tuple[Any, str | None, tuple[int, ...]], ...]
    layout: tuple[tuple[str, Any], ...]


def record(compiled: fem.Form, form: ufl.Form, roles: dict[str, Any]) -> Recipe | None:
    """The recipe of ``compiled`` (a ``fem.Form`` of ``form``); None if an object is no role."""
    name = {id(v): k for k, v in roles.items()}
    mesh_of = {id(v.ufl_domain()): k for k, v in roles.items() if isinstance(v, dmesh.Mesh)}

    def role(obj: Any) -> str:
        return name[id(obj)]

    try:
        mesh = mesh_of[id(form.ufl_domain())]
        spaces = tuple(role(a.ufl_function_space()) for a in form.arguments())
        coefficients = tuple(role(c) for c in _coefficients(compiled, form))
        constants = tuple(role(c) for c in form.constants())
        sd = form.subdomain_data()
        (domain,) = list(sd.keys())
        ids = _integral_ids(compiled)
        subdomains = tuple((_ufl_to_dolfinx_domain[t], None if data[0] is None else role(data[0]),
                            tuple(int(i) for i in ids.get(t, [])))
                           for t, data in sd.get(domain).items())
    except KeyError:
        return None
    used = [mesh, *spaces, *coefficients, *constants,
            *(r for _, r, _ in subdomains if r is not None)]
    layout = tuple((r, _role_layout(roles[r])) for r in dict.fromkeys(used))
    return Recipe(compiled, mesh, spaces, coefficients, constants, subdomains, layout)


def replay(recipe: Recipe, roles: dict[str, Any], entity_maps: list[Any] | None = None,
           subdomains: dict[Any, list[tuple[int, Any]]] | None = None) -> fem.Form | None:
    """The recipe's form with the objects of ``roles``; None if a role is missing or differs.

    ``subdomains`` (integral type -> (id, integration entities) pairs) replaces the
    integration entities the tags would give, as in :func:`on_entities` (a cluster's facets).
    """
    try:
        if any(_role_layout(roles[r]) != lay for r, lay in recipe.layout):
            return None
    except KeyError:
        return None
    if subdomains is not None:
        sd = _explicit(subdomains)
    else:
        sd = {t: get_integration_domains(t, None if r is None else roles[r], list(ids))
              for t, r, ids in recipe.subdomains}
    return _from_objects(recipe.compiled, roles[recipe.mesh]._cpp_object,
                         [roles[r] for r in recipe.spaces],
                         [roles[r] for r in recipe.coefficients],
                         [roles[r] for r in recipe.constants], sd, entity_maps)


def _explicit(subdomains: dict[Any, list[tuple[int, Any]]]) -> dict[Any, Any]:
    """Integration entities given per integral type, as the form constructor takes them."""
    return {t: sorted(((int(i), np.ascontiguousarray(e, dtype=np.int32)) for i, e in v),
                      key=lambda x: x[0]) for t, v in subdomains.items()}


def on_entities(compiled: fem.Form, form: ufl.Form, subdomains: dict[Any, list[tuple[int, Any]]],
                entity_maps: list[Any] | None = None) -> fem.Form:
    """``compiled`` (a ``fem.Form`` of ``form``) on other integration entities.

    ``subdomains`` maps each integral type to (subdomain id, integration entities) pairs, as
    ``fem.form`` would have computed them from the measure's subdomain data; integrals whose
    id is missing integrate nothing. For a cluster of local time stepping: the forms of every
    interface facet on the cluster's facets, with no compilation.
    """
    return _create(compiled, form, _explicit(subdomains), entity_maps)


class FormCache:
    """Compiled forms of one run by structure key (see the module docstring).

    Attributes:
        hits: Forms built from cached kernels.
        misses: Forms compiled (first of their key, or a layout that did not match).
        replays: Forms built from recipes (no UFL; counted by the builders).
    """

    def __init__(self) -> None:
        self._store: dict[Any, tuple[fem.Form, tuple[Any, ...]]] = {}
        self._recipes: dict[Any, Any] = {}
        self.hits = 0
        self.misses = 0
        self.replays = 0

    def recipes(self, key: Any) -> Any:
        """What a builder stored under ``key`` with :meth:`keep` (None: nothing, or disabled)."""
        return self._recipes.get(key) if ENABLED else None

    def keep(self, key: Any, value: Any) -> None:
        """Store a builder's recipes (and what else it needs to replay them) under ``key``."""
        if ENABLED:
            self._recipes[key] = value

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
