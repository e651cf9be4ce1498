"""FFCx-compiled spacetime element kernels, called over many tetrahedra from a small C loop.

The forms of :mod:`fenics_rockfrac.forms.spacetime` are compiled once per degree by FFCx
(``dolfinx.jit.ffcx_jit``, cached on disk). Their ``tabulate_tensor_float64`` pointers are
handed to ``tabulate_many``, a C loop compiled through cffi (cached like
:mod:`fenics_rockfrac.kernels._cbulk`), which fills a stack of element matrices for arrays of
tetrahedron coordinates, constants and local facet indices.
"""

from __future__ import annotations

import functools
import hashlib
import sys
from typing import Any

import numpy as np

from fenics_rockfrac.forms.spacetime import NCONST
from fenics_rockfrac.kernels._cbulk import compile_cached

__all__ = ["ElementKernels", "tabulate_reference"]

# the loop's declaration, written once: cffi's cdef reads it and the source starts with it (the
# compiler checks the definition against it)
_LOOP_CDEF = """
void tabulate_many(uintptr_t fn, int n, int size, double *A, const double *coords,
                   const double *consts, int nconst, const int *facet);
"""
_LOOP_SRC = "#include <stdint.h>\n#include <string.h>\n" + _LOOP_CDEF + r"""
typedef void (*tabulate_t)(double *, const double *, const double *, const double *,
                           const int *, const uint8_t *, void *);

/* A[e] = kernel(coords[e], constants[e], facet[e]) for e < n; A[e] is rows x cols. */
void tabulate_many(uintptr_t fn, int n, int size, double *A, const double *coords,
                   const double *consts, int nconst, const int *facet)
{
  tabulate_t f = (tabulate_t)fn;
  uint8_t perm[2] = {0, 0};
  for (int e = 0; e < n; ++e)
  {
    double *Ae = A + (size_t)e * size;
    memset(Ae, 0, sizeof(double) * (size_t)size);
    f(Ae, NULL, consts + (size_t)e * nconst, coords + (size_t)e * 12,
      facet ? facet + e : NULL, perm, NULL);
  }
}
"""
_loop: Any = None
_compiled: dict[int, Any] = {}


def _loop_module() -> Any:
    global _loop
    if _loop is not None:
        return _loop
    tag = hashlib.sha256((_LOOP_SRC + _LOOP_CDEF + sys.version).encode()).hexdigest()[:16]
    mod = compile_cached(f"_rockfrac_asdg_loop_{tag}", _LOOP_CDEF, _LOOP_SRC,
                         ["-O2", "-std=c99"])
    _loop = mod
    return mod


class ElementKernels:
    """The compiled element forms of one spacetime degree.

    Args:
        degree: Spacetime polynomial degree p.
    """

    def __init__(self, degree: int) -> None:
        from fenics_rockfrac.forms.spacetime import spacetime_forms

        self.degree = degree
        if degree in _compiled:
            self._fns, self._keep = _compiled[degree]
        else:
            self._fns = {}
            self._keep = []
            for name, form in spacetime_forms(degree).items():
                self._compile(name, form)
            _compiled[degree] = (self._fns, self._keep)
        self.nn = (degree + 1) * (degree + 2) * (degree + 3) // 6
        self.nn_data = (degree + 2) * (degree + 3) * (degree + 4) // 6
        self.nd = 5 * self.nn
        self.loop = _loop_module()

    def _compile(self, name: str, form: Any) -> None:
        from dolfinx.jit import ffcx_jit
        from mpi4py import MPI

        compiled, module, _ = ffcx_jit(MPI.COMM_SELF, form, form_compiler_options={
            "scalar_type": np.float64})
        integral = compiled.form_integrals[0]
        ptr = module.ffi.cast("uintptr_t", integral.tabulate_tensor_float64)
        self._fns[name] = int(ptr)
        self._keep.append((compiled, module))

    def tabulate(self, name: str, coords: np.ndarray, consts: np.ndarray,
                 facet: np.ndarray | None = None) -> np.ndarray:
        """Element matrices of form ``name`` for n tetrahedra.

        Args:
            name: A key of :func:`fenics_rockfrac.forms.spacetime.spacetime_forms`.
            coords: (n, 4, 3) vertex coordinates (x, y, t).
            consts: (n, 8) constants (rho, lambda, mu, rho_-, lambda_-, mu_-, k, slip sign).
            facet: (n,) local facet index (facet integrals).

        Returns:
            (n, rows, cols) matrices (rows: test dofs, node-major, 5 components per node).
        """
        if name not in self._fns:  # a boundary kind registered after this degree compiled
            from fenics_rockfrac.forms.spacetime import spacetime_forms

            self._compile(name, spacetime_forms(self.degree)[name])
        n = coords.shape[0]
        cols = 5 * self.nn_data if name.endswith("data") else self.nd
        out = np.empty((n, self.nd, cols))
        if n == 0:
            return out
        ffi, lib = self.loop.ffi, self.loop.lib
        c = np.ascontiguousarray(coords, dtype=float)
        k = np.ascontiguousarray(consts, dtype=float)
        if k.shape != (n, NCONST):
            raise ValueError(f"constants of shape {k.shape}: expected ({n}, {NCONST})")
        f = None if facet is None else np.ascontiguousarray(facet, dtype=np.int32)
        lib.tabulate_many(self._fns[name], n, self.nd * cols, ffi.from_buffer("double *", out),
                          ffi.from_buffer("double *", c), ffi.from_buffer("double *", k), NCONST,
                          ffi.NULL if f is None else ffi.from_buffer("int *", f))
        return out


@functools.cache
def _basix_element(cell: str, degree: int) -> Any:
    import basix.ufl

    return basix.ufl.element("DG", cell, degree).basix_element


def tabulate_reference(cell: str, degree: int, points: np.ndarray) -> np.ndarray:
    """Scalar DG P_p Lagrange basis (basix default variant, as in the forms) at reference points.

    Returns:
        (npoints, nbasis).
    """
    el = _basix_element(cell, degree)
    return el.tabulate(0, np.asarray(points, dtype=float))[0, :, :, 0]


def reference_points(cell: str, degree: int) -> np.ndarray:
    """The Lagrange nodes of scalar DG P_p on the reference cell (dof order)."""
    return np.asarray(_basix_element(cell, degree).points)
