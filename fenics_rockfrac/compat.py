"""Thin wrappers where DOLFINx, basix and petsc4py type stubs and the code disagree.

Each call is what the libraries do at run time; the wrappers only give mypy one place to be
told so (and one place to change if a version changes a signature).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["assemble_into", "ksp", "quadrature", "set_constant"]


def assemble_into(b: np.ndarray, form: Any) -> None:
    """Add the assembled linear form into the array b (``fem.assemble_vector(b, L)``)."""
    from dolfinx import fem

    fem.assemble_vector(b, form)  # type: ignore[call-overload, arg-type, unused-ignore]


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
