"""Cost of the aSDG solver per spacetime element against mesh size (issue 7, claim a).

A plane P wave with exact data on every side (the ``plane-wave`` verification problem, in
dimensionless units), structured and unstructured meshes of about 1e3 to 1e4 triangles,
spacetime degree p = 1 and 2, safety 0.9. Each run advances the front to t_end = 8 h / c_d
(each vertex is pitched about ten times) with one output at t_end, and records the tents, the
spacetime elements (tetrahedra), the solve time (tent pitching + tabulation + dense solves) and
the error. A linear-cost method has a flat time per element and elements per unit simulated time
proportional to the number of triangles.

    python benchmarks/asdg.py [--quick] [--out benchmarks/results/asdg]

writes asdg.json and asdg.png. Timing varies on shared machines: each number is the minimum of
the repeats, and the JSON keeps all repeats.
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
from fenics_rockfrac.asdg.run import run_asdg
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
        res = run_asdg(scene(n_tri, degree, mesh), None, progress=False)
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="benchmarks/results/asdg")
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args(argv)
    sizes = QUICK if args.quick else TRIANGLES
    rows = []
    for p in (1, 2):
        run_asdg(scene(sizes[0], p, "structured"), None, progress=False)  # JIT warm-up, untimed
        for mesh in ("structured", "unstructured"):
            for n in sizes:
                r = measure(n, p, mesh, args.repeats)
                rows.append(r)
                print(f"p={p} {mesh:12s} cells {r['cells']:6d} tents {r['tents']:7d} elements "
                      f"{r['elements']:8d}  {r['solve_s']:7.2f} s  {r['us_per_element']:6.1f} "
                      f"us/element  error {r['error']:.2e}", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "asdg.json").write_text(json.dumps({"quick": args.quick, "python": sys.version,
                                               "rows": rows}, indent=1))
    plot(rows, out / "asdg.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
