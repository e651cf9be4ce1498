"""fenics_rockfrac: dynamic fracture in rock on FEniCSx (DOLFINx 0.11).

DG velocity-stress elastodynamics whose facet fluxes are exact Riemann solutions. Import this
package before ``dolfinx``: it imports ``dolfinx_solver`` first where that module exists (the
PyPI wheel), which orders MPI initialisation correctly.
"""

from __future__ import annotations

import os

# Explicit DG stages are memory-bound batched small matmuls: BLAS threads only contend with
# MPI ranks and pytest workers. Effective only if numpy was not imported before this package.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

try:  # the PyPI wheel's MPI/PETSc bootstrap; absent where dolfinx comes from conda or apt
    import dolfinx_solver  # noqa: F401
except ImportError:  # pragma: no cover
    pass

from fenics_rockfrac.material import Material, MaterialError

__version__ = "0.1.0"
__all__ = ["Material", "MaterialError", "__version__"]
