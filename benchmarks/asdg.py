"""aSDG benchmarks (issue 7): cost per spacetime element, graded meshes, the study's problem.

``--part cost`` (claim a): cost per spacetime element against mesh size (``--part large``:
p = 1 on structured meshes of 1.6e4 to 1.3e5 triangles, asdg_large.json/png).

A plane P wave with exact data on every side (the ``plane-wave`` verification problem, in
dimensionless units), structured and unstructured meshes of about 1e3 to 1e4 triangles,
spacetime degree p = 1 and 2, safety 0.9. Each run advances the front to t_end = 8 h / c_d
(each vertex is pitched about ten times) with one output at t_end, and records the tents, the
spacetime elements (tetrahedra), the solve time (tent pitching + tabulation + dense solves) and
the error. A linear-cost method has a flat time per element and elements per unit simulated time
proportional to the number of triangles.

``--part graded`` (claim b): the same plane wave on gmsh meshes graded toward the point
(0.3, 0.4) (smallest element 1/50 of the largest, as next to a crack tip): aSDG p = 2 against
DG-RK p = 2 (RK4, one global step set by the smallest element) and DG-slab (2, 2) (implicit,
cfl 2 and 20 of the explicit limit): error and wall time on three meshes (written graded.json,
graded.png).

``--part study`` (claim c): the aSDG rows of the speed-accuracy study (fenics_rockfrac.study:
plane wave and pressure front, the study's mesh sizes), plotted with the study's rows for the
other methods from benchmarks/results/speed_accuracy/study.json (study.json, study.png), so
that the whole study need not be rerun.

``--part kernel`` (issue 14): the compiled tents (asdg/ctents.py) on the graded mesh
(h_max = 0.07, 50:1) and a uniform mesh (h = 0.03), p = 1 and 2, the graded scene's plane
wave to t_end: us per spacetime element (medians of >= 3 repeats) split into tabulation,
assembly and solve (timed inside the C call) and the Python rest (pitching, chunk set-up,
boundary data and energy), the structured solve's flop model against its time, and on the
graded mesh the tent solvers (structured, LAPACK inside the blocks, dense) and the NumPy
reference (kernel.json, kernel.png).

    python benchmarks/asdg.py [--part cost|graded|study|kernel|all] [--quick] [--out DIR]

writes asdg.json and asdg.png (cost). Timing varies on shared machines: each cost number is
the minimum of the repeats, and the JSON keeps all repeats.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core per run, as the solver assumes

import numpy as np

import fenics_rockfrac  # noqa: F401  (MPI bootstrap before dolfinx)
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate

TRIANGLES = [1000, 2000, 4000, 8000]
QUICK = [1000, 4000]


def scene(n_tri: int, degree: int, mesh: str) -> dict:
    h = float(np.sqrt(2.0 / n_tri))  # structured: 2 / h^2 triangles on the unit square
    c_d = float(np.sqrt(1.2))  # E = 1, nu = 0.25, rho = 1: plane strain lambda = mu = 0.4
    t_end = 8 * h / c_d
    return validate({
        "scene": {"name": f"asdg-bench-{mesh}-{n_tri}-p{degree}", "t_end": t_end},
        "geometry": {"h": h, "mesh": mesh},
        "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
        "initial": {"kind": "plane-wave", "wave": "P", "angle": 30.0, "wavelength": 1.0},
        "boundary": [{"side": s, "kind": "exact"} for s in ("left", "right", "bottom", "top")],
        "numerics": {"method": "asdg", "degree": degree, "cfl": 0.9, "dt": t_end},
        "output": {"fields": False, "png": False},
    })


def measure(n_tri: int, degree: int, mesh: str, repeats: int) -> dict:
    runs = []
    for _ in range(repeats):
        res = run_scene(scene(n_tri, degree, mesh), None, progress=False)
        runs.append(res)
    best = min(runs, key=lambda r: r["solve_s"])
    return {"mesh": mesh, "degree": degree, "target_triangles": n_tri, "cells": best["cells"],
            "t_end": best["t_end"], "tents": best["tents"],
            "elements": best["spacetime_elements"],
            "elements_per_unit_time": best["spacetime_elements"] / best["t_end"],
            "solve_s": best["solve_s"], "solve_s_all": [r["solve_s"] for r in runs],
            "us_per_element": best["us_per_element"], "error": best["error_energy_rel"]}


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for k, (mesh, p) in enumerate(sorted({(r["mesh"], r["degree"]) for r in rows})):
        rr = sorted((r for r in rows if r["mesh"] == mesh and r["degree"] == p),
                    key=lambda r: r["cells"])
        n = [r["cells"] for r in rr]
        axes[0].semilogx(n, [r["us_per_element"] for r in rr], "o-", color=f"C{k}",
                         label=f"{mesh}, p = {p}")
        axes[1].loglog([r["elements"] for r in rr], [r["solve_s"] for r in rr], "o-",
                       color=f"C{k}", label=f"{mesh}, p = {p}")
    axes[0].set_xlabel("triangles")
    axes[0].set_ylabel("solve time per spacetime element (us)")
    axes[0].set_ylim(bottom=0)
    axes[1].set_xlabel("spacetime elements")
    axes[1].set_ylabel("solve time (s)")
    e = np.array([min(r["elements"] for r in rows), max(r["elements"] for r in rows)])
    ref = min(r["solve_s"] / r["elements"] for r in rows)
    axes[1].loglog(e, ref * e, "k--", lw=0.8, label="linear")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("aSDG (tent pitching): cost per spacetime element, one core")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def graded_mesh(h_max: float, point: tuple[float, float] = (0.3, 0.4)):
    """Unit square meshed by gmsh, element size h_max / 50 at ``point`` growing to h_max."""
    import dolfinx.io.gmsh
    import gmsh
    from dolfinx import mesh as dmesh
    from mpi4py import MPI

    gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    model = gmsh.model
    model.add("graded")
    occ = model.occ
    rect = occ.addRectangle(0, 0, 0, 1, 1)
    pt = occ.addPoint(point[0], point[1], 0)
    occ.fragment([(2, rect)], [(0, pt)])
    occ.synchronize()
    model.addPhysicalGroup(2, [s[1] for s in model.getEntities(2)], tag=1)
    fd = model.mesh.field.add("Distance")
    model.mesh.field.setNumbers(fd, "PointsList", [pt])
    ft = model.mesh.field.add("Threshold")
    model.mesh.field.setNumber(ft, "InField", fd)
    model.mesh.field.setNumber(ft, "SizeMin", h_max / 50)
    model.mesh.field.setNumber(ft, "SizeMax", h_max)
    model.mesh.field.setNumber(ft, "DistMin", 0.0)
    model.mesh.field.setNumber(ft, "DistMax", 0.3)
    model.mesh.field.setAsBackgroundMesh(ft)
    for opt, val in (("Mesh.MeshSizeExtendFromBoundary", 0), ("Mesh.MeshSizeFromPoints", 0),
                     ("Mesh.MeshSizeFromCurvature", 0), ("Mesh.Algorithm", 6),
                     ("Mesh.RandomSeed", 1)):
        gmsh.option.setNumber(opt, val)
    model.mesh.generate(2)
    part = dmesh.create_cell_partitioner(dmesh.GhostMode.shared_facet, 2)
    msh = dolfinx.io.gmsh.model_to_mesh(model, MPI.COMM_WORLD, 0, gdim=2, partitioner=part).mesh
    gmsh.finalize()
    return msh


def graded_scene(p: int, method: str, cfl: float) -> dict:
    t_end = 0.25
    return validate({
        "scene": {"name": f"graded-{method}", "t_end": t_end},
        "geometry": {"h": 0.1, "mesh": "unstructured"},
        "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
        "initial": {"kind": "plane-wave", "wave": "P", "angle": 30.0, "wavelength": 1.0},
        "boundary": [{"side": s, "kind": "exact"} for s in ("left", "right", "bottom", "top")],
        "numerics": {"method": method, "degree": p, "cfl": cfl, "q": p,
                     "dt": t_end if method == "asdg" else 0.0},
        "output": {"fields": False, "png": False},
    })


def run_graded(msh, label: str, p: int) -> dict:
    import time

    from fenics_rockfrac.diagnostics import ExactError
    from fenics_rockfrac.domain import Domain
    from fenics_rockfrac.methods.registry import method_class
    from fenics_rockfrac.run import StepPlan

    method, cfl = {"aSDG": ("asdg", 0.9), "DG-RK": ("dg-rk", 0.5),
                   "DG-slab cfl 2": ("dg-slab", 2.0), "DG-slab cfl 20": ("dg-slab", 20.0)}[label]
    sc = graded_scene(p, method, cfl)
    t_end = sc.scene.t_end
    w0 = time.perf_counter()
    m = method_class(method)(Domain.from_scene(sc, msh.comm, mesh=msh))
    out = {"method": label, "degree": p, "cells": m.domain.num_cells, "h_min": m.domain.h_min}
    plan = StepPlan(t_end)
    plan.divide(0.0, 0, m.target_dt())
    for i in range(plan.nsteps):
        m.step(plan.time(i), plan.dt)
    if method == "asdg":
        out.update(tents=m.solver.pitcher.tents, elements=m.solver.elements)
    else:
        out.update(steps=plan.nsteps, dt=plan.dt, cell_updates=plan.nsteps * m.domain.num_cells)
    out["wall_s"] = time.perf_counter() - w0
    out["error"] = ExactError(m.views(), sc, m.domain.mat, p)(t_end)
    return out


def part_graded(out: Path, quick: bool) -> None:
    h_maxes = [0.2, 0.1] if quick else [0.2, 0.1, 0.07]
    labels = ["aSDG", "DG-RK", "DG-slab cfl 2", "DG-slab cfl 20"]
    rows = []
    warm = graded_mesh(0.3)
    for lab in labels:  # JIT warm-up, untimed
        run_graded(warm, lab, 2)
    for hm in h_maxes:
        msh = graded_mesh(hm)
        for lab in labels:
            r = run_graded(msh, lab, 2)
            r["h_max"] = hm
            rows.append(r)
            print(f"graded h_max={hm:<5g} {lab:15s} cells {r['cells']:6d} error "
                  f"{r['error']:.3e}  {r['wall_s']:7.2f} s", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "graded.json").write_text(json.dumps({"quick": quick, "rows": rows}, indent=1))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    for k, lab in enumerate(labels):
        rr = [r for r in rows if r["method"] == lab]
        ax.loglog([r["wall_s"] for r in rr], [r["error"] for r in rr], "o-", color=f"C{k}",
                  label=lab)
    ax.set_xlabel("wall time (s), one core")
    ax.set_ylabel("relative energy-norm error at t_end")
    ax.set_title("plane P wave, p = 2, mesh graded 50:1 toward a point")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(out / "graded.png", dpi=110)
    plt.close(fig)


def part_study(out: Path, quick: bool) -> None:
    from mpi4py import MPI

    from fenics_rockfrac.study import METHODS, RUNNERS, sizes_for

    rows = []
    for problem in ("plane-wave", "front"):
        runner = RUNNERS[problem]
        for label, num in METHODS:
            hs = sizes_for(problem, label, quick)
            if "aSDG" not in label or not hs:
                continue
            runner(num, hs[0], MPI.COMM_WORLD)  # JIT warm-up, untimed
            for h in hs:
                r = runner(num, h, MPI.COMM_WORLD)
                r.update({"problem": problem, "method": label, "h": h})
                rows.append(r)
                print(f"study {problem:10s} {label} h={h:<7g} error {r['error']:.3e} "
                      f"{r['wall_s']:.2f} s", flush=True)
    ref = Path("benchmarks/results/speed_accuracy/study.json")
    others = [r for r in json.loads(ref.read_text())["rows"] if "aSDG" not in r["method"]]
    out.mkdir(parents=True, exist_ok=True)
    (out / "study.json").write_text(json.dumps({"quick": quick, "asdg": rows,
                                                "reference": str(ref)}, indent=1))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    labels = [lab for lab, _ in METHODS]
    for ax, problem in zip(axes, ("plane-wave", "front"), strict=True):
        for k, lab in enumerate(labels):
            rr = sorted((r for r in others + rows if r["method"] == lab
                         and r["problem"] == problem), key=lambda r: r["wall_s"])
            if rr:
                ax.loglog([r["wall_s"] for r in rr], [r["error"] for r in rr],
                          "D-" if "aSDG" in lab else "o-", color=f"C{k % 10}", label=lab,
                          lw=2 if "aSDG" in lab else 1)
        ax.axhline(0.01, color="k", lw=0.6, ls=":")
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("relative energy-norm error" if problem == "plane-wave"
                      else "RMS stress error / p")
        ax.set_title(f"{problem}: study rows + aSDG")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    fig.savefig(out / "study.png", dpi=110)
    plt.close(fig)


def part_cost(out: Path, quick: bool, repeats: int, sizes: list[int] | None = None,
              degrees: tuple[int, ...] = (1, 2), meshes: tuple[str, ...] = ("structured",
                                                                          "unstructured"),
              name: str = "asdg") -> None:
    sizes = sizes or (QUICK if quick else TRIANGLES)
    rows = []
    for p in degrees:
        run_scene(scene(1000, p, "structured"), None, progress=False)  # JIT warm-up, untimed
        for mesh in meshes:
            for n in sizes:
                r = measure(n, p, mesh, repeats)
                rows.append(r)
                print(f"p={p} {mesh:12s} cells {r['cells']:6d} tents {r['tents']:7d} elements "
                      f"{r['elements']:8d}  {r['solve_s']:7.2f} s  {r['us_per_element']:6.1f} "
                      f"us/element  error {r['error']:.2e}", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps({"quick": quick, "python": sys.version,
                                                 "rows": rows}, indent=1))
    plot(rows, out / f"{name}.png")


def uniform_scene(p: int, h: float):
    """graded_scene's problem on gmsh's uniform unstructured mesh of size h."""
    from fenics_rockfrac.scene import scene_with

    return scene_with(graded_scene(p, "asdg", 0.9), {"geometry.h": h,
                                                      "geometry.mesh": "unstructured",
                                                      "scene.name": "uniform-asdg"})


def structured_flops(m: int, ring: bool, p: int) -> float:
    """Nominal flops of the compiled tent solve (ctents: ring/chain block LU), no padding.

    Per block but the last: LU (2/3 nd^3), the solve of its right-hand sides [r | U | F]
    (2 nd^2 per column: 1 + nf, ring 1 + 2 nf), and their elimination from the next row
    (2 nf^2 per column; ring: and from the last row); the last block: LU and one solve.
    """
    nn = (p + 1) * (p + 2) * (p + 3) // 6
    nd, nf = 5 * nn, 5 * (p + 1) * (p + 2) // 2
    cols = 1 + (2 if ring else 1) * nf
    step = 2 / 3 * nd**3 + 2 * nd**2 * cols + (2 if ring else 1) * 2 * nf**2 * cols
    return (m - 1) * step + 2 / 3 * nd**3 + 2 * nd**2


def run_kernel(pb, target: float, kernel: str = "c", solver: str = "structured") -> dict:
    """One aSDG run to ``target``: wall time, elements, the C split and the flop model."""
    import time

    from fenics_rockfrac.asdg.solver import ASDGSolver

    s = ASDGSolver(pb, safety=0.9, kernel=kernel)
    s.tent_solver = solver
    pt = s.pitcher
    interior = np.ones(pt.nv, dtype=bool)  # ring tents: no boundary edge at the vertex
    bnd = s.across < 0
    for e in range(3):
        ends = s.cells[bnd[:, e]][:, [(e + 1) % 3, (e + 2) % 3]]
        interior[ends.ravel()] = False
    m = np.diff(pt.patch_ptr)
    flops_v = np.array([structured_flops(int(mm), bool(r), s.p) if mm else 0.0
                        for mm, r in zip(m, interior, strict=True)])
    nd = s.nd
    dense_v = 2 / 3 * (m * nd) ** 3.0
    pitched = np.zeros(pt.nv)
    solve = s.solve

    def counting(batch) -> None:
        np.add.at(pitched, batch.vertices, 1)
        solve(batch)

    s.solve = counting
    t0 = time.perf_counter()
    s.advance(target)
    wall = time.perf_counter() - t0
    n = s.elements
    out = {"elements": n, "tents": s.pitcher.tents, "wall_s": wall,
           "us_per_element": 1e6 * wall / n,
           "flops_per_element": float(pitched @ flops_v) / n,
           "dense_flops_per_element": float(pitched @ dense_v) / n,
           "ring_fraction": float(pitched @ (interior * m)) / n}
    if kernel == "c":
        ks = s.kernel_seconds
        for key, val in ks.items():
            out[f"{key}_us"] = 1e6 * val / n
        out["python_us"] = out["us_per_element"] - sum(1e6 * v / n for v in ks.values())
        out["solve_gflops"] = out["flops_per_element"] / (1e3 * out["solve_us"])
    return out


def part_kernel(out: Path, quick: bool, repeats: int) -> None:
    """Compiled tents: us per element and its split on the graded and a uniform mesh."""
    from mpi4py import MPI

    from fenics_rockfrac.dgspace import DGSpace
    from fenics_rockfrac.domain import Domain

    def space(sc, mesh=None):
        return DGSpace(Domain.from_scene(sc, MPI.COMM_WORLD, mesh=mesh),
                       sc.numerics.degree, "c")

    repeats = max(repeats, 3)
    t_end = graded_scene(1, "asdg", 0.9).scene.t_end
    meshes = {"graded": ("graded h_max = 0.07 (50:1)", lambda p: space(
        graded_scene(p, "asdg", 0.9), graded_mesh(0.07))),
              "uniform": ("uniform h = 0.03", lambda p: space(uniform_scene(p, 0.03)))}
    horizon = 0.4 * t_end if quick else t_end
    rows, variants = [], []
    for mesh, (label, make) in meshes.items():
        for p in (1, 2):
            pb = make(p)
            run_kernel(pb, 0.02)  # JIT and cache warm-up, untimed
            runs = [run_kernel(pb, horizon) for _ in range(repeats)]
            med = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
            row = {"mesh": mesh, "label": label, "degree": p, "cells": pb.domain.num_cells,
                   "h_min": pb.domain.h_min, "t_end": horizon, "repeats": runs, **med,
                   "load_average": os.getloadavg()}
            rows.append(row)
            print(f"{label:28s} p={p} cells {pb.domain.num_cells:5d} "
                  f"elements {row['elements']:7.0f} "
                  f"{row['us_per_element']:6.1f} us/el (tab {row['tabulation_us']:.2f} asm "
                  f"{row['assembly_us']:.2f} solve {row['solve_us']:.2f} python "
                  f"{row['python_us']:.2f}); solve {row['solve_gflops']:.1f} GF/s of "
                  f"{row['flops_per_element'] / 1e3:.0f} kflop/el", flush=True)
            if mesh != "graded":
                continue
            # what pays: the tent solvers, and the NumPy reference, on a shorter horizon
            short = 0.1 * t_end if quick else 0.2 * t_end
            for kernel, solver in (("c", "structured"), ("c", "lapack"), ("c", "dense"),
                                   ("numpy", "structured")):
                reps = [run_kernel(pb, short, kernel, solver)
                        for _ in range(repeats if kernel == "c" else 1 if quick else 3)]
                v = {"mesh": mesh, "degree": p, "kernel": kernel,
                     "solver": solver if kernel == "c" else "numpy (stacked dense LAPACK)",
                     "t_end": short, "us_per_element": float(np.median(
                         [r["us_per_element"] for r in reps])),
                     "us_all": [r["us_per_element"] for r in reps]}
                if kernel == "c":
                    v["solve_us"] = float(np.median([r["solve_us"] for r in reps]))
                variants.append(v)
                print(f"    {kernel:5s} {v['solver']:30s} {v['us_per_element']:7.1f} us/el",
                      flush=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "kernel.json").write_text(json.dumps({
        "command": "python benchmarks/asdg.py --part kernel" + (" --quick" if quick else ""),
        "quick": quick, "python": sys.version, "cpu": _cpu_name(), "rows": rows,
        "variants": variants, "targets_us": {"1": 10.0, "2": 60.0}}, indent=1))
    plot_kernel(rows, variants, out / "kernel.png")


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            return next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):  # pragma: no cover
        return "unknown"


def plot_kernel(rows: list[dict], variants: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), constrained_layout=True)
    ax = axes[0]
    parts = [("tabulation_us", "tabulation (FFCx P0)"), ("assembly_us", "assembly"),
             ("solve_us", "solve + traces"), ("python_us", "Python: pitch, data, energy")]
    labels = [f"{r['mesh']}\np = {r['degree']}" for r in rows]
    x = np.arange(len(rows))
    bottom = np.zeros(len(rows))
    for k, (key, lab) in enumerate(parts):
        val = np.array([max(r[key], 0.0) for r in rows])
        ax.bar(x, val, bottom=bottom, color=f"C{k}", label=lab)
        bottom += val
    for i, r in enumerate(rows):
        target = 10.0 if r["degree"] == 1 else 60.0
        ax.plot([i - 0.4, i + 0.4], [target, target], "k--", lw=1)
        ax.text(i, bottom[i], f"{r['us_per_element']:.1f}", ha="center", va="bottom",
                fontsize=8)
    ax.set_xticks(x, labels)
    ax.set_ylabel("us per spacetime element (median)")
    ax.set_title("compiled tents (dashed: issue targets)")
    ax.set_ylim(0, 1.5 * max(60.0, float(bottom.max())))  # room for the legend
    ax.legend(fontsize=8, loc="upper left")
    ax = axes[1]
    order = ["structured", "lapack", "dense"]
    kinds = sorted({(v["kernel"], v["solver"]) for v in variants},
                   key=lambda k: (k[0] != "c", order.index(k[1]) if k[1] in order else 9))
    width = 0.8 / max(len(kinds), 1)
    degrees = sorted({v["degree"] for v in variants})
    for k, kind in enumerate(kinds):
        vals = [next((v["us_per_element"] for v in variants if (v["kernel"], v["solver"]) ==
                      kind and v["degree"] == p), np.nan) for p in degrees]
        ax.bar(np.arange(len(degrees)) + (k - (len(kinds) - 1) / 2) * width, vals, width,
               color=f"C{k}", label=f"{kind[0]}: {kind[1]}")
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(degrees)), [f"p = {p}" for p in degrees])
    ax.set_ylabel("us per spacetime element")
    ax.set_title("graded mesh: tent solvers and the NumPy reference")
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--part", default="all",
                    choices=["cost", "graded", "study", "all", "large", "kernel"])
    ap.add_argument("--out", default="benchmarks/results/asdg")
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.part in ("cost", "all"):
        part_cost(out, args.quick, args.repeats)
    if args.part == "large":  # claim a toward 1e5 triangles: p = 1, structured
        part_cost(out, False, 1, sizes=[16384, 32768, 65536, 131072], degrees=(1,),
                  meshes=("structured",), name="asdg_large")
    if args.part in ("graded", "all"):
        part_graded(out, args.quick)
    if args.part in ("study", "all"):
        part_study(out, args.quick)
    if args.part in ("kernel", "all"):
        part_kernel(out, args.quick, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
