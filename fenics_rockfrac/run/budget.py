"""How many cells a scene's mesh will have, and whether the machine can hold the run.

The estimate is made from the scene alone, before any meshing (meshing a far too fine scene
takes the machine's memory and, inside gmsh, does not stop on Ctrl-C):

- rectangle, unstructured: area / h^2 times :data:`GMSH_FACTOR` (gmsh's Frontal-Delaunay
  triangles of size h fill about 2.3 per h^2; measured 2.33-2.35 on the unit square);
- rectangle, structured: 2 nx ny triangles (4 nx ny with crossed diagonals);
- wellbore: the graded annulus, int_rb^R GMSH_FACTOR 2 pi r / h(r)^2 dr with h(r) growing
  linearly from h_bore at the bore to h at the outer radius.

A run needs about :func:`bytes_per_cell` bytes per cell (peak resident memory of DG-RK runs
with interfaces and field output, measured: 15.4 kB per cell at p = 4, 2.9 kB at p = 1,
about 1.05 kB per basis function). The default limit is the number of cells that fit in
half of the memory available now (``MemAvailable`` of /proc/meminfo); ``--max-cells``
changes it.
"""

from __future__ import annotations

import math
from typing import Any

from fenics_rockfrac.errors import SceneError

__all__ = ["GMSH_FACTOR", "available_memory", "bytes_per_cell", "check_cell_budget",
           "default_max_cells", "estimate_cells"]

GMSH_FACTOR = 2.3
BYTES_PER_BASIS = 1050.0  # peak bytes per cell and scalar basis function (measured, see above)


def estimate_cells(scene: Any) -> int:
    """The number of triangles the scene's mesh will have (before meshing)."""
    g = scene.geometry
    if g.kind == "wellbore":
        from fenics_rockfrac.domain import outer_radius

        return int(math.ceil(_annulus(g.radius, outer_radius(scene), g.h_bore or g.h, g.h)))
    if g.mesh == "structured":
        nx = max(1, math.ceil(g.width / g.h - 1e-9))
        ny = max(1, math.ceil(g.height / g.h - 1e-9))
        return (4 if g.diagonal == "crossed" else 2) * nx * ny
    return int(math.ceil(GMSH_FACTOR * g.width * g.height / g.h ** 2))


def _annulus(rb: float, R: float, hb: float, h: float) -> float:
    """int_rb^R GMSH_FACTOR 2 pi r / (hb + s (r - rb))^2 dr, s = (h - hb) / (R - rb)."""
    s = (h - hb) / (R - rb)
    if abs(s) < 1e-12 * max(h, hb) / (R - rb):
        return GMSH_FACTOR * math.pi * (R * R - rb * rb) / h ** 2
    c = rb - hb / s
    return GMSH_FACTOR * 2 * math.pi / s * (c * (1 / hb - 1 / h) + math.log(h / hb) / s)


def bytes_per_cell(degree: int) -> float:
    """Peak memory per cell of a run of this degree (about 1.05 kB per basis function)."""
    nb = (degree + 1) * (degree + 2) // 2
    return BYTES_PER_BASIS * nb


def available_memory() -> int | None:
    """MemAvailable of /proc/meminfo in bytes (None where there is none)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def default_max_cells(degree: int) -> int | None:
    """The cells that fit in half of the available memory at this degree (None: unknown)."""
    mem = available_memory()
    if mem is None:
        return None
    return int(0.5 * mem / bytes_per_cell(degree))


def _size(b: float) -> str:
    for unit, f in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if b >= f:
            return f"{b / f:.3g} {unit}"
    return f"{b / 1e3:.3g} kB"


def check_cell_budget(scene: Any, max_cells: int | None = None) -> int:
    """Refuse a scene whose mesh would exceed the cell limit, before meshing.

    Args:
        scene: The validated scene.
        max_cells: The limit (None: half of the available memory, :func:`default_max_cells`).

    Returns:
        The estimated number of cells.

    Raises:
        SceneError: naming the estimate, the memory it needs and the limit.
    """
    n = estimate_cells(scene)
    deg = int(scene.numerics.degree)
    need = n * bytes_per_cell(deg)
    limit = max_cells if max_cells is not None else default_max_cells(deg)
    if limit is None or n <= limit:
        return n
    if max_cells is None:
        mem = available_memory() or 0
        why = f"half of the {_size(mem)} of memory available"
    else:
        why = "--max-cells"
    g = scene.geometry
    raise SceneError(f"geometry.h = {g.h:g}: the mesh would have about {n:.3g} cells, needing "
                     f"about {_size(need)} of memory (degree {deg}); the limit is {limit} "
                     f"cells ({why}); raise geometry.h or pass --max-cells N")
