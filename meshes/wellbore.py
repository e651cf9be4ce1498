"""A disc with a circular bore (an annulus), meshed by gmsh, finer at the bore.

Sides: ``bore`` (the hole's wall, radius r_b) and ``outer`` (radius R). The element size grows
linearly from ``h_bore`` at the wall to ``h`` at the outer boundary. Straight segments inside
the ring (pre-cut interfaces) are embedded as element edges.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from dolfinx import mesh as dmesh
from mpi4py import MPI

from .rectangle import gmsh_mesh

__all__ = ["WELLBORE_SIDES", "wellbore_mesh"]

WELLBORE_SIDES = ("bore", "outer")


def wellbore_mesh(comm: MPI.Comm, origin: Sequence[float], radius: float, outer_radius: float,
                  h: float, h_bore: float,
                  segments: Sequence[Sequence[float]] = ()) -> dmesh.Mesh:
    """Mesh the annulus r_b <= |x - origin| <= R with triangles.

    Args:
        comm: Communicator; the mesh is built on rank 0 and distributed.
        origin: The bore's centre.
        radius: Bore radius r_b.
        outer_radius: Outer radius R > r_b.
        h: Element size at the outer boundary.
        h_bore: Element size at the bore wall (at most h).
        segments: Straight segments [x0, y0, x1, y1] inside the ring (interfaces) that must be
            unions of element edges.

    Returns:
        The distributed mesh, ghosted by shared facets.
    """
    x0, y0 = float(origin[0]), float(origin[1])

    def build(model: Any) -> None:
        occ = model.occ
        outer = occ.addDisk(x0, y0, 0.0, outer_radius, outer_radius)
        hole = occ.addDisk(x0, y0, 0.0, radius, radius)
        ring, _ = occ.cut([(2, outer)], [(2, hole)])
        lines = [(1, occ.addLine(occ.addPoint(a, b, 0), occ.addPoint(c, d, 0)))
                 for a, b, c, d in segments]
        if lines:
            occ.fragment(ring, lines)
        f = model.mesh.field.add("MathEval")
        slope = (h - h_bore) / (outer_radius - radius)
        model.mesh.field.setString(  # repr and brackets: gmsh's parser takes no "+ -1e-05"
            f, "F", f"{h_bore!r} + ({slope!r}) * (Sqrt((x - ({x0!r}))^2 + (y - ({y0!r}))^2) - "
            f"{radius!r})")
        model.mesh.field.setAsBackgroundMesh(f)

    return gmsh_mesh(comm, "wellbore", build, {"MeshSizeFromCurvature": 0})
