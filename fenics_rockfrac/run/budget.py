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
changes it. The refusal names the key that makes the mesh too fine: ``geometry.h_bore`` for a
wellbore whose mesh would fit with the bore's cells as large as the outer ones,
``geometry.outer_radius`` when the outer radius taken from t_end (0) is what does not fit (a
ring 100 cells wide would), else ``geometry.h``.

The number of steps is estimated the same way (:func:`estimate_steps`): t_end over the step
the method would take on cells of the smallest size the scene asks for (inscribed diameter
about 0.5 of the gmsh size, h / grading where graded, exact for structured meshes) and the
fastest wave of its materials; aSDG counts tent layers (each vertex pitched once). A run
estimated above ``--max-steps`` (default :data:`DEFAULT_MAX_STEPS`, far beyond any run
that ends: 1e9 steps of even the smallest mesh take days) is refused before meshing, naming
t_end, the step and the keys behind it, and the pipeline counts the planned steps again once
the mesh is built (:func:`check_planned_steps`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from fenics_rockfrac.errors import SceneError

if TYPE_CHECKING:
    from fenics_rockfrac.scene.schema import MaterialRegion, MaterialSpec, Scene

__all__ = ["DEFAULT_MAX_STEPS", "GMSH_FACTOR", "available_memory", "bytes_per_cell",
           "check_cell_budget", "check_planned_steps", "check_steps", "default_max_cells",
           "estimate_cells", "estimate_steps", "smallest_cell"]

GMSH_FACTOR = 2.3
DEFAULT_MAX_STEPS = 10**9
BYTES_PER_BASIS = 1050.0  # peak bytes per cell and scalar basis function (measured, see above)


def estimate_cells(scene: Scene, h_bore: float | None = None, outer: float | None = None) -> int:
    """The number of triangles the scene's mesh will have (before meshing).

    ``h_bore``, ``outer``: a wellbore's size at the bore and outer radius in place of the
    scene's.
    """
    g = scene.geometry
    if g.kind == "wellbore":
        from fenics_rockfrac.domain import outer_radius

        hb = h_bore if h_bore is not None else (g.h_bore or g.h)
        R = outer if outer is not None else outer_radius(scene)
        return int(math.ceil(_annulus(g.radius, R, hb, g.h)))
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


def check_cell_budget(scene: Scene, max_cells: int | None = None) -> int:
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
    key, value, fix = _finest_key(scene, limit)
    raise SceneError(f"{key} = {value}: the mesh would have about {n:.3g} cells, needing "
                     f"about {_size(need)} of memory (degree {deg}); the limit is {limit} "
                     f"cells ({why}); {fix} or pass --max-cells N")


def _finest_key(scene: Scene, limit: int) -> tuple[str, str, str]:
    """The key that makes the mesh exceed ``limit`` cells: (key, its value as shown, fix)."""
    g = scene.geometry
    if g.kind == "wellbore":
        if g.h_bore and g.h_bore < g.h and estimate_cells(scene, h_bore=g.h) <= limit:
            return "geometry.h_bore", f"{g.h_bore:g}", "raise geometry.h_bore"
        ring = g.radius + 100 * g.h  # a ring 100 cells wide
        if not g.outer_radius and estimate_cells(scene, outer=ring) <= limit:
            from fenics_rockfrac.domain import outer_radius

            c, _ = _fastest_wave(scene)
            return "geometry.outer_radius", (f"0 (r_b + c_d t_end + 2 h = {outer_radius(scene):.3g}"
                                             f" m with c_d = {c:.3g} m/s, scene.t_end = "
                                             f"{scene.scene.t_end:g} s)"), \
                "set geometry.outer_radius, shorten scene.t_end"
    return "geometry.h", f"{g.h:g}", "raise geometry.h"


def _fastest_wave(scene: Scene) -> tuple[float, str]:
    """The largest c_d of the scene's materials, and the keys it comes from."""
    from fenics_rockfrac.material import material_from_spec

    ms = scene.material
    best, where = -1.0, ""
    specs: list[tuple[str, MaterialSpec | MaterialRegion]] = [
        ("material", ms), *((f"material.regions[{i}]", r) for i, r in enumerate(ms.regions))]
    for key, m in specs:
        c = material_from_spec(m, ms.plane).c_d
        if c > best:
            moduli = (f"{key}.E = {m.E:g} Pa" if m.E is not None else
                      f"{key}.lam = {m.lam:g} Pa, {key}.mu = {m.mu:g} Pa")
            best, where = c, f"{moduli}, {key}.rho = {m.rho:g} kg/m^3"
    return best, where


def smallest_cell(scene: Scene) -> tuple[float, str]:
    """About the smallest inscribed-circle diameter of the scene's mesh, and the keys behind it.

    gmsh's triangles of size s (0.5 h .. h) have inscribed diameters down to about 0.45 s,
    taken as 0.5 s; where the size is graded, h / grading (0.7-1.2 of it measured); a
    structured mesh's are exact.
    """
    g = scene.geometry
    if g.kind == "wellbore":
        hb = g.h_bore or g.h
        key = f"geometry.h_bore = {g.h_bore:g}" if hb < g.h else f"geometry.h = {g.h:g}"
        return 0.5 * min(hb, g.h), key
    if g.mesh == "structured":
        a = g.width / max(1, math.ceil(g.width / g.h - 1e-9))
        b = g.height / max(1, math.ceil(g.height / g.h - 1e-9))
        if g.diagonal == "crossed":  # four triangles per square, the centre their apex
            half = math.hypot(a, b) / 2
            d = min(a * b / (a + 2 * half), a * b / (b + 2 * half))
        else:
            d = a + b - math.hypot(a, b)
        return d, f"geometry.h = {g.h:g}"
    if g.grading > 1:
        d, key = g.h / g.grading, f"geometry.h = {g.h:g}, geometry.grading = {g.grading:g}"
    else:
        d, key = 0.5 * g.h, f"geometry.h = {g.h:g}"
    if min(g.width, g.height) < d:
        side = "width" if g.width <= g.height else "height"
        return min(g.width, g.height), f"geometry.{side} = {getattr(g, side):g}"
    return d, key


def estimate_steps(scene: Scene) -> tuple[float, float, str]:
    """(steps, step in s, the keys behind the step in words) of the scene's run, before meshing.

    aSDG: the tent layers (t_end over the causal step cfl h / c_d).
    """
    from fenics_rockfrac.dgsystem import stability_limit

    num = scene.numerics
    d, cells = smallest_cell(scene)
    c, wave = _fastest_wave(scene)
    if num.method == "asdg":
        dt = num.cfl * d / c
        why = (f"tent layers of numerics.cfl = {num.cfl:g} times cells of about {d:.3g} m "
               f"({cells}) over the fastest wave c_d = {c:.3g} m/s ({wave})")
        return _ratio(scene.scene.t_end, dt), dt, why
    if num.method == "cg-newmark":
        limit = d / c
    else:
        limit = stability_limit(d, c, int(num.degree), int(num.rk_order))
    why = (f"numerics.cfl = {num.cfl:g} of the limit for cells of about {d:.3g} m ({cells}) "
           f"and the fastest wave c_d = {c:.3g} m/s ({wave})")
    dt = num.cfl * limit
    if num.dt > 0:
        if num.method == "dg-rk" and num.dt > limit:
            why = f"numerics.dt = {num.dt:g} s capped at the stability limit: {why}"
        else:
            dt, why = num.dt, f"numerics.dt = {num.dt:g} s"
    return _ratio(scene.scene.t_end, dt), dt, why


def _ratio(t: float, dt: float) -> float:
    return t / dt if dt > 0 else math.inf


def _step_limit(max_steps: int | None) -> tuple[int, str]:
    if max_steps is None:
        return DEFAULT_MAX_STEPS, "the default; --max-steps N changes it"
    return max_steps, "--max-steps"


def check_steps(scene: Scene, max_steps: int | None = None) -> float:
    """Refuse a scene whose run would take more steps than the limit, before meshing.

    Args:
        scene: The validated scene.
        max_steps: The limit (None: :data:`DEFAULT_MAX_STEPS`).

    Returns:
        The estimated number of steps.

    Raises:
        SceneError: naming t_end, the step and the keys the step comes from.
    """
    n, dt, why = estimate_steps(scene)
    limit, src = _step_limit(max_steps)
    if not n <= limit:  # also catches an overflow to inf
        what = "tent layers" if scene.numerics.method == "asdg" else "steps"
        raise SceneError(f"scene.t_end = {scene.scene.t_end:g} s: the run would take about "
                         f"{n:.3g} {what} of {dt:.3g} s ({why}); the limit is {limit} steps "
                         f"({src})")
    return n


def check_planned_steps(nsteps: int, dt: float, t_end: float,
                        max_steps: int | None = None) -> None:
    """Refuse a run whose step plan on the built mesh exceeds the limit (before stepping)."""
    from fenics_rockfrac.errors import SetupError

    limit, src = _step_limit(max_steps)
    if nsteps > limit:
        raise SetupError(f"scene.t_end = {t_end:g} s: the mesh's smallest cell gives steps of "
                         f"{dt:.3g} s, {nsteps} of them; the limit is {limit} steps ({src})")
