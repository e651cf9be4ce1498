"""A rectangle with named sides, meshed by gmsh (unstructured) or structured triangles.

Internal lines (``splits_x``, ``splits_y``: material boundaries, later pre-cut interfaces) and
boundary breakpoints (ends of loaded patches) are made conforming, so that every material
boundary and every patch end is a union of element edges.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import dolfinx
import dolfinx.io.gmsh
import numpy as np
from dolfinx import mesh as dmesh
from mpi4py import MPI

from fenics_rockfrac.run.interrupt import keep_handlers

__all__ = ["SIDES", "gmsh_mesh", "rectangle_mesh"]

SIDES = ("left", "right", "bottom", "top")


def gmsh_mesh(comm: MPI.Comm, name: str, build: Callable[[Any], None],
              sizes: dict[str, float]) -> dmesh.Mesh:
    """Mesh a 2D gmsh model built by ``build(model)`` on rank 0 and distribute it.

    The one place for the gmsh session, the meshing options (Frontal-Delaunay, a fixed seed,
    one thread: the same mesh on every run) and the conversion, ghosted by shared facets.
    ``sizes`` are extra ``Mesh.*`` options (element sizes) set after ``build``. Python's
    signal handlers, which ``gmsh.initialize`` resets, are put back at once.
    """
    with keep_handlers() as restore:  # gmsh.initialize resets SIGTERM, SIGPIPE, ... to default
        return _gmsh_mesh(comm, name, build, sizes, restore)


def _gmsh_mesh(comm: MPI.Comm, name: str, build: Callable[[Any], None],
               sizes: dict[str, float], restore: Callable[[], None]) -> dmesh.Mesh:
    import gmsh

    from .fltk_prefs import fltk_prefs_untouched

    was_init = gmsh.isInitialized()
    if not was_init:
        with fltk_prefs_untouched():  # no ~/.fltk, /etc/fltk rewrites, no ~/.gmshrc
            gmsh.initialize(readConfigFiles=False, interruptible=False)
        restore()  # a SIGTERM while meshing is then acted on once gmsh returns
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    model = gmsh.model
    model.add(name)
    try:
        if comm.rank == 0:
            build(model)
            model.occ.synchronize()
            model.addPhysicalGroup(2, [e[1] for e in model.getEntities(2)], tag=1)
            for key, value in sizes.items():
                gmsh.option.setNumber(f"Mesh.{key}", value)
            gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
            gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
            gmsh.option.setNumber("Mesh.Algorithm", 6)
            gmsh.option.setNumber("Mesh.RandomSeed", 1)
            model.mesh.generate(2)
        partitioner = dmesh.create_cell_partitioner(  # type: ignore[call-arg, unused-ignore]
            dmesh.GhostMode.shared_facet, 2)
        data = dolfinx.io.gmsh.model_to_mesh(model, comm, 0, gdim=2, partitioner=partitioner)
    finally:
        model.remove()
        if not was_init:
            gmsh.finalize()
    return data.mesh


def _gmsh_rectangle(comm: MPI.Comm, x0: float, y0: float, W: float, H: float, h: float,
                    splits_x: Sequence[float], splits_y: Sequence[float],
                    breakpoints: Sequence[tuple[float, float]],
                    segments: Sequence[Sequence[float]] = (), grading: float = 1.0,
                    grading_point: Sequence[float] | None = None) -> dmesh.Mesh:
    h_min = h / grading
    gx, gy = grading_point if grading_point is not None else (x0 + W / 2, y0 + H / 2)

    def build(model: Any) -> None:
        occ = model.occ
        rect = occ.addRectangle(x0, y0, 0.0, W, H)
        tools: list[tuple[int, int]] = []
        for c in splits_x:
            a, b = occ.addPoint(c, y0, 0), occ.addPoint(c, y0 + H, 0)
            tools.append((1, occ.addLine(a, b)))
        for c in splits_y:
            a, b = occ.addPoint(x0, c, 0), occ.addPoint(x0 + W, c, 0)
            tools.append((1, occ.addLine(a, b)))
        for px, py in breakpoints:
            tools.append((0, occ.addPoint(px, py, 0)))
        for sx0, sy0, sx1, sy1 in segments:
            a, b = occ.addPoint(sx0, sy0, 0), occ.addPoint(sx1, sy1, 0)
            tools.append((1, occ.addLine(a, b)))
        if tools:
            occ.fragment([(2, rect)], tools)
        if grading > 1:  # size h_min at the point, growing linearly to h over 0.3 max(W, H)
            f = model.mesh.field.add("MathEval")
            r = f"Sqrt((x - ({gx!r}))^2 + (y - ({gy!r}))^2)"  # brackets: no "- -1"
            model.mesh.field.setString(f, "F", f"{h_min!r} + {h - h_min!r} * Min(1, {r} / "
                                       f"{0.3 * max(W, H)!r})")
            model.mesh.field.setAsBackgroundMesh(f)

    sizes = {"MeshSizeMax": h, "MeshSizeMin": 0.5 * h} if grading <= 1 else {
        "MeshSizeMax": h, "MeshSizeMin": h_min}
    return gmsh_mesh(comm, "rectangle", build, sizes)


def rectangle_mesh(comm: MPI.Comm, origin: Sequence[float], width: float, height: float,
                   h: float, kind: str = "unstructured", diagonal: str = "right",
                   splits_x: Sequence[float] = (), splits_y: Sequence[float] = (),
                   breakpoints: Sequence[tuple[float, float]] = (),
                   segments: Sequence[Sequence[float]] = (), grading: float = 1.0,
                   grading_point: Sequence[float] | None = None) -> dmesh.Mesh:
    """Mesh the rectangle [x0, x0+width] x [y0, y0+height] with triangles of size about h.

    Args:
        comm: Communicator; the mesh is built on rank 0 and distributed.
        origin: Lower-left corner (x0, y0).
        width: Extent in x.
        height: Extent in y.
        h: Target element size.
        kind: ``"unstructured"`` (gmsh) or ``"structured"`` (ceil(W/h) x ceil(H/h) squares,
            each cut into triangles).
        diagonal: Diagonal direction of structured meshes.
        splits_x: x-coordinates of vertical lines to conform to.
        splits_y: y-coordinates of horizontal lines to conform to.
        breakpoints: Points on the boundary that must be mesh vertices.
        segments: Straight segments [x0, y0, x1, y1] (interfaces) that must be unions of
            element edges (unstructured: embedded by gmsh; structured: must lie on grid lines,
            which the caller checks).
        grading: Unstructured: ratio of the largest cell size h to the smallest, h / grading
            at ``grading_point`` (default: the centre), the size growing linearly with the
            distance from it up to h at 0.3 max(width, height) (1: uniform).
        grading_point: Where the cells are smallest.

    Returns:
        The distributed mesh, ghosted by shared facets (interior-facet integrals need it).
    """
    x0, y0 = float(origin[0]), float(origin[1])
    if kind == "structured":
        nx = max(1, int(np.ceil(width / h - 1e-9)))
        ny = max(1, int(np.ceil(height / h - 1e-9)))
        for c in splits_x:
            if abs((c - x0) / width * nx - round((c - x0) / width * nx)) > 1e-9:
                raise ValueError(f"geometry.splits_x {c} is not on a grid line of the "
                                 f"structured {nx} x {ny} mesh; use mesh = 'unstructured'")
        for c in splits_y:
            if abs((c - y0) / height * ny - round((c - y0) / height * ny)) > 1e-9:
                raise ValueError(f"geometry.splits_y {c} is not on a grid line of the "
                                 f"structured {nx} x {ny} mesh; use mesh = 'unstructured'")
        diag = {"right": dmesh.DiagonalType.right, "left": dmesh.DiagonalType.left,
                "crossed": dmesh.DiagonalType.crossed}[diagonal]
        return dmesh.create_rectangle(
            comm, [np.array([x0, y0]), np.array([x0 + width, y0 + height])], [nx, ny],
            dmesh.CellType.triangle, diagonal=diag, ghost_mode=dmesh.GhostMode.shared_facet)
    return _gmsh_rectangle(comm, x0, y0, width, height, h, splits_x, splits_y, breakpoints,
                           segments, grading, grading_point)
