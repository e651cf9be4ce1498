"""gmsh (and structured) mesh builders for the scene geometries."""

from fenics_rockfrac.meshes.rectangle import SIDES, rectangle_mesh
from fenics_rockfrac.meshes.wellbore import WELLBORE_SIDES, wellbore_mesh

__all__ = ["SIDES", "WELLBORE_SIDES", "rectangle_mesh", "wellbore_mesh"]
