"""The speed-accuracy study: every method on the same problems, error against wall time.

Problems: the plane P wave (exact solution everywhere; relative energy-norm error at t_end)
and the ``front`` scene (a 2 us ramp-and-hold pressure front in a 1D column; error of the
stress profile along the column against the exact 1D front, and the overshoot). Methods:
CG-Newmark P1/P2 (average acceleration), DG-RK p = 1, 2, 3 (RK4), DG-slab (p, q) = (1, 1),
(2, 2), (3, 3), aSDG p = 1, 2 (tent pitching); each on several mesh sizes. ``rockfrac bench``
runs it; ``--quick`` a reduced version (fewer sizes). Writes results JSON, a log-log PNG and a
Markdown table.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.material import Material
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene

__all__ = ["METHODS", "run_study"]

# (label, numerics overrides); cfl: DG-RK a fraction of its limit, DG-slab a multiple of the
# explicit DG limit, CG its own Courant number c dt / h_min
METHODS: list[tuple[str, dict[str, Any]]] = [
    ("CG-Newmark P1", {"method": "cg-newmark", "degree": 1, "cfl": 0.5}),
    ("CG-Newmark P2", {"method": "cg-newmark", "degree": 2, "cfl": 0.25}),
    ("DG-RK p=1", {"method": "dg-rk", "degree": 1, "cfl": 0.5}),
    ("DG-RK p=2", {"method": "dg-rk", "degree": 2, "cfl": 0.5}),
    ("DG-RK p=3", {"method": "dg-rk", "degree": 3, "cfl": 0.5}),
    ("DG-slab (1,1)", {"method": "dg-slab", "degree": 1, "q": 1, "cfl": 2.0}),
    ("DG-slab (2,2)", {"method": "dg-slab", "degree": 2, "q": 2, "cfl": 2.0}),
    ("DG-slab (3,3)", {"method": "dg-slab", "degree": 3, "q": 3, "cfl": 2.0}),
    # aSDG: cfl is the tent pitcher's fraction of the causal front slope
    ("aSDG p=1", {"method": "asdg", "degree": 1, "cfl": 0.9}),
    ("aSDG p=2", {"method": "asdg", "degree": 2, "cfl": 0.9}),
]

SIZES = {"plane-wave": [0.25, 0.18, 0.125, 0.09], "front": [0.01, 0.007, 0.005, 0.0035]}
QUICK = {"plane-wave": [0.25, 0.125], "front": [0.01, 0.005]}


def _sets(num: dict[str, Any], h: float) -> list[str]:
    out = [f"geometry.h={h}", "output.fields=false", "output.png=false"]
    out += [f"numerics.{k}={json.dumps(v)}" for k, v in num.items()]
    return out


def run_front(num: dict[str, Any], h: float, comm: MPI.Comm) -> dict[str, Any]:
    """The front problem: L2 error of syy along the column and the overshoot."""
    ys = np.linspace(0.005, 0.195, 39)
    sets = _sets(num, h) + ["output.probe_every=100000000"]
    for i, y in enumerate(ys):
        sets += [f"probes.{i}.name='y{i}'", f"probes.{i}.x=[0.01, {y}]"]
    sc = load_scene("front", sets)
    res = run_scene(sc, None, comm, progress=False)
    pr = res.probes
    syy = np.array([pr.series(f"y{i}", "syy")[-1] for i in range(ys.size)])
    m = Material.from_young(65e9, 0.27, 2600.0)
    p, t, tr, H = 1.0e6, sc.scene.t_end, 2.0e-6, 0.2
    exact = -p * np.clip((t - (H - ys) / m.c_d) / tr, 0.0, 1.0)
    err = float(np.sqrt(np.mean((syy - exact) ** 2)) / p)
    overshoot = float(max(-syy.min() / p - 1.0, 0.0))
    return {"error": err, "overshoot": overshoot, "wall_s": res["wall_s"],
            "cells": res["cells"], "dofs": res["dofs"], "steps": res["steps"]}


def run_plane_wave(num: dict[str, Any], h: float, comm: MPI.Comm) -> dict[str, Any]:
    """The plane P wave: relative energy-norm error at t_end."""
    sc = load_scene("plane-wave", _sets(num, h))
    res = run_scene(sc, None, comm, progress=False)
    return {"error": res["error_energy_rel"], "wall_s": res["wall_s"], "cells": res["cells"],
            "dofs": res["dofs"], "steps": res["steps"]}


def run_study(out: Path, quick: bool = False, comm: MPI.Comm = MPI.COMM_WORLD) -> dict[str, Any]:
    """Run every method on both problems; write study.json, study.png and study.md."""
    sizes = QUICK if quick else SIZES
    rows: list[dict[str, Any]] = []
    for problem, runner in (("plane-wave", run_plane_wave), ("front", run_front)):
        for label, num in METHODS:
            hs = sizes[problem]
            if quick and "(3,3)" in label:
                hs = hs[:1]
            runner(num, hs[0], comm)  # warm-up: JIT-compile this method's forms untimed
            for h in hs:
                r = runner(num, h, comm)
                r.update({"problem": problem, "method": label, "h": h})
                rows.append(r)
                if comm.rank == 0:
                    extra = f" overshoot {r['overshoot']:.3f}" if "overshoot" in r else ""
                    print(f"{problem:10s} {label:15s} h={h:<7g} error {r['error']:.3e}"
                          f"{extra}  {r['wall_s']:.2f} s", flush=True)
    data = {"quick": quick, "ranks": comm.size, "rows": rows}
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        (out / "study.json").write_text(json.dumps(data, indent=1))
        _plot(rows, out / "study.png")
        (out / "study.md").write_text(_table(rows))
    return data


def _plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    for ax, problem, ylabel in ((axes[0], "plane-wave", "relative energy-norm error"),
                                (axes[1], "front", "RMS stress error / p (front)")):
        for k, (label, _) in enumerate(METHODS):
            rr = sorted((r for r in rows if r["problem"] == problem and r["method"] == label),
                        key=lambda r: r["wall_s"])
            if rr:
                ax.loglog([r["wall_s"] for r in rr], [r["error"] for r in rr],
                          ("s-" if "CG" in label else "o-" if "RK" in label else "^-"),
                          color=f"C{k}", label=label)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(problem)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _table(rows: list[dict[str, Any]]) -> str:
    lines = ["| problem | method | h | cells | dofs | steps | error | overshoot | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ov = f"{r['overshoot']:.3f}" if "overshoot" in r else ""
        lines.append(f"| {r['problem']} | {r['method']} | {r['h']:g} | {r['cells']} | "
                     f"{r['dofs']} | {r['steps']} | {r['error']:.2e} | {ov} | "
                     f"{r['wall_s']:.2f} |")
    return "\n".join(lines) + "\n"

