"""aSDG, DG-RK global step and DG-RK LTS at equal error on the adapted meshes of crack runs.

The crack runs' meshes are refined to ``adapt.h_tip`` around tips and cracks and repaired
around every inserted segment, so their smallest cells sit far below h (``grading`` below:
longest over shortest cell diameter). A crack run has no exact solution, so the accuracy is
measured on the same meshes with a wave that has one: the meshes of the rectangle
(compression-rectangle, l2, A0 = 0.01, seed 0, to 40 us, DG-RK) at h = 0.02, 0.01 and 0.005
are taken as they are at the end of the run, and a plane P wave (wavelength 0.04 m, 30 deg,
E = 1, rho = 1, exact data on every side, to t = 0.1) crosses them without interfaces, p = 2,
under the three methods of :mod:`asdg_compare` (DG-RK RK4 at cfl 0.5 with a global step and
with clustered LTS, aSDG at cfl 0.9 of the causal slope). Relative energy-norm error at
t_end against wall time (set-up + stepping, median of ``--repeats``).

    python benchmarks/asdg_crack_meshes.py [--hs 0.02 0.01 0.005] [--repeats 3]
        [--out benchmarks/results/asdg]

writes crack_meshes.json and crack_meshes.png; the meshes are kept in
``<out>/crack_meshes/`` (npz, not committed: they are remade when missing).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401  (MPI bootstrap before dolfinx)
from fenics_rockfrac.cracks.mirror import build_mesh
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene, validate

sys.path.insert(0, str(Path(__file__).parent))
from asdg_compare import METHODS, fmt, median_of, time_to_error  # noqa: E402


def crack_mesh(h: float, folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """The serial mesh at the end of the rectangle crack run at h (made once, then read)."""
    path = folder / f"h{h:g}.npz"
    if path.is_file():
        d = np.load(path)
        return d["x"], d["cells"]
    sc = load_scene("compression-rectangle", [
        f"geometry.h={h}", "nucleation.model=l2", "nucleation.A0=0.01", "nucleation.seed=0",
        "scene.t_end=4e-5", "output.fields=false", "output.png=false"])
    res = run_scene(sc, None, MPI.COMM_SELF, progress=False)
    m = res.cracks.net.mesh
    x, cells = m.x[: m.nv].copy(), m.cells[: m.nc].copy()
    folder.mkdir(parents=True, exist_ok=True)
    np.savez(path, x=x, cells=cells, nucleations=res["nucleations"])
    return x, cells


def diameters(x: np.ndarray, cells: np.ndarray) -> np.ndarray:
    a, b, c = x[cells[:, 0]], x[cells[:, 1]], x[cells[:, 2]]
    return np.max([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                   np.linalg.norm(a - c, axis=1)], axis=0)


def wave_scene(num: dict[str, Any]) -> Any:
    """The plane P wave on the rectangle, exact data on every side."""
    return validate({
        "scene": {"name": "crack-mesh-plane-wave", "t_end": 0.1},
        "geometry": {"kind": "rectangle", "width": 0.08, "height": 0.16, "h": 0.02},
        "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
        "initial": {"kind": "plane-wave", "wave": "P", "angle": 30.0, "amplitude": 1.0,
                    "profile": "sine", "wavelength": 0.04},
        "boundary": [{"side": s, "kind": "exact"} for s in ("left", "right", "bottom", "top")],
        "numerics": {"degree": 2, "rk_order": 4, "lts_rate": 2, **num},
        "output": {"fields": False, "png": False, "probe_every": 100000000},
    })


def run_one(num: dict[str, Any], x: np.ndarray, cells: np.ndarray) -> dict[str, Any]:
    msh = build_mesh(MPI.COMM_SELF, x, cells)
    res = run_scene(wave_scene(num), None, MPI.COMM_SELF, progress=False, mesh=msh)
    t = res.extra["timings"]
    return {"error": float(res["error_energy_rel"]), "cells": int(res["cells"]),
            "setup_s": float(t["setup_s"]), "stepping_s": float(t["stepping_s"]),
            "steps": int(res["steps"])}


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.2, 4.0))
    for label in METHODS:
        rr = [r for r in rows if r["method"] == label]
        ax.loglog([r["setup_s"] + r["stepping_s"] for r in rr], [r["error"] for r in rr],
                  "o-", label=label)
    ax.set_xlabel("wall time, set-up + stepping (s)")
    ax.set_ylabel("relative energy-norm error")
    ax.set_title("plane wave on the crack runs' adapted meshes (p = 2)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hs", type=float, nargs="+", default=[0.02, 0.01, 0.005])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="benchmarks/results/asdg")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meshes = {h: crack_mesh(h, out / "crack_meshes") for h in args.hs}
    x0, c0 = meshes[args.hs[0]]
    for num in METHODS.values():  # JIT warm-up, not timed
        run_one(num, x0, c0)
    rows = []
    for h, (x, cells) in meshes.items():
        d = diameters(x, cells)
        for label, num in METHODS.items():
            r = median_of([run_one(num, x, cells) for _ in range(args.repeats)])
            r.update({"h": h, "method": label, "grading": float(d.max() / d.min()),
                      "h_min": float(d.min())})
            rows.append(r)
            print(f"h {h:<6g} grading {r['grading']:6.1f} {label:13s} {r['cells']:6d} cells "
                  f"error {r['error']:.3e} set-up {r['setup_s']:.2f} s stepping "
                  f"{r['stepping_s']:.2f} s", flush=True)
    table = [{"method": label, **time_to_error([r for r in rows if r["method"] == label])}
             for label in METHODS]
    (out / "crack_meshes.json").write_text(json.dumps(
        {"command": "python benchmarks/asdg_crack_meshes.py", "hs": args.hs,
         "repeats": args.repeats, "rows": rows, "time_to_error": table}, indent=2) + "\n")
    plot(rows, out / "crack_meshes.png")
    print("\n| method | 10 % | 1 % | 0.1 % |\n|---|---|---|---|")
    for t in table:
        print(f"| {t['method']} | {fmt(t['10%'])} | {fmt(t['1%'])} | {fmt(t['0.1%'])} |")
    print(f"wrote {out}/crack_meshes.json, crack_meshes.png")


if __name__ == "__main__":
    main()
