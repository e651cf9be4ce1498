"""aSDG against DG-RK with a global step and with local time stepping on graded meshes (issue 14.4).

The paper's claim is that asynchrony wins on strongly graded meshes: every element advances
at its own causal step, where a global explicit step makes every cell take the smallest cell's
step. The built-in ``graded-plane-wave`` scene (a plane P wave, wavelength 0.25, exact data on
every side, to t_end = 0.25) on meshes graded toward (0.3, 0.4) by ``geometry.grading`` = 10,
50 and 200, at h = 0.14, 0.1, 0.07 and 0.05 away from the point; p = 2 for every method:

- DG-RK, RK4, cfl 0.5 of the explicit limit, one global step;
- DG-RK with clustered local time stepping (rate 2), otherwise the same;
- aSDG (compiled tents), cfl 0.9 of the causal slope, flat fronts every t_end / 20.

Each run goes through ``run_scene`` as a user's does; the wall time is set-up (mesh, spaces,
JIT) plus stepping, the error the relative energy-norm error at t_end. The time to reach 10 %,
1 % and 0.1 % error is read off each method's error-time curve (log-log interpolation between
meshes; "at most" where the coarsest mesh is already below, "more than" where the finest is
not there). ``--repeats`` runs each point that often and keeps the median wall time.

    python benchmarks/asdg_compare.py [--gradings 10 50 200] [--hs 0.14 0.1 0.07 0.05]
        [--repeats 1] [--quick] [--out benchmarks/results/asdg]

writes compare.json and compare.png.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from mpi4py import MPI

import fenics_rockfrac  # noqa: F401  (MPI bootstrap before dolfinx)
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene

METHODS: dict[str, dict[str, Any]] = {
    "DG-RK global": {"method": "dg-rk", "lts": False, "cfl": 0.5},
    "DG-RK LTS": {"method": "dg-rk", "lts": True, "cfl": 0.5},
    "aSDG": {"method": "asdg", "lts": False, "cfl": 0.9},
}
LEVELS = (0.1, 0.01, 0.001)


def run_one(num: dict[str, Any], grading: float, h: float) -> dict[str, Any]:
    """One run of the graded plane wave; its error, cells and timings."""
    sets = [f"geometry.h={h}", f"geometry.grading={grading}", "initial.wavelength=0.25",
            "numerics.degree=2", "output.fields=false", "output.png=false",
            "output.probe_every=100000000"]
    sets += [f"numerics.{k}={json.dumps(v)}" for k, v in num.items()]
    res = run_scene(load_scene("graded-plane-wave", sets), None, MPI.COMM_WORLD,
                    progress=False)
    t = res.extra["timings"]
    out = {"error": float(res["error_energy_rel"]), "cells": int(res["cells"]),
           "steps": int(res["steps"]), "setup_s": float(t["setup_s"]),
           "stepping_s": float(t["stepping_s"]), "wall_s": float(res["wall_s"])}
    if "lts" in res:
        out["lts_clusters"] = res["lts"]["clusters"]
    if "spacetime_elements" in res:
        out["asdg"] = {"tents": res["tents"], "elements": res["spacetime_elements"],
                       "us_per_element": res["us_per_element"]}
    return out


def crossing(curve: list[tuple[float, float]], level: float) -> dict[str, Any]:
    """Wall time at which a (wall, error) curve, coarse to fine, reaches an error level."""
    if curve[0][1] <= level:
        return {"s": curve[0][0], "bound": "at most"}
    for (t0, e0), (t1, e1) in zip(curve, curve[1:], strict=False):
        if e0 > level >= e1:
            a = math.log(level / e0) / math.log(e1 / e0)
            return {"s": math.exp(math.log(t0) + a * (math.log(t1) - math.log(t0))),
                    "bound": None}
    return {"s": curve[-1][0], "bound": "more than"}


def median_of(reps: list[dict[str, Any]]) -> dict[str, Any]:
    """The first repeat's row with the median of every repeat's timings."""
    r = dict(reps[0])
    for key in ("setup_s", "stepping_s", "wall_s"):
        if key in r:
            r[key] = statistics.median(x[key] for x in reps)
    return r


def time_to_error(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Wall time to each error level of LEVELS along one method's rows (coarse to fine)."""
    rr = sorted(rows, key=lambda r: r["cells"])
    curve = [(r["setup_s"] + r["stepping_s"], r["error"]) for r in rr]
    return {f"{100 * lev:g}%": crossing(curve, lev) for lev in LEVELS}


def fmt(c: dict[str, Any]) -> str:
    pre = {"at most": "<= ", "more than": "> ", None: ""}[c["bound"]]
    return f"{pre}{c['s']:.3g}"


def plot(rows: list[dict[str, Any]], gradings: list[float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(gradings), figsize=(4.2 * len(gradings), 3.8),
                             squeeze=False)
    for ax, g in zip(axes[0], gradings, strict=True):
        for label in METHODS:
            rr = [r for r in rows if r["grading"] == g and r["method"] == label]
            ax.loglog([r["setup_s"] + r["stepping_s"] for r in rr], [r["error"] for r in rr],
                      "o-", label=label)
        ax.set_title(f"grading {g:g}:1 (p = 2)")
        ax.set_xlabel("wall time, set-up + stepping (s)")
        ax.set_ylabel("relative energy-norm error")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gradings", type=float, nargs="+", default=[10.0, 50.0, 200.0])
    ap.add_argument("--hs", type=float, nargs="+", default=[0.14, 0.1, 0.07, 0.05])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="grading 10 and 50, h 0.2 and 0.14")
    ap.add_argument("--out", default="benchmarks/results/asdg")
    args = ap.parse_args()
    gradings, hs = args.gradings, args.hs
    if args.quick:
        gradings, hs = [10.0, 50.0], [0.2, 0.14]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run_one(METHODS["DG-RK LTS"], gradings[0], hs[0])  # JIT warm-up, not timed
    run_one(METHODS["aSDG"], gradings[0], hs[0])
    rows = []
    for g in gradings:
        for h in hs:
            for label, num in METHODS.items():
                r = median_of([run_one(num, g, h) for _ in range(args.repeats)])
                r.update({"grading": g, "h": h, "method": label})
                rows.append(r)
                print(f"grading {g:5g} h {h:<5g} {label:13s} {r['cells']:6d} cells "
                      f"error {r['error']:.3e} set-up {r['setup_s']:.2f} s stepping "
                      f"{r['stepping_s']:.2f} s", flush=True)
    table = []
    for g in gradings:
        for label in METHODS:
            table.append({"grading": g, "method": label, **time_to_error(
                [r for r in rows if r["grading"] == g and r["method"] == label])})
    cmd = "python benchmarks/asdg_compare.py" + (" --quick" if args.quick else "")
    (out / "compare.json").write_text(json.dumps(
        {"command": cmd, "gradings": gradings, "hs": hs, "repeats": args.repeats,
         "rows": rows, "time_to_error": table}, indent=2) + "\n")
    plot(rows, gradings, out / "compare.png")
    print("\n| grading | method | 10 % | 1 % | 0.1 % |\n|---|---|---|---|---|")
    for t in table:
        print(f"| {t['grading']:g} | {t['method']} | {fmt(t['10%'])} | {fmt(t['1%'])} | "
              f"{fmt(t['0.1%'])} |")
    print(f"wrote {out}/compare.json, compare.png")


if __name__ == "__main__":
    main()
