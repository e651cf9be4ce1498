"""Slivers and the spread of wall times across seeds (issue 19 item 2, "No slivers").

The global time step follows the smallest cell, so one sliver left by the crack meshing makes a
run several times slower than another seed of the same level. This runs, one serial process at
a time, a few seeds of

- ``compression-rectangle`` (l2, A0 = 0.01 m^2 as in the crack convergence study) at
  h = 0.01 m to 40 us, and
- ``wellbore-blast`` (mc) at h = 0.04 m, h_bore = 0.012 m, outer radius 0.40 m (the study's)
  to 15 us,

and records per run the wall time, the steps, the smallest inscribed diameter over h_tip
(``min_inscribed_over_h_tip``, over the whole run) and the limits hit; per case the slowest
over the median wall time (the issue's target: at most 2) and the smallest cell over h_tip
(target: >= 0.05, or each exception counted in ``limits_hit["sliver"]``).

Every finished member is kept on disk (``<out>/<label>/<case>/seed<N>/summary.json``) and a
rerun skips it. ``--label`` names the code version the runs measure (e.g. ``before`` for a
worktree of the commit this change started from, run with ``--rockfrac`` pointing at its
executable).

    python benchmarks/slivers.py [--seeds 1 2 3] [--case rectangle|wellbore|all]
        [--label after] [--rockfrac PATH] [--out benchmarks/results/slivers]

writes ``slivers.json`` and ``slivers.png`` (wall time and smallest cell per seed) in --out.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

CASES: dict[str, dict[str, Any]] = {
    "rectangle": {"scene": "compression-rectangle",
                  "sets": ["nucleation.model=l2", "nucleation.A0=0.01", "geometry.h=0.01",
                           "scene.t_end=4e-5"]},
    "wellbore": {"scene": "wellbore-blast",
                 "sets": ["nucleation.model=mc", "geometry.h=0.04", "geometry.h_bore=0.012",
                          "geometry.outer_radius=0.40", "scene.t_end=1.5e-5"]},
}
KEYS = ("wall_s", "steps", "cells", "dt", "nucleations", "min_inscribed_diameter",
        "min_inscribed_over_h_tip", "min_angle_deg", "limits_hit", "status")


def run_member(rockfrac: str, case: str, seed: int, folder: Path) -> dict[str, Any]:
    """One run (skipped where its completed summary is on disk); its summary's key values."""
    summ = folder / "summary.json"
    if not (summ.is_file() and json.loads(summ.read_text()).get("status") == "completed"):
        spec = CASES[case]
        args = [rockfrac, "run", spec["scene"], "--out", str(folder), "--overwrite",
                "--no-progress", "--set", f"nucleation.seed={seed}", "--set", "output.png=false",
                "--set", "output.fields=false"]
        for s in spec["sets"]:
            args += ["--set", s]
        t0 = time.perf_counter()
        r = subprocess.run(args, capture_output=True, text=True)
        if r.returncode != 0:
            return {"status": f"failed (exit {r.returncode}): {r.stderr[-400:]}",
                    "elapsed_s": time.perf_counter() - t0}
    s = json.loads(summ.read_text())
    return {k: s.get(k) for k in KEYS}


def case_summary(runs: dict[int, dict[str, Any]]) -> dict[str, Any]:
    """Slowest / median wall time, by steps too, and the smallest cell of the case."""
    ok = {k: r for k, r in runs.items() if r.get("status") == "completed"}
    if not ok:
        return {"completed": 0}
    wall = [r["wall_s"] for r in ok.values()]
    steps = [r["steps"] for r in ok.values()]
    ratio = [r["min_inscribed_over_h_tip"] for r in ok.values()
             if r.get("min_inscribed_over_h_tip") is not None]
    return {"completed": len(ok), "median_wall_s": statistics.median(wall),
            "max_wall_s": max(wall), "slowest_over_median": max(wall) / statistics.median(wall),
            "slowest_over_median_steps": max(steps) / statistics.median(steps),
            "min_inscribed_over_h_tip": min(ratio) if ratio else None,
            "sliver_limits": sum(r["limits_hit"].get("sliver", 0) for r in ok.values())}


def plot(result: dict[str, Any], path: Path) -> None:
    """Wall time and smallest cell over h_tip per seed, a panel per case, a marker per label."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = sorted({c for lab in result.values() for c in lab})
    fig, axes = plt.subplots(2, len(cases), figsize=(5 * len(cases), 6), squeeze=False)
    for j, case in enumerate(cases):
        for label, marker in zip(sorted(result), "os^v", strict=False):
            runs = result[label].get(case, {}).get("runs", {})
            seeds = [int(k) for k, r in runs.items() if r.get("status") == "completed"]
            axes[0, j].plot(seeds, [runs[str(s)]["wall_s"] for s in seeds], marker,
                            label=label)
            axes[1, j].plot(seeds, [runs[str(s)]["min_inscribed_over_h_tip"] for s in seeds],
                            marker, label=label)
        axes[0, j].set_title(case)
        axes[0, j].set_ylabel("wall time (s)")
        axes[1, j].set_ylabel("min inscribed diameter / h_tip")
        axes[1, j].set_yscale("log")
        axes[1, j].axhline(0.05, color="k", lw=0.8, ls="--")
        axes[1, j].set_xlabel("seed")
        axes[0, j].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--case", default="all", choices=["all", *CASES])
    ap.add_argument("--label", default="after")
    ap.add_argument("--rockfrac", default=str(Path(sys.executable).parent / "rockfrac"))
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/slivers"))
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    jpath = a.out / "slivers.json"
    result: dict[str, Any] = json.loads(jpath.read_text()) if jpath.is_file() else {}
    cases = list(CASES) if a.case == "all" else [a.case]
    for case in cases:
        entry = result.setdefault(a.label, {}).setdefault(case, {"runs": {}})
        entry["command"] = " ".join(["rockfrac", "run", CASES[case]["scene"],
                                     *[f"--set {s}" for s in CASES[case]["sets"]],
                                     "--set nucleation.seed=N"])
        for seed in a.seeds:
            folder = a.out / "runs" / a.label / case / f"seed{seed}"
            entry["runs"][str(seed)] = run_member(a.rockfrac, case, seed, folder)
            entry.update(case_summary({int(k): r for k, r in entry["runs"].items()}))
            jpath.write_text(json.dumps(result, indent=1, sort_keys=True))  # after each member
            print(case, seed, json.dumps(entry["runs"][str(seed)]), flush=True)
    plot(result, a.out / "slivers.png")


if __name__ == "__main__":
    main()
