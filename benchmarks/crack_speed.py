"""Wall time of crack runs by method, split into stepping, crack checks and rebuilds.

The runs where the time goes: the compressed rectangle (l2, A0 = 0.01) and the wellbore (MC)
at the crack study's finest levels (h = 5 mm and 10 mm), each seed with

- ``global``: DG-RK with the global step of the smallest cell,
- ``lts``: DG-RK with clustered local time stepping (``numerics.lts = true``),
- ``asdg``: the asynchronous spacetime DG solver (``numerics.method = asdg``),
- ``lts-2ranks``: DG-RK LTS on 2 MPI ranks (``mpiexec -n 2``).

Each member is one ``rockfrac run`` (a subprocess, so every method is timed the same way),
written to ``member_<scene>_<method>_s<seed>.json`` as soon as it completes (a restarted
study skips it; a failed or interrupted run is not kept, so a rerun tries it again). From
the run's summary.json: wall time, steps, the crack checks' time
(``crack_timings``: the mirror's gather, the network's test, the rebuild of mesh, method and
state; the rest is stepping), the LTS clusters, and the crack statistics (nucleations, crack
length, fully damaged and sliding fractions) whose means with 95 % intervals are compared
across methods. Per scene and method: median and slowest wall time, and the speed-up of the
median against ``global``.

    python benchmarks/crack_speed.py [--scenes rectangle wellbore] [--methods global lts ...]
        [--seeds 4] [--t-end-rectangle 1.5e-4] [--t-end-wellbore 5.75e-5]
        [--out benchmarks/results/crack_speed]

writes crack_speed.json and crack_speed.png (wall time per method, stacked by phase).

The serial mirror: crack checks run on rank 0 (the network's test and the mesh modification
on the serial mesh, the others wait), then every rank rebuilds its part of the new mesh and
the method. Its share is ``network_s`` of the 2-rank runs. A partitioned crack modification
would need: the tip and flaw stresses evaluated by the ranks that own the cells (they are
local averages over the process zone, so a halo of one zone suffices), insertion and tip
refinement done by the owning rank with the vertices on a partition boundary agreed between
the two neighbours (global vertex ids keyed to positions, as the random draws are keyed to
global indices), and a repartition only when the cell counts drift apart.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

SCENES: dict[str, dict[str, Any]] = {
    "rectangle": {"scene": "compression-rectangle",
                  "sets": ["nucleation.model=l2", "nucleation.A0=0.01", "geometry.h=0.005"]},
    "wellbore": {"scene": "wellbore-blast",
                 "sets": ["nucleation.model=mc", "geometry.h=0.01", "geometry.h_bore=0.003",
                          "geometry.outer_radius=0.40"]},
}
METHODS: dict[str, dict[str, Any]] = {
    "global": {"sets": ["numerics.lts=false"], "ranks": 1},
    "lts": {"sets": ["numerics.lts=true"], "ranks": 1},
    "asdg": {"sets": ["numerics.method=asdg"], "ranks": 1},
    "lts-2ranks": {"sets": ["numerics.lts=true"], "ranks": 2},
}
STATS = ("nucleations", "crack_length", "fully_damaged_fraction", "sliding_fraction")


def member(scene: str, method: str, seed: int, t_end: float, out: Path) -> dict[str, Any]:
    """One run (unless its member JSON exists): its timings and crack statistics."""
    path = out / f"member_{scene}_{method}_s{seed}.json"
    if path.is_file():
        done: dict[str, Any] = json.loads(path.read_text())
        return done
    case, m = SCENES[scene], METHODS[method]
    run_dir = out / "runs" / f"{scene}_{method}_s{seed}"
    sets = [*case["sets"], *m["sets"], f"nucleation.seed={seed}", f"scene.t_end={t_end}",
            "output.png=false", "output.fields=false"]
    cmd = [str(BIN / "rockfrac"), "run", case["scene"], "--out", str(run_dir), "--no-progress",
           "--overwrite"]
    for s in sets:
        cmd += ["--set", s]
    if m["ranks"] > 1:
        cmd = [str(BIN / "mpiexec"), "-n", str(m["ranks"]), *cmd]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    rec: dict[str, Any] = {"scene": scene, "method": method, "seed": seed, "t_end": t_end,
                           "sets": sets, "ranks": m["ranks"], "process_wall_s": wall,
                           "returncode": r.returncode}
    status = None
    if (run_dir / "summary.json").is_file():
        status = json.loads((run_dir / "summary.json").read_text()).get("status")
    if r.returncode != 0 or status != "completed":  # not kept: a rerun tries it again
        rec["error"] = (r.stderr.strip().splitlines() or [f"status {status}"])[-1]
        return rec
    s = json.loads((run_dir / "summary.json").read_text())
    ct = s.get("crack_timings", {})
    checks = sum(ct.get(k, 0.0) for k in ("gather_s", "network_s", "rebuild_s"))
    rec.update({"wall_s": s["wall_s"], "steps": s["steps"], "cells": s.get("cells"),
                "crack_timings": ct, "stepping_s": s["wall_s"] - checks,
                "lts": s.get("lts"), **{k: s.get(k) for k in STATS},
                "min_inscribed_over_h_tip": s.get("min_inscribed_over_h_tip")})
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(rec, indent=1))
    return rec


def interval(values: list[float]) -> dict[str, Any]:
    """Mean and half-width of its 95 % Student-t interval."""
    from scipy import stats

    v = np.asarray([x for x in values if x is not None], dtype=float)
    n = len(v)
    half = (float(stats.t.ppf(0.975, n - 1) * v.std(ddof=1) / math.sqrt(n)) if n > 1
            else math.inf)
    return {"n": n, "mean": float(v.mean()) if n else None, "half": half}


def summarise(members: list[dict[str, Any]]) -> dict[str, Any]:
    """Per scene and method: wall times (median, slowest), phases, statistics."""
    out: dict[str, Any] = {}
    for scene in sorted({m["scene"] for m in members}):
        rows: dict[str, Any] = {}
        for method in METHODS:
            ok = [m for m in members if m["scene"] == scene and m["method"] == method
                  and "wall_s" in m]
            if not ok:
                continue
            walls = [m["wall_s"] for m in ok]
            phase = {k: float(np.median([m["crack_timings"].get(k, 0.0) for m in ok]))
                     for k in ("gather_s", "network_s", "rebuild_s")}
            rows[method] = {"seeds": [m["seed"] for m in ok],
                            "wall_median_s": float(np.median(walls)),
                            "wall_slowest_s": float(max(walls)),
                            "stepping_median_s": float(np.median([m["stepping_s"] for m in ok])),
                            **{f"{k}_median": v for k, v in phase.items()},
                            "checks_share": float(np.median(
                                [1 - m["stepping_s"] / m["wall_s"] for m in ok])),
                            "stats": {k: interval([m[k] for m in ok]) for k in STATS}}
        if "global" in rows:
            for r in rows.values():
                r["speedup_vs_global"] = rows["global"]["wall_median_s"] / r["wall_median_s"]
                r["stepping_speedup_vs_global"] = (rows["global"]["stepping_median_s"]
                                                   / r["stepping_median_s"])
        out[scene] = rows
    return out


def plot(summary: dict[str, Any], path: Path) -> None:
    """Median wall time per method, stacked: stepping, network test, rebuild, gather."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(summary), figsize=(5 * len(summary), 4), squeeze=False)
    for ax, (scene, rows) in zip(axes[0], summary.items(), strict=True):
        names = list(rows)
        bottom = np.zeros(len(names))
        for key, label in (("stepping_median_s", "stepping"), ("network_s_median", "check"),
                           ("rebuild_s_median", "rebuild"), ("gather_s_median", "gather")):
            v = np.array([rows[n][key] for n in names])
            ax.bar(names, v, bottom=bottom, label=label)
            bottom += v
        ax.set_title(scene)
        ax.set_ylabel("median wall time (s)")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    """Run the members (each written when done), then crack_speed.json and .png."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--t-end-rectangle", type=float, default=1.5e-4)
    ap.add_argument("--t-end-wellbore", type=float, default=5.75e-5)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/crack_speed"))
    args = ap.parse_args()
    t_end = {"rectangle": args.t_end_rectangle, "wellbore": args.t_end_wellbore}
    members = []
    for seed in range(args.seeds):  # seeds outermost: a cut-off study has every method
        for scene in args.scenes:
            for method in args.methods:
                rec = member(scene, method, seed, t_end[scene], args.out)
                members.append(rec)
                print(f"{scene} {method} seed {seed}: "
                      f"{rec.get('wall_s', float('nan')):.1f} s {rec.get('error', '')}",
                      flush=True)
    table = summarise(members)
    summary = {"t_end": t_end, "members": members, "summary": table}
    (args.out / "crack_speed.json").write_text(json.dumps(summary, indent=1))
    plot(table, args.out / "crack_speed.png")


if __name__ == "__main__":
    main()
