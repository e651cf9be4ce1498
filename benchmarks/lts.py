"""Clustered local time stepping against the global step (issue 13).

The built-in ``graded-plane-wave`` scene (plane P wave, exact data on every side, p = 2, RK4,
cfl 0.5, unit square, h = 0.07 away from the point (0.3, 0.4)) with geometry.grading = 1, 10,
50, 200. For each mesh (the same one for both), global-step DG-RK and LTS (rate 2), both
stepped through ``DGRK.step`` as a run does: cell-steps, wall time split into set-up (the
mesh; the method: spaces, forms, clusters and their forms, JIT warm) and stepping, and the
energy error at t_end; the ideal speed-up (global cell-steps over the sum of every cell's own
steps; also over the cell-steps of the clusters) and the achieved one (global stepping time
over LTS stepping time: the median over ``--repeats`` pairs of runs made back to back, so that
both see the same load of the shared machine; medians of the times too). On the uniform mesh
(grading 1, 5x the repeats: its runs are short) LTS also runs with one cluster
(numerics.lts_clusters = 1): its overhead over DG-RK. One more,
instrumented LTS run per grading splits every cluster's stage time into the C kernels, the
DOLFINx assembly (forms, rates, time functions) and the Python around them.

    python benchmarks/lts.py [--gradings 1 10 50 200] [--h 0.07] [--repeats 3] [--out DIR]

writes lts.json and lts.png into benchmarks/results/lts/.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

import fenics_rockfrac  # noqa: F401  (MPI bootstrap before dolfinx)
from fenics_rockfrac.diagnostics import ExactError
from fenics_rockfrac.domain import Domain, build_mesh
from fenics_rockfrac.methods.dg_rk import DGRK
from fenics_rockfrac.run import StepPlan
from fenics_rockfrac.scene import load_scene
from fenics_rockfrac.timestepping import lts_stage
from fenics_rockfrac.timestepping.clusters import cell_limits
from fenics_rockfrac.timestepping.lts import LTSRK

OUT = Path(__file__).resolve().parent / "results" / "lts"


def _scene(grading: float, h: float, lts: bool, clusters: int = 0):
    return load_scene("graded-plane-wave", [
        f"geometry.grading={grading}", f"geometry.h={h}", f"numerics.lts={str(lts).lower()}",
        f"numerics.lts_clusters={clusters}", "output.png=false"])


def _run_once(sc, msh) -> dict:
    """Set up a method on the mesh, step it to t_end; times and results."""
    from mpi4py import MPI

    w0 = time.perf_counter()
    m = DGRK(Domain.from_scene(sc, MPI.COMM_WORLD, mesh=msh))
    plan = StepPlan(sc.scene.t_end)
    plan.divide(0.0, 0, m.target_dt())
    setup = time.perf_counter() - w0
    w = time.perf_counter()
    for i in range(plan.nsteps):
        m.step(plan.time(i), plan.dt)
    step = time.perf_counter() - w
    return {"m": m, "plan": plan, "setup_s": setup, "step_s": step}


def _summary(sc, runs: list[dict]) -> dict:
    """Medians over the repeats, the error and the cell-steps of the last run."""
    m, plan = runs[-1]["m"], runs[-1]["plan"]
    err = ExactError(m.views(), sc, m.domain.mat, m.degree)(sc.scene.t_end)
    out = {"cells": m.domain.num_cells, "steps": plan.nsteps, "dt": plan.dt,
           "setup_s": statistics.median(r["setup_s"] for r in runs),
           "step_s": statistics.median(r["step_s"] for r in runs),
           "step_s_all": [r["step_s"] for r in runs], "error": err, "_m": m}
    if isinstance(m.rk, LTSRK):
        info = m.lts_summary()
        out.update(clusters=info["clusters"], cluster_cells=info["cells"],
                   cell_steps=info["cell_steps"])
    else:
        out["cell_steps"] = plan.nsteps * m.domain.num_cells
    return out


def _interleaved(scenes: dict, msh, repeats: int) -> dict:
    """Every configuration once per repeat, in turn, so that all see the same machine load."""
    runs: dict = {k: [] for k in scenes}
    for _ in range(repeats):
        for key, sc in scenes.items():
            if runs[key]:  # only the last run's method is kept (its state gives the error)
                runs[key][-1].pop("m")
                runs[key][-1].pop("plan")
            runs[key].append(_run_once(sc, msh))
    return {k: _summary(scenes[k], r) for k, r in runs.items()}


def _paired(a: dict, b: dict) -> float:
    """Median over the repeats of a's stepping time over b's (each pair run back to back)."""
    return statistics.median(x / y for x, y in zip(a["step_s_all"], b["step_s_all"],
                                                   strict=True))


def breakdown(sc, msh) -> list[dict]:
    """One instrumented LTS run: per cluster and stage, C kernel, DOLFINx and Python time.

    A stage is ``ClusterStages.stage`` plus its cluster's rates and gap rate (where it has
    them); C is every kernel call inside it, DOLFINx the assembly, rates and time functions.
    """
    from mpi4py import MPI

    pc = time.perf_counter
    T: dict = defaultdict(float)
    N: dict = defaultdict(int)
    cur = [-1]  # the cluster of the last stage
    inside = [False]  # in a stage (its C calls count)
    m = DGRK(Domain.from_scene(sc, MPI.COMM_WORLD, mesh=msh))
    st, system = m.rk.st, m.system

    class Timed:  # the C library, every call inside a stage timed
        def __init__(self, lib):
            self._lib = lib

        def __getattr__(self, name):
            f = getattr(self._lib, name)

            def g(*a):
                t = pc()
                r = f(*a)
                T[cur[0] if inside[0] else -1, "C"] += pc() - t
                return r
            return g

    def timed(f, key, count=False):
        def g(k, *a):
            cur[0], inside[0] = k, True
            t = pc()
            r = f(k, *a)
            dt = pc() - t
            inside[0] = False
            T[k, "stage"] += dt
            if key:
                T[k, key] += dt
            N[k] += count
            return r
        return g

    st.lib = Timed(st.lib)
    st.stage = timed(st.stage, None, count=True)
    st.rates = timed(st.rates, "DOLFINx")
    for name in ("set_time", "aux_rate"):
        f = getattr(system, name)

        def g(*a, _f=f, _after=name == "aux_rate", **k):
            t = pc()
            r = _f(*a, **k)
            T[cur[0], "DOLFINx"] += pc() - t
            if _after:  # called right after the interface cluster's stage: part of it
                T[cur[0], "stage"] += pc() - t
            return r
        setattr(system, name, g)
    assemble = lts_stage.assemble_into

    def asm(*a):
        t = pc()
        assemble(*a)
        T[cur[0], "DOLFINx"] += pc() - t
    lts_stage.assemble_into = asm
    plan = StepPlan(sc.scene.t_end)
    plan.divide(0.0, 0, m.target_dt())
    w = pc()
    try:
        for i in range(plan.nsteps):
            m.step(plan.time(i), plan.dt)
    finally:
        lts_stage.assemble_into = assemble
    total = pc() - w
    rows = []
    for cl in m.rk.clusters:
        k, n = cl.k, max(N[cl.k], 1)
        s, c, d = (T[k, "stage"] / n, T[k, "C"] / n, T[k, "DOLFINx"] / n)
        rows.append({"cluster": k, "cells": int(cl.cells.size), "stages": N[k],
                     "us_per_stage": 1e6 * s, "C_us": 1e6 * c, "dolfinx_us": 1e6 * d,
                     "python_us": 1e6 * (s - c - d), "share_of_stepping": N[k] * s / total,
                     "fused": bool(st._fused[k])})
    in_stages = sum(r["stages"] * r["us_per_stage"] * 1e-6 for r in rows)
    rows.append({"cluster": "outside stages (step updates, reflux, recursion)",
                 "seconds": total - in_stages, "C_s": T[-1, "C"],
                 "share_of_stepping": (total - in_stages) / total})
    return rows


def _ideal_own(m: DGRK, t_end: float) -> float:
    """Sum over cells of t_end / (each cell's own cfl x limit)."""
    d = m.domain
    cfl = m.scene.numerics.cfl
    lim = cell_limits(d, m.degree, m.rk_order)[: d.num_cells_owned]
    return float(np.sum(t_end / (cfl * lim)))


def _public(r: dict) -> dict:
    return {k: v for k, v in r.items() if not k.startswith("_")}


def measure(grading: float, h: float, repeats: int) -> dict:
    from mpi4py import MPI

    sc_g = _scene(grading, h, False)
    w = time.perf_counter()
    msh = build_mesh(sc_g, MPI.COMM_WORLD)  # the same mesh for every method
    mesh_s = time.perf_counter() - w
    scenes = {"global": sc_g, "lts": _scene(grading, h, True)}
    if grading == 1:  # the uniform mesh: LTS with one cluster against DG-RK
        scenes["one"] = _scene(grading, h, True, clusters=1)
    # short runs: more repeats, so that the medians mean something on a shared machine
    res = _interleaved(scenes, msh, repeats if grading > 1 else 5 * repeats)
    glob, lts = res["global"], res["lts"]
    m = glob["_m"]
    row = {"grading": grading, "h": h, "cells": glob["cells"], "h_min": m.domain.h_min,
           "mesh_s": mesh_s, "global": _public(glob), "lts": _public(lts)}
    t_end = m.scene.scene.t_end
    row["ideal_speedup_own_limit"] = glob["cell_steps"] / _ideal_own(m, t_end)
    row["ideal_speedup_clusters"] = glob["cell_steps"] / lts["cell_steps"]
    row["speedup"] = _paired(glob, lts)
    row["speedup_of_medians"] = glob["step_s"] / lts["step_s"]
    row["speedup_with_setup"] = ((mesh_s + glob["setup_s"] + glob["step_s"])
                                 / (mesh_s + lts["setup_s"] + lts["step_s"]))
    row["efficiency_own"] = row["speedup"] / row["ideal_speedup_own_limit"]
    row["efficiency_clusters"] = row["speedup"] / row["ideal_speedup_clusters"]
    row["error_ratio"] = lts["error"] / glob["error"]
    row["breakdown"] = breakdown(scenes["lts"], msh)
    if "one" in res:
        row["lts_one_cluster"] = _public(res["one"])
        row["one_cluster_overhead"] = _paired(res["one"], glob) - 1
    return row


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = [r["grading"] for r in rows]
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.4), constrained_layout=True)
    ax[0].semilogx(g, [r["ideal_speedup_own_limit"] for r in rows], "o--",
                   label="ideal: every cell at its own limit")
    ax[0].semilogx(g, [r["ideal_speedup_clusters"] for r in rows], "s--",
                   label="ideal: every cell at its cluster's step")
    ax[0].semilogx(g, [r["speedup"] for r in rows], "D-", lw=2, label="LTS measured (stepping)")
    ax[0].semilogx(g, [r["speedup_with_setup"] for r in rows], "v:",
                   label="LTS measured (set-up + stepping)")
    ax[0].set_xlabel("grading (largest / smallest cell)")
    ax[0].set_ylabel("speed-up over the global step")
    ax[0].set_ylim(bottom=0)
    ax[0].legend(fontsize=8)
    ax[1].loglog(g, [r["global"]["error"] for r in rows], "o-", label="DG-RK global step")
    ax[1].loglog(g, [r["lts"]["error"] for r in rows], "s--", label="LTS")
    ax[1].set_xlabel("grading")
    ax[1].set_ylabel("relative energy error at t_end")
    ax[1].legend(fontsize=8)
    last = rows[-1]
    br = [b for b in last["breakdown"] if isinstance(b["cluster"], int)]
    k = [b["cluster"] for b in br]
    bottom = np.zeros(len(br))
    for key, label in (("C_us", "C kernels"), ("dolfinx_us", "DOLFINx"),
                       ("python_us", "Python")):
        v = np.array([b[key] for b in br])
        ax[2].bar(k, v, bottom=bottom, label=label)
        bottom += v
    for kk, b in zip(k, br, strict=True):
        ax[2].text(kk, bottom[kk] * 1.02, f"{b['cells']}", ha="center", fontsize=7)
    ax[2].set_xlabel(f"cluster (0: finest; cells on top), grading {last['grading']:g}")
    ax[2].set_ylabel("time per stage (us)")
    ax[2].legend(fontsize=8)
    for a in ax[:2]:
        a.grid(True, which="both", alpha=0.3)
    fig.suptitle("graded-plane-wave, p = 2, RK4, cfl 0.5: clustered LTS (rate 2) vs global "
                 "step (shared 2-core machine)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gradings", type=float, nargs="+", default=[1, 10, 50, 200])
    ap.add_argument("--h", type=float, default=0.07)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    from mpi4py import MPI

    warm = _scene(4, 0.3, True)  # JIT warm-up of every form, untimed
    _run_once(warm, build_mesh(warm, MPI.COMM_WORLD))
    rows = []
    for grading in args.gradings:
        r = measure(grading, args.h, args.repeats)
        rows.append(r)
        gl, lt = r["global"], r["lts"]
        print(f"grading {grading:5g}: {r['cells']:5d} cells, {lt['clusters']} clusters; "
              f"cell-steps {gl['cell_steps']:.3e} -> {lt['cell_steps']:.3e}; stepping "
              f"{gl['step_s']:.2f} s -> {lt['step_s']:.2f} s (mesh {r['mesh_s']:.2f} s, set-up "
              f"{gl['setup_s']:.2f} / {lt['setup_s']:.2f} s); speed-up {r['speedup']:.2f} "
              f"(ideal {r['ideal_speedup_clusters']:.2f} clusters, "
              f"{r['ideal_speedup_own_limit']:.2f} own: {100 * r['efficiency_own']:.0f} %); "
              f"error {gl['error']:.4e} / {lt['error']:.4e}", flush=True)
        if "one_cluster_overhead" in r:
            print(f"  one cluster: overhead {100 * r['one_cluster_overhead']:+.1f} %", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    meta = {"h": args.h, "repeats": args.repeats, "machine": "shared 2-core machine (other "
            "jobs running): times are medians of the repeats", "rows": rows}
    (args.out / "lts.json").write_text(json.dumps(meta, indent=1))
    plot(rows, args.out / "lts.png")


if __name__ == "__main__":
    main()
