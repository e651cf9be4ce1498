"""gmsh (and structured) mesh builders for the scene geometries."""

from fenics_rockfrac.meshes.rectangle import SIDES, rectangle_mesh

__all__ = ["SIDES", "rectangle_mesh"]
