"""gmsh (and structured) mesh builders for the scene geometries."""

from .rectangle import SIDES, rectangle_mesh
from .wellbore import WELLBORE_SIDES, wellbore_mesh

__all__ = ["SIDES", "WELLBORE_SIDES", "rectangle_mesh", "wellbore_mesh"]
