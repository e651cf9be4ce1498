"""Thin wrappers where DOLFINx, basix and petsc4py type stubs and the code disagree.

Each call is what the libraries do at run time; the wrappers only give mypy one place to be
told so (and one place to change if a version changes a signature).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["assemble_into", "form_on_entities", "ksp", "quadrature", "set_constant"]


def assemble_into(b: np.ndarray, form: Any) -> None:
    """Add the assembled linear form into the array b (``fem.assemble_vector(b, L)``)."""
    from dolfinx import fem

    fem.assemble_vector(b, form)  # type: ignore[call-overload, arg-type, unused-ignore]


def form_on_entities(compiled: Any, ufl_form: Any, subdomains: dict[Any, list[tuple[int, Any]]],
                     entity_maps: list[Any] | None = None) -> Any:
    """``compiled`` (a ``fem.Form`` of ``ufl_form``) on other integration entities.

    The kernels, coefficients and constants are those of ``compiled`` (no JIT, no form
    signature: what ``fem.form`` spends its time on); ``subdomains`` maps each integral type
    to (subdomain id, integration entities) pairs, as ``fem.form`` would have computed them
    from the measure's subdomain data. Integrals whose id is missing integrate nothing.
    """
    from dolfinx import fem
    from dolfinx.fem.forms import form_cpp_class

    ufcx = compiled.ufcx_form
    V = [arg.ufl_function_space()._cpp_object for arg in ufl_form.arguments()]
    coeffs = ufl_form.coefficients()
    w = [coeffs[ufcx.original_coefficient_positions[i]]._cpp_object
         for i in range(ufcx.num_coefficients)]
    c = [k._cpp_object for k in ufl_form.constants()]
    sd = {t: sorted(((int(i), np.ascontiguousarray(e, dtype=np.int32)) for i, e in v),
                    key=lambda x: x[0]) for t, v in subdomains.items()}
    module = compiled.module
    f = form_cpp_class(compiled.dtype)(
        [module.ffi.cast("uintptr_t", module.ffi.addressof(ufcx))], V, w, c, sd,
        [m._cpp_object for m in (entity_maps or [])], compiled.mesh)
    return fem.Form(f, ufcx, compiled.code, module)


def set_constant(c: Any, value: float) -> None:
    """Set a scalar ``fem.Constant``."""
    c.value = value


def quadrature(cell: Any, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss points and weights of a basix cell type as NumPy arrays."""
    import basix

    pts, wts = basix.make_quadrature(cell, degree)
    return np.asarray(pts, dtype=float), np.asarray(wts, dtype=float)


def ksp(comm: Any) -> Any:
    """A PETSc KSP on an mpi4py communicator."""
    from petsc4py import PETSc

    return PETSc.KSP().create(comm)
