"""Fast paths for the bulk DG operator on affine triangles, each checked against UFL.

``reference``: basix tabulations on the reference triangle; ``geometry``: per-cell Jacobians and
per-facet pairing; ``bulk``: the volume + bonded interior-flux right-hand side, as a NumPy
reference and as a C kernel (cffi), both equal to the UFL-assembled terms to round-off.
"""

from fenics_rockfrac.kernels.bulk import BulkOperator
from fenics_rockfrac.kernels.cellmaps import MeshGeometry
from fenics_rockfrac.kernels.reference import ReferenceOperators

__all__ = ["BulkOperator", "MeshGeometry", "ReferenceOperators"]
