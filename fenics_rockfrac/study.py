"""The speed-accuracy study: every method on the same problems, error against wall time.

Problems (each with an exact reference):

- ``plane-wave``: the built-in plane P wave with ``initial.wavelength = 0.125`` m (eight
  wavelengths across the square, four travelled by t_end), so that 1e3-1e5 cells span errors
  of 10 % to 0.1 % for the DG methods; relative energy-norm error at t_end;
- ``front``: the built-in ``front`` scene (a 2 us ramp-and-hold pressure front in a 1D
  column); RMS error of syy along the column against the exact 1D front, and the overshoot;
- ``graded``: the built-in ``graded-plane-wave`` (unit square meshed 50:1 toward a point, as
  next to a crack tip) with ``initial.wavelength = 0.25``: relative energy-norm error at
  t_end. Global-step DG-RK is limited by the smallest cell; ``DG-RK p=k LTS`` runs the same
  method with clustered local time stepping (``numerics.lts``).

Methods: CG-Newmark P1/P2 (average acceleration), DG-RK p = 1, 2, 3 (RK4), DG-RK with LTS
(graded scene), DG-slab (p, q) = (1, 1), (2, 2), aSDG p = 1, 2 (tent pitching). The full study
runs each method on the sizes of :data:`FULL`, chosen per method so that the whole study stays
a benchmark of well under an hour on two cores (the largest meshes only for the methods whose
cost allows them); ``--quick`` (:data:`QUICK`) two small sizes per problem.

Every run's wall time is split into set-up (meshing, spaces, forms; JIT warm: each method's
forms are compiled by an untimed warm-up run first, whose extra set-up is reported as
``jit_s``) and stepping. The time to reach 10 %, 1 % and 0.1 % error is read off each method's
curve (wall time = set-up + stepping, interpolated linearly in log-log between the two runs
that bracket the level; a bound where the coarsest run is already below the level or the
finest one still above it). ``rockfrac bench`` runs it (``--quick``). Writes study.json, a
log-log PNG and a Markdown table.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.material import Material
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene

__all__ = ["FULL", "LEVELS", "METHODS", "QUICK", "RUNNERS", "run_study", "sizes_for",
           "time_to_error"]

# (label, numerics overrides); cfl: DG-RK a fraction of its limit, DG-slab a multiple of the
# explicit DG limit, CG its own Courant number c dt / h_min
METHODS: list[tuple[str, dict[str, Any]]] = [
    ("CG-Newmark P1", {"method": "cg-newmark", "degree": 1, "cfl": 0.5}),
    ("CG-Newmark P2", {"method": "cg-newmark", "degree": 2, "cfl": 0.25}),
    ("DG-RK p=1", {"method": "dg-rk", "degree": 1, "cfl": 0.5}),
    ("DG-RK p=2", {"method": "dg-rk", "degree": 2, "cfl": 0.5}),
    ("DG-RK p=3", {"method": "dg-rk", "degree": 3, "cfl": 0.5}),
    ("DG-RK p=1 LTS", {"method": "dg-rk", "degree": 1, "cfl": 0.5, "lts": True}),
    ("DG-RK p=2 LTS", {"method": "dg-rk", "degree": 2, "cfl": 0.5, "lts": True}),
    ("DG-RK p=3 LTS", {"method": "dg-rk", "degree": 3, "cfl": 0.5, "lts": True}),
    ("DG-slab (1,1)", {"method": "dg-slab", "degree": 1, "q": 1, "cfl": 2.0}),
    ("DG-slab (2,2)", {"method": "dg-slab", "degree": 2, "q": 2, "cfl": 2.0}),
    # aSDG: cfl is the tent pitcher's fraction of the causal front slope
    ("aSDG p=1", {"method": "asdg", "degree": 1, "cfl": 0.9}),
    ("aSDG p=2", {"method": "asdg", "degree": 2, "cfl": 0.9}),
]
LEVELS = (0.1, 0.01, 0.001)

# Mesh sizes h (coarse to fine) per problem and method. Cells: plane wave ~2.4 / h^2 (0.1:
# 240, 0.05: 944, 0.025: 3.8e3, 0.0125: 1.5e4, 0.00625: 6e4, 0.0044: 1.2e5); front ~0.0096 /
# h^2 (0.0064: 250, 0.0032: 936, 0.0016: 3.7e3, 0.0011: 7.8e3); graded ~6.5 / h^2 (0.14: 350,
# 0.1: 664, 0.07: 1.3e3, 0.05: 2.6e3, 0.035: 5e3, 0.025: 1e4, 0.0175: 2e4). The implicit
# slabs (a direct solve of (q + 1) x the DG dofs per slab) stop early; global-step DG-RK on
# the graded mesh (its step set by the smallest cell) stops where LTS goes on.
_PW = (0.1, 0.05, 0.025, 0.0125, 0.00625)
_FR = (0.0064, 0.0045, 0.0032, 0.0022, 0.0016, 0.0011)
_GR = (0.14, 0.1, 0.07, 0.05, 0.035, 0.025, 0.0175)
FULL: dict[str, dict[str, tuple[float, ...]]] = {
    "plane-wave": {
        "CG-Newmark P1": _PW + (0.0044,), "CG-Newmark P2": _PW[:4] + (0.00875,),
        "DG-RK p=1": _PW, "DG-RK p=2": _PW[:4] + (0.00875,), "DG-RK p=3": _PW[:3] + (0.0175,),
        "DG-slab (1,1)": _PW[:3], "DG-slab (2,2)": (0.1, 0.07, 0.05),
        "aSDG p=1": _PW[:4], "aSDG p=2": _PW[:4]},
    "front": {
        "CG-Newmark P1": _FR, "CG-Newmark P2": _FR, "DG-RK p=1": _FR, "DG-RK p=2": _FR[:5],
        "DG-RK p=3": _FR[:4], "DG-slab (1,1)": _FR[:4], "DG-slab (2,2)": _FR[:2],
        "aSDG p=1": _FR, "aSDG p=2": _FR[:5]},
    "graded": {
        "CG-Newmark P1": _GR[:6], "CG-Newmark P2": _GR[:4], "DG-RK p=1": _GR[:4],
        "DG-RK p=2": _GR[:4], "DG-RK p=3": _GR[:3], "DG-RK p=1 LTS": _GR,
        "DG-RK p=2 LTS": _GR, "DG-RK p=3 LTS": _GR[:5], "DG-slab (1,1)": _GR[:3],
        "DG-slab (2,2)": _GR[:1], "aSDG p=1": _GR[:6], "aSDG p=2": _GR[:4]},
}
QUICK: dict[str, tuple[float, ...]] = {"plane-wave": (0.25, 0.125), "front": (0.01, 0.005),
                                       "graded": (0.3, 0.2)}
_QUICK_SKIP = {"DG-slab (2,2)", "aSDG p=2"}  # their second quick size is the costly one
PLANE_WAVE_SETS = ["initial.wavelength=0.125"]
GRADED_SETS = ["initial.wavelength=0.25"]


def _sets(num: dict[str, Any], h: float) -> list[str]:
    out = [f"geometry.h={h}", "output.fields=false", "output.png=false",
           "output.probe_every=100000000"]  # probes read at the end only
    out += [f"numerics.{k}={json.dumps(v)}" for k, v in num.items()]
    if "lts" not in num:  # graded-plane-wave turns it on; every other method steps globally
        out.append("numerics.lts=false")
    return out


def _timed(res: Any) -> dict[str, Any]:
    t = res.extra["timings"]
    return {"wall_s": res["wall_s"], "setup_s": t["setup_s"], "mesh_s": t["mesh_s"],
            "stepping_s": t["stepping_s"], "cells": res["cells"], "dofs": res["dofs"],
            "steps": res["steps"]}


def run_front(num: dict[str, Any], h: float, comm: MPI.Comm) -> dict[str, Any]:
    """The front problem: RMS error of syy along the column and the overshoot."""
    ys = np.linspace(0.005, 0.195, 39)
    sets = _sets(num, h)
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
    return {"error": err, "overshoot": overshoot, **_timed(res)}


def run_plane_wave(num: dict[str, Any], h: float, comm: MPI.Comm) -> dict[str, Any]:
    """The plane P wave: relative energy-norm error at t_end."""
    sc = load_scene("plane-wave", _sets(num, h) + PLANE_WAVE_SETS)
    res = run_scene(sc, None, comm, progress=False)
    return {"error": res["error_energy_rel"], **_timed(res)}


def run_graded(num: dict[str, Any], h: float, comm: MPI.Comm) -> dict[str, Any]:
    """The plane wave on the 50:1 graded mesh: relative energy-norm error at t_end."""
    sc = load_scene("graded-plane-wave", _sets(num, h) + GRADED_SETS)
    res = run_scene(sc, None, comm, progress=False)
    out = {"error": res["error_energy_rel"], **_timed(res)}
    if "lts" in res:
        out["lts_clusters"] = res["lts"]["clusters"]
    return out


RUNNERS: dict[str, Callable[[dict[str, Any], float, MPI.Comm], dict[str, Any]]] = {
    "plane-wave": run_plane_wave, "front": run_front, "graded": run_graded}


def sizes_for(problem: str, label: str, quick: bool = False) -> tuple[float, ...]:
    """The mesh sizes h (coarse to fine) a method runs on a problem (empty: none)."""
    if quick:
        if "LTS" in label and problem != "graded":
            return ()
        return QUICK[problem][:1] if label in _QUICK_SKIP else QUICK[problem]
    return FULL[problem].get(label, ())


def run_study(out: Path, quick: bool = False, comm: MPI.Comm = MPI.COMM_WORLD) -> dict[str, Any]:
    """Run every method on the problems; write study.json, study.png and study.md."""
    rows: list[dict[str, Any]] = []
    jit: dict[str, float] = {}
    for problem, runner in RUNNERS.items():
        for label, num in METHODS:
            hs = sizes_for(problem, label, quick)
            if not hs:
                continue
            warm = runner(num, hs[0], comm)  # warm-up: JIT-compiles this method's forms
            for i, h in enumerate(hs):
                r = runner(num, h, comm)
                r.update({"problem": problem, "method": label, "h": h})
                rows.append(r)
                if i == 0:
                    jit[f"{problem}/{label}"] = max(warm["setup_s"] - r["setup_s"], 0.0)
                if comm.rank == 0:
                    extra = f" overshoot {r['overshoot']:.3f}" if "overshoot" in r else ""
                    print(f"{problem:10s} {label:15s} h={h:<7g} {r['cells']:7d} cells error "
                          f"{r['error']:.3e}{extra}  set-up {r['setup_s']:.2f} s stepping "
                          f"{r['stepping_s']:.2f} s", flush=True)
    tte = time_to_error(rows)
    data = {"quick": quick, "ranks": comm.size,
            "machine": "a shared 2-core machine (other jobs running): times vary by ~20 %",
            "problems": {"plane-wave": PLANE_WAVE_SETS, "front": [], "graded": GRADED_SETS},
            "levels": list(LEVELS), "rows": rows, "time_to_error": tte, "jit_s": jit}
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        (out / "study.json").write_text(json.dumps(data, indent=1))
        _plot(rows, out / "study.png")
        (out / "study.md").write_text(_table(rows, tte))
    return data


# --- time to an error level -----------------------------------------------------------------
def _crossing(curve: list[tuple[float, float]], level: float) -> dict[str, Any]:
    """Wall time at which a curve (wall, error; coarse to fine) reaches an error level."""
    if not curve:
        return {"s": None, "bound": None}
    if curve[0][1] <= level:
        return {"s": curve[0][0], "bound": "at most"}  # the coarsest run is already there
    for (t0, e0), (t1, e1) in zip(curve, curve[1:], strict=False):
        if e0 > level >= e1:
            a = math.log(level / e0) / math.log(e1 / e0)
            return {"s": math.exp(math.log(t0) + a * (math.log(t1) - math.log(t0))),
                    "bound": None}
    return {"s": curve[-1][0], "bound": "more than"}  # not reached on the sizes run


def time_to_error(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per problem and method: the wall time (set-up + stepping) to reach each of LEVELS."""
    out = []
    for problem in RUNNERS:
        for label, _ in METHODS:
            rr = sorted((r for r in rows if r["problem"] == problem and r["method"] == label),
                        key=lambda r: r["cells"])
            if not rr:
                continue
            curve = [(r["setup_s"] + r["stepping_s"], r["error"]) for r in rr]
            out.append({"problem": problem, "method": label, "max_cells": rr[-1]["cells"],
                        "min_error": min(e for _, e in curve),
                        **{f"{100 * lev:g}%": _crossing(curve, lev) for lev in LEVELS}})
    return out


def _plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(17, 5.2), constrained_layout=True)
    titles = {"plane-wave": "plane wave (wavelength 0.125 m)",
              "front": "pressure front (RMS syy error / p)",
              "graded": "plane wave on the 50:1 graded mesh"}
    for ax, problem in zip(axes, RUNNERS, strict=True):
        for k, (label, _) in enumerate(METHODS):
            rr = sorted((r for r in rows if r["problem"] == problem and r["method"] == label),
                        key=lambda r: r["cells"])
            if rr:
                style = ("s-" if "CG" in label else "D-" if "LTS" in label
                         else "o-" if "RK" in label else "^-")
                ax.loglog([r["setup_s"] + r["stepping_s"] for r in rr],
                          [r["error"] for r in rr], style, color=f"C{k % 10}",
                          mfc="none" if "aSDG" in label else None, label=label)
        for lev in LEVELS:
            ax.axhline(lev, color="k", lw=0.6, ls=":")
        ax.set_xlabel("wall time, set-up + stepping (s)")
        ax.set_ylabel("relative error")
        ax.set_title(titles[problem])
        ax.grid(True, which="both", alpha=0.3)
    axes[2].legend(fontsize=7, ncol=2)
    fig.suptitle("speed-accuracy study (shared 2-core machine)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(c: dict[str, Any]) -> str:
    if c["s"] is None:
        return ""
    v = f"{c['s']:.3g}"
    return {"at most": f"<= {v}", "more than": f"> {v}"}.get(c["bound"], v)


def _table(rows: list[dict[str, Any]], tte: list[dict[str, Any]]) -> str:
    lines = ["Time to reach an error level (s, set-up + stepping; '<= t': the coarsest run "
             "is already below it, '> t': not reached on the sizes run, t the finest run).",
             "", "| problem | method | largest mesh (cells) | smallest error | 10 % | 1 % | "
             "0.1 % |", "|---|---|---|---|---|---|---|"]
    for t in tte:
        lines.append(f"| {t['problem']} | {t['method']} | {t['max_cells']} | "
                     f"{t['min_error']:.2e} | " + " | ".join(
                         _fmt(t[f"{100 * lev:g}%"]) for lev in LEVELS) + " |")
    lines += ["", "| problem | method | h | cells | dofs | steps | error | overshoot | "
              "set-up (s) | stepping (s) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ov = f"{r['overshoot']:.3f}" if "overshoot" in r else ""
        lines.append(f"| {r['problem']} | {r['method']} | {r['h']:g} | {r['cells']} | "
                     f"{r['dofs']} | {r['steps']} | {r['error']:.2e} | {ov} | "
                     f"{r['setup_s']:.2f} | {r['stepping_s']:.2f} |")
    return "\n".join(lines) + "\n"
