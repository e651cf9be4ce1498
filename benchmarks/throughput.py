"""Throughput of the explicit DG solver: RHS evaluations/s and DOF updates/s.

For p = 1, 2, 3 on unstructured meshes of about 1e4, 4e4 and 1.6e5 triangles, serial and on 2
ranks, measures the median time of one right-hand-side evaluation (bulk kernel + boundary terms
+ inverse mass) and of one RK4 step, and compares the step with the bound that memory
bandwidth sets: an ideal fused explicit stage streams at least 5 doubles per DOF (read the
stage state, write the stage derivative, read the step start, read/write the stage
combination), i.e. 40 bytes per DOF-stage. Bandwidth is measured here with a STREAM triad in C.
The generic DOLFINx-assembly path (``kernel = "ufl"``) is measured alongside at the smallest
size, as the baseline the compiled kernels replace.

    python benchmarks/throughput.py [--quick] [--out benchmarks/results/throughput]

writes throughput.json and throughput.png. Timing varies on shared machines: each number is the
median of several repeats, and the JSON keeps all repeats.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BYTES_PER_DOF_STAGE = 40
TRIAD_C = r"""
#include <stddef.h>
void triad(size_t n, double *a, const double *b, const double *c, double s)
{ for (size_t i = 0; i < n; ++i) a[i] = b[i] + s * c[i]; }
"""


def stream_triad(n: int = 20_000_000, repeats: int = 7) -> dict:
    """STREAM triad a = b + s c in C (cffi); bandwidth counts 3 arrays of doubles (24 B/entry)."""
    import cffi

    ffi = cffi.FFI()
    ffi.cdef("void triad(size_t n, double *a, const double *b, const double *c, double s);")
    ffi.set_source("_rockfrac_triad", TRIAD_C, extra_compile_args=["-O3", "-march=native"])
    with tempfile.TemporaryDirectory() as tmp:
        so = ffi.compile(tmpdir=tmp, verbose=False)
        import importlib.util

        spec = importlib.util.spec_from_file_location("_rockfrac_triad", so)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    pa, pb, pc = (ffi.from_buffer("double *", x) for x in (a, b, c))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        mod.lib.triad(n, pa, pb, pc, 3.0)
        times.append(time.perf_counter() - t0)
    bw = 24.0 * n / np.array(times)
    return {"n": n, "GBps_median": float(np.median(bw) / 1e9), "GBps_max": float(bw.max() / 1e9)}


def _median_time(f, inner: int, repeats: int) -> tuple[float, list[float]]:
    f()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            f()
        ts.append((time.perf_counter() - t0) / inner)
    return float(np.median(ts)), ts


def measure(cells: int, degree: int, kernel: str, repeats: int) -> dict:
    """Time RHS and RK4 step for one configuration (collective under MPI)."""
    from mpi4py import MPI

    import fenics_rockfrac  # noqa: F401
    from fenics_rockfrac.domain import Domain
    from fenics_rockfrac.methods.dg_rk import DGRK
    from fenics_rockfrac.scene import validate
    from fenics_rockfrac.timestepping import ExplicitRK

    comm = MPI.COMM_WORLD
    h = (2.48 / cells) ** 0.5  # gmsh on the unit square: about 2.48 / h^2 triangles
    sc = validate({
        "scene": {"t_end": 1.0}, "geometry": {"h": h},
        "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
        "initial": {"kind": "plane-wave", "wavelength": 0.5},
        "boundary": [{"side": "left", "kind": "absorbing"},
                     {"side": "top", "kind": "pressure", "pressure": 1e6}],
        "numerics": {"degree": degree, "kernel": kernel},
    })
    t0 = time.perf_counter()
    m = DGRK(Domain.from_scene(sc, comm))
    setup = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    space, system = m.space, m.system
    y = m.y
    out = space.new_vector()
    rk = ExplicitRK(4, space.new_vector, system.rhs, system.rates, stage=space.q.x)
    dt = 0.5 * m.dt_limit

    def sync(f):
        def g():
            f()
            comm.Barrier()
        return g

    inner = max(1, int(2e6 / space.num_dofs))
    t_rhs, rr = _median_time(sync(lambda: system.rhs(0.0, y, out)), inner, repeats)
    t_step, rs = _median_time(sync(lambda: rk.step(0.0, y, dt)), max(1, inner // 4), repeats)
    nd = space.num_dofs
    return {
        "cells": m.domain.num_cells, "degree": degree, "kernel": kernel, "ranks": comm.size,
        "dofs": nd, "setup_s": setup, "rhs_s": t_rhs, "step_s": t_step,
        "rhs_per_s": 1.0 / t_rhs, "dof_rhs_per_s": nd / t_rhs,
        "dof_updates_per_s": nd / t_step, "dof_stage_per_s": 4 * nd / t_step,
        "rhs_repeats": rr, "step_repeats": rs,
    }


def worker(args: argparse.Namespace) -> None:
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    comm.Barrier()
    bw = stream_triad()  # every rank at once: the bandwidth these ranks share
    total = comm.allreduce(bw["GBps_median"], op=MPI.SUM)
    rows = [measure(c, p, k, args.repeats) for c, p, k in json.loads(args.worker)]
    for r in rows:
        r["triad_GBps_all_ranks"] = total
        r["bound_dof_stage_per_s"] = total * 1e9 / BYTES_PER_DOF_STAGE
    if comm.rank == 0:
        Path(args.result).write_text(json.dumps(rows))


def run_config(configs: list, ranks: int, repeats: int) -> list[dict]:
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        result = f.name
    cmd = [sys.executable, __file__, "--worker", json.dumps(configs), "--result", result,
           "--repeats", str(repeats)]
    if ranks > 1:
        cmd = [str(Path(sys.executable).parent / "mpiexec"), "-n", str(ranks), *cmd]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    subprocess.run(cmd, check=True, env=env)
    rows = json.loads(Path(result).read_text())
    os.unlink(result)
    return rows


def plot(data: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bound = data["bandwidth"]["GBps_median"] * 1e9 / BYTES_PER_DOF_STAGE
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for ranks, ls in ((1, "-"), (2, "--")):
        for p, col in zip((1, 2, 3), ("C0", "C1", "C2"), strict=True):
            rows = sorted((r for r in data["rows"] if r["ranks"] == ranks and r["degree"] == p
                           and r["kernel"] == "c"), key=lambda r: r["cells"])
            if rows:
                ax.loglog([r["cells"] for r in rows], [r["dof_stage_per_s"] for r in rows],
                          ls, marker="o", color=col, label=f"p={p}, {ranks} rank(s)")
    for r in data["rows"]:
        if r["kernel"] == "ufl":
            ax.loglog([r["cells"]], [r["dof_stage_per_s"]], "kx")
    b2 = max((r["bound_dof_stage_per_s"] for r in data["rows"] if r["ranks"] == 2),
             default=2 * bound)
    ax.axhline(bound, color="k", lw=1)
    ax.axhline(bound / 5, color="k", lw=1, ls=":")
    ax.axhline(b2 / 5, color="gray", lw=1, ls=":")
    ax.text(1.1e4, bound * 1.05, "bandwidth bound (1 core, 40 B/DOF-stage)")
    ax.text(1.1e4, bound / 5 * 1.05, "bound / 5 (1 core)")
    ax.text(1.1e4, b2 / 5 * 1.05, "bound / 5 (2 ranks)", color="gray")
    ax.set_xlabel("triangles")
    ax.set_ylabel("DOF-stage updates per second (RK4)")
    ax.set_title("explicit DG throughput (x: generic DOLFINx assembly)")
    ax.legend(fontsize=8, ncol=2)
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="smallest mesh only, fewer repeats")
    ap.add_argument("--out", default="benchmarks/results/throughput")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--result", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args)
        return
    sizes = [10_000] if args.quick else [10_000, 40_000, 160_000]
    repeats = 3 if args.quick else args.repeats
    configs = [(c, p, "c") for p in (1, 2, 3) for c in sizes] + [(sizes[0], 1, "ufl")]
    data = {"bandwidth": stream_triad(), "bytes_per_dof_stage": BYTES_PER_DOF_STAGE,
            "rows": []}
    for ranks in (1, 2):
        data["rows"] += run_config(configs, ranks, repeats)
    bound = data["bandwidth"]["GBps_median"] * 1e9 / BYTES_PER_DOF_STAGE
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "throughput.json").write_text(json.dumps(data, indent=1))
    plot(data, out / "throughput.png")
    print(f"STREAM triad {data['bandwidth']['GBps_median']:.1f} GB/s (1 core) -> bound "
          f"{bound / 1e6:.0f} M DOF-stage/s; bound/x uses the triad of the same number of ranks")
    print("ranks kernel p   cells     dofs   RHS/s  MDOF/s(rhs)  MDOF-stage/s(step)  bound/x")
    for r in data["rows"]:
        print(f"{r['ranks']:5d} {r['kernel']:>6} {r['degree']:d} {r['cells']:7d} {r['dofs']:8d} "
              f"{r['rhs_per_s']:7.1f} {r['dof_rhs_per_s'] / 1e6:12.1f} "
              f"{r['dof_stage_per_s'] / 1e6:19.1f} "
              f"{r['bound_dof_stage_per_s'] / r['dof_stage_per_s']:7.1f}")
    print(f"wrote {out}/throughput.json and throughput.png")


if __name__ == "__main__":
    main()
