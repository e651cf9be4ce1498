"""Crack statistics under refinement at the paper's durations, and its section 5.2 trends.

Each case runs an ensemble of seeds (``rockfrac ensemble``: one serial process per run, two
at a time, a finished member is kept when the study is restarted) at three resolutions, h and
h_tip halved each time (h_tip = h / 2, the default), at the built-in scenes' defaults (the
process zone ``nucleation.zone`` fixed in metres: 5 mm for the rectangle, 10 mm for the
wellbore), to the paper's durations (150 us, 57.5 us), and reports per statistic the mean and
its 95 % Student-t interval:

- nucleations and crack length per unit area (of the body; for the wellbore of the annulus the
  P wave has swept by t_end, the same at every level),
- the fully damaged and sliding fractions of the crack length,
- the median segment angle and the median end-to-end direction of whole cracks (a line fit
  per crack), from the loading axis (rectangle) or the radial direction (wellbore),
- for the wellbore the radius of the fully damaged zone, the width of the low-damage fringe
  beyond it and its mean D (paper 5.3), and D against the radius (fixed bins, from cracks.csv).

Per level: the median and slowest run's wall time and their ratio, the smallest cell over
h_tip where the runs report it, and the limits hit.

Convergence between the two finest levels: a statistic has converged when its change is
below the larger of the 95 % interval of the difference (Welch) and 15 % of its finest value.
Whole-crack directions are compared with 45 deg (l2) and 36.65 deg (MC).

``--part a0`` sweeps A0 = 1, 0.1, 0.01, 0.001 for both models at one level (the second
finest, ``--a0-level``), with nucleations, crack length per crack and the two fractions, and
the paper's shielding mechanism tested directly: the body's mean compressive stress and the
crack points' mean damage target D_t against time (crack_series.csv of every run), per A0.

    python benchmarks/crack_convergence.py [--part rectangle|wellbore|a0|all|CASE] [--seeds 8]
        [--jobs 2] [--quick] [--set KEY=VALUE ...] [--out benchmarks/results/crack_convergence]

writes convergence.json / convergence.png / wellbore_damage.png, a0.json / a0.png /
a0_series.png and fig7.png (one seed's crack networks per A0 and model, coloured by D).
``--tables`` writes tables.md (the tables of docs/results.md) from the JSON already there, running
nothing. ``--quick`` (2 seeds, short runs) checks the script, its numbers mean nothing. Runs are
long: see the timings in the JSON.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from fenics_rockfrac.ensemble import run_ensemble
from fenics_rockfrac.scene import load_scene

STATS = ("nucleations_per_area", "crack_length_per_area", "fully_damaged_fraction",
         "sliding_fraction", "crack_angle_median_abs", "crack_direction_median_abs")
RADIAL = ("fully_damaged_radius", "fringe_width", "fringe_mean_D")
WANT = {"l2": 45.0, "mc": 36.65}
R_BINS = np.linspace(0.15, 0.35, 11)  # wellbore D against radius: fixed bins (m)

# the paper's durations: the rectangle to 150 us, the wellbore to 57.5 us
CASES: dict[str, dict[str, Any]] = {
    "rectangle-l2": {"scene": "compression-rectangle", "model": "l2", "t_end": 1.5e-4,
                     "sets": ["nucleation.A0=0.01"],
                     "levels": [{"geometry.h": 0.02}, {"geometry.h": 0.01},
                                {"geometry.h": 0.005}]},
    "rectangle-mc": {"scene": "compression-rectangle", "model": "mc", "t_end": 1.5e-4,
                     "sets": ["nucleation.A0=0.01"],
                     "levels": [{"geometry.h": 0.02}, {"geometry.h": 0.01},
                                {"geometry.h": 0.005}]},
    "wellbore-mc": {"scene": "wellbore-blast", "model": "mc", "t_end": 5.75e-5,
                    # one outer radius at every level: where the P wave gets by t_end plus
                    # 2 h of the coarsest level (the default follows h)
                    "levels": [{"geometry.h": 0.04, "geometry.h_bore": 0.012,
                                "geometry.outer_radius": 0.40},
                               {"geometry.h": 0.02, "geometry.h_bore": 0.006,
                                "geometry.outer_radius": 0.40},
                               {"geometry.h": 0.01, "geometry.h_bore": 0.003,
                                "geometry.outer_radius": 0.40}]},
}
A0S = (1.0, 0.1, 0.01, 0.001)


def reference_area(scene: Any) -> float:
    """The area statistics are per: the body, or for the wellbore the swept annulus."""
    g = scene.geometry
    if g.kind == "wellbore":
        from fenics_rockfrac.material import material_from_spec

        c_d = material_from_spec(scene.material, scene.material.plane).c_d
        return math.pi * ((g.radius + c_d * scene.scene.t_end) ** 2 - g.radius ** 2)
    return g.width * g.height


def member_values(folder: Path, area: float) -> dict[str, Any] | None:
    s_path = folder / "summary.json"
    if not s_path.is_file():
        return None
    s = json.loads(s_path.read_text())
    if s.get("status") != "completed":
        return None

    def ang(table: str) -> float:
        v = (s.get(table) or {}).get("median_abs")
        return math.nan if v is None else float(v)

    n = float(s["nucleations"])
    prof = s.get("damage_vs_radius") or {}
    fringe = prof.get("fringe") or {}

    def num(v: Any) -> float:
        return math.nan if v is None else float(v)

    small = s.get("min_inscribed_over_h_tip")  # the smallest cell's inscribed diameter
    return {"nucleations_per_area": n / area, "crack_length_per_area": s["crack_length"] / area,
            "crack_length_per_crack": s["crack_length"] / n if n else math.nan,
            "fully_damaged_fraction": s["fully_damaged_fraction"],
            "sliding_fraction": s["sliding_fraction"],
            "crack_angle_median_abs": ang("crack_angle_deg"),
            "crack_direction_median_abs": ang("crack_direction_deg"),
            "fully_damaged_radius": num(prof.get("fully_damaged_radius")),
            "fringe_width": num(fringe.get("width")),
            "fringe_mean_D": num(fringe.get("mean_D")),
            "nucleations": n, "cells": float(s["cells"]), "steps": float(s["steps"]),
            "wall_s": float(s["wall_s"]), "min_cell_over_h_tip": num(small),
            "min_angle_deg": num(s.get("min_angle_deg")),
            "limits_hit": s.get("limits_hit", {})}


def damage_against_radius(folder: Path, center: tuple[float, float] = (0.0, 0.0)
                          ) -> np.ndarray | None:
    """Length-weighted mean D per fixed radial bin (R_BINS) of one run's cracks.csv."""
    f = folder / "cracks.csv"
    if not f.is_file():
        return None
    rows = list(csv.DictReader(f.open()))
    if not rows:
        return None
    a = {k: np.array([float(r[k]) for r in rows]) for k in ("x0", "y0", "x1", "y1", "D")}
    L = np.hypot(a["x1"] - a["x0"], a["y1"] - a["y0"])
    r = np.hypot(0.5 * (a["x0"] + a["x1"]) - center[0], 0.5 * (a["y0"] + a["y1"]) - center[1])
    k = np.searchsorted(R_BINS, r, side="right") - 1
    ok = (k >= 0) & (k < len(R_BINS) - 1)
    n = len(R_BINS) - 1
    length = np.bincount(k[ok], weights=L[ok], minlength=n)
    with np.errstate(invalid="ignore"):
        return np.bincount(k[ok], weights=(L * a["D"])[ok], minlength=n) / length


def summarize(values: list[float]) -> dict[str, Any]:
    from fenics_rockfrac.ensemble import summarize as _s

    out = _s(values)
    lo, hi = out["ci95"]
    out["half"] = None if lo is None else 0.5 * (hi - lo)
    return out


def welch_half(a: dict[str, Any], b: dict[str, Any]) -> float | None:
    """Half-width of the 95 % interval of the difference of two means (Welch)."""
    from scipy import stats

    if not a["std"] or not b["std"] or a["n"] < 2 or b["n"] < 2:
        return None
    va, vb = a["std"] ** 2 / a["n"], b["std"] ** 2 / b["n"]
    dof = (va + vb) ** 2 / (va ** 2 / (a["n"] - 1) + vb ** 2 / (b["n"] - 1))
    return float(stats.t.ppf(0.975, dof) * math.sqrt(va + vb))


def run_case(name: str, case: dict[str, Any], levels: list[int], seeds: int,
             jobs: int, out: Path, extra: list[str]) -> list[dict[str, Any]]:
    rows = []
    for k in levels:
        lev = case["levels"][k]
        sets = [f"nucleation.model={case['model']}", f"scene.t_end={case['t_end']}",
                "output.png=false", "output.fields=false", *case.get("sets", []),
                *(f"{key}={v}" for key, v in lev.items()), *extra]
        folder = out / "runs" / name / f"level{k}"
        t0 = time.perf_counter()
        table = run_ensemble(case["scene"], seeds, folder, jobs=jobs, sets=sets, quiet=True)
        wall = time.perf_counter() - t0
        if table["failures"]:
            raise SystemExit(f"{name} level {k}: " + "; ".join(table["failures"][:2]))
        sc = load_scene(case["scene"], sets)
        area = reference_area(sc)
        members = [member_values(folder / "runs" / f"seed{i}", area) for i in range(seeds)]
        ok = [m for m in members if m is not None]
        walls = [m["wall_s"] for m in ok]
        row = {"level": k, "sets": lev, "h": sc.geometry.h, "seeds": seeds,
               "h_tip": sc.adapt.h_tip or 0.5 * sc.geometry.h, "runs": len(ok),
               "study_wall_s": wall, "area": area,
               "median_run_s": float(np.median(walls)) if ok else None,
               "slowest_run_s": float(np.max(walls)) if ok else None,
               "slowest_over_median": float(np.max(walls) / np.median(walls)) if ok else None,
               # the same from the step counts: what the mesh costs, free of machine noise
               "most_steps_over_median": (float(np.max([m["steps"] for m in ok])
                                                / np.median([m["steps"] for m in ok]))
                                          if ok else None),
               "median_cells": float(np.median([m["cells"] for m in ok])) if ok else None,
               "min_cell_over_h_tip": _finite_min([m["min_cell_over_h_tip"] for m in ok]),
               "min_angle_deg": _finite_min([m["min_angle_deg"] for m in ok]),
               "limits_hit": _limits(ok)}
        for st in (*STATS, *RADIAL, "crack_length_per_crack"):
            row[st] = summarize([m[st] for m in ok])
        if sc.geometry.kind == "wellbore":
            prof = [damage_against_radius(folder / "runs" / f"seed{i}") for i in range(seeds)]
            prof = [p for p in prof if p is not None]
            row["D_against_radius"] = {
                "r": (0.5 * (R_BINS[1:] + R_BINS[:-1])).tolist(),
                "mean_D": [None if not np.isfinite(v) else float(v)
                           for v in np.nanmean(np.array(prof), axis=0)] if prof else []}
        rows.append(row)
        print(f"{name} level {k} (h = {row['h']:g}): {len(ok)} runs, median "
              f"{row['median_run_s']:.0f} s, {row['nucleations_per_area']['mean']:.4g} "
              "nucleations / m^2", flush=True)
    return rows


def _finite_min(values: list[float]) -> float | None:
    x = [v for v in values if math.isfinite(v)]
    return float(min(x)) if x else None


def _limits(members: list[dict[str, Any]]) -> dict[str, float]:
    keys = sorted({k for m in members for k in m["limits_hit"]})
    return {k: float(np.mean([m["limits_hit"].get(k, 0) for m in members])) for k in keys}


def convergence(rows: list[dict[str, Any]], model: str) -> dict[str, Any]:
    """The change between the two finest levels against its allowance, per statistic."""
    if len(rows) < 2:
        return {}
    a, b = rows[-2], rows[-1]
    out: dict[str, Any] = {}
    for st in (*STATS, *(RADIAL if "fully_damaged_radius" in a and
                         a["fully_damaged_radius"]["n"] else ())):
        ma, mb = a[st]["mean"], b[st]["mean"]
        if ma is None or mb is None:
            out[st] = {"converged": None}
            continue
        half = welch_half(a[st], b[st])
        allow = max(half or 0.0, 0.15 * abs(mb))
        m0 = rows[0][st]["mean"]
        # a change inside a wide interval is not a settled value: say whether the three
        # levels still move one way, and by how much between the two finest
        out[st] = {"change": mb - ma, "ci95_of_change": half, "allowance": allow,
                   "converged": bool(abs(mb - ma) <= allow),
                   "relative_change": (mb - ma) / abs(mb) if mb else None,
                   "monotone_over_levels": (None if m0 is None
                                            else bool((ma - m0) * (mb - ma) > 0))}
    d = b["crack_direction_median_abs"]["mean"]
    out["direction_within_5_deg"] = None if d is None else bool(abs(d - WANT[model]) <= 5.0)
    return out


def plot_convergence(path: Path, results: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), len(STATS), figsize=(2.9 * len(STATS),
                                                                 2.6 * len(results)),
                             constrained_layout=True, squeeze=False)
    for i, (name, res) in enumerate(results.items()):
        rows = res["levels"]
        h = np.array([r["h"] for r in rows])
        for j, st in enumerate(STATS):
            ax = axes[i, j]
            m = np.array([np.nan if r[st]["mean"] is None else r[st]["mean"] for r in rows])
            e = np.array([0.0 if r[st]["half"] is None else r[st]["half"] for r in rows])
            ax.errorbar(h, m, yerr=e, fmt="o-", capsize=3)
            if st in ("crack_angle_median_abs", "crack_direction_median_abs"):
                ax.axhline(WANT[res["model"]], color="r", ls="--", lw=1)
            ax.set_xscale("log")
            ax.set_xticks(h, [f"{v:g}" for v in h])
            ax.minorticks_off()
            ax.invert_xaxis()
            ax.set_xlabel("h (m)")
            sets = ", ".join(res.get("sets", []))
            ax.set_title(f"{name}{' (' + sets + ')' if sets else ''}\n{st.replace('_', ' ')}",
                         fontsize=7)
            ax.tick_params(labelsize=7)
    fig.suptitle("crack statistics under refinement: mean and 95 % interval over seeds "
                 "(h_tip = h / 2)", fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def member_series(folder: Path, t: np.ndarray) -> dict[str, np.ndarray] | None:
    """One run's crack_series.csv on the time grid t.

    The body's mean compressive stress (-mean syy, MPa), the crack points' mean D and mean
    damage target D_t (0 before the first crack).
    """
    f = folder / "crack_series.csv"
    if not f.is_file():
        return None
    rows = list(csv.DictReader(f.open()))
    if not rows:
        return None
    a = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    return {"compression_MPa": np.interp(t, a["t"], -a["mean_syy"] / 1e6),
            "mean_D": np.interp(t, a["t"], a["mean_D"], left=0.0),
            "mean_D_target": np.interp(t, a["t"], a["mean_D_target"], left=0.0)}


def run_a0(level: int, seeds: int, jobs: int, out: Path,
           extra: list[str]) -> dict[str, Any]:
    base = CASES["rectangle-l2"]
    lev = base["levels"][level]
    res: dict[str, Any] = {"level": lev, "models": {}}
    t = np.linspace(0.0, base["t_end"], 151)
    for model in ("l2", "mc"):
        rows = []
        for A0 in A0S:
            sets = [f"nucleation.model={model}", f"nucleation.A0={A0}",
                    f"scene.t_end={base['t_end']}", "output.png=false", "output.fields=false",
                    *(f"{k}={v}" for k, v in lev.items()), *extra]
            folder = out / "runs" / "a0" / model / f"A0={A0:g}"
            if f"nucleation.A0={A0:g}" in base["sets"]:  # the convergence study's level
                folder = out / "runs" / f"rectangle-{model}" / f"level{level}"
            run_ensemble(base["scene"], seeds, folder, jobs=jobs, sets=sets, quiet=True)
            area = reference_area(load_scene(base["scene"], sets))
            members = [folder / "runs" / f"seed{i}" for i in range(seeds)]
            ok = [m for m in (member_values(f, area) for f in members) if m is not None]
            row: dict[str, Any] = {"A0": A0, "runs": len(ok), "limits_hit": _limits(ok)}
            for st in ("nucleations", "crack_length_per_crack", "fully_damaged_fraction",
                       "sliding_fraction"):
                row[st] = summarize([m[st] for m in ok])
            ser = [x for x in (member_series(f, t) for f in members) if x is not None]
            if ser:
                row["series"] = {"t": t.tolist(), **{k: np.mean([x[k] for x in ser],
                                                                axis=0).tolist()
                                                     for k in ser[0]}}
                late = t >= 2e-5  # after the ramp and the first meeting of the fronts
                for k in ser[0]:
                    row[f"late_mean_{k}"] = summarize([float(x[k][late].mean()) for x in ser])
            rows.append(row)
            print(f"A0 sweep {model} A0 = {A0:g}: {row['nucleations']['mean']} nucleations, "
                  f"D = 1 on {row['fully_damaged_fraction']['mean']}", flush=True)
        res["models"][model] = rows
    return res


def plot_wellbore_damage(path: Path, results: dict[str, Any]) -> None:
    """Paper 5.3: D against the radius per level (mean over seeds), the fully damaged zone."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = results.get("wellbore-mc")
    if not res:
        return
    fig, ax = plt.subplots(figsize=(6.0, 3.8), constrained_layout=True)
    for row in res["levels"]:
        prof = row.get("D_against_radius") or {}
        if not prof.get("mean_D"):
            continue
        D = np.array([np.nan if v is None else v for v in prof["mean_D"]], dtype=float)
        line, = ax.plot(prof["r"], D, "o-", label=f"h = {row['h']:g} m")
        fdr = row["fully_damaged_radius"]["mean"]
        if fdr is not None:
            ax.axvline(fdr, color=line.get_color(), ls="--", lw=0.8)
    ax.set_xlabel("distance from the bore axis (m)")
    ax.set_ylabel("length-weighted mean D")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8)
    ax.set_title("wellbore (MC): D against radius; dashed: fully damaged zone (mean over seeds)",
                 fontsize=9)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_a0_series(path: Path, res: dict[str, Any]) -> None:
    """The shielding mechanism: mean compressive stress and mean D_t against time per A0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = {"compression_MPa": "mean compressive stress -syy (MPa)",
             "mean_D_target": "mean damage target D_t on the cracks",
             "mean_D": "mean D on the cracks"}
    models = list(res["models"])
    fig, axes = plt.subplots(len(models), len(names), figsize=(4.0 * len(names),
                                                               3.0 * len(models)),
                             constrained_layout=True, squeeze=False)
    for i, model in enumerate(models):
        for j, (k, title) in enumerate(names.items()):
            ax = axes[i, j]
            for row in res["models"][model]:
                if "series" in row:
                    ax.plot(1e6 * np.asarray(row["series"]["t"]), row["series"][k],
                            label=f"A0 = {row['A0']:g}")
            ax.set_xlabel("t (us)")
            ax.set_title(f"{model}: {title}", fontsize=9)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("paper 5.2: does denser cracking (smaller A0) relax the load? (mean over seeds)",
                 fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_a0(path: Path, res: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ("nucleations", "crack_length_per_crack", "fully_damaged_fraction",
             "sliding_fraction")
    units = {"crack_length_per_crack": " (m)"}
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.1),
                             constrained_layout=True)
    for model, rows in res["models"].items():
        x = np.array([r["A0"] for r in rows])
        for ax, st in zip(axes, names, strict=True):
            m = np.array([np.nan if r[st]["mean"] is None else r[st]["mean"] for r in rows])
            e = np.array([0.0 if r[st]["half"] is None else r[st]["half"] for r in rows])
            ax.errorbar(x, m, yerr=e, fmt="o-", capsize=3, label=model)
            ax.set_xscale("log")
            ax.set_xlabel("A0 (m$^2$)")
            ax.set_title(st.replace("_", " ") + units.get(st, ""), fontsize=9)
    axes[0].legend()
    fig.suptitle("paper 5.2: the rectangle against the Weibull reference area A0 (mean and 95 % "
                 "interval over seeds)", fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_fig7(path: Path, out: Path, res: dict[str, Any]) -> None:
    """One seed's network per (model, A0), segments coloured by D (cracks.csv)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    models = list(res["models"])
    fig, axes = plt.subplots(len(models), len(A0S), figsize=(2.3 * len(A0S), 4.2 * len(models)),
                             constrained_layout=True, squeeze=False)
    lc = None
    for i, model in enumerate(models):
        for j, A0 in enumerate(A0S):
            ax = axes[i, j]
            f = out / "runs" / "a0" / model / f"A0={A0:g}" / "runs" / "seed0" / "cracks.csv"
            segs, D = [], []
            if f.is_file():
                for r in csv.DictReader(f.open()):
                    segs.append([(float(r["x0"]), float(r["y0"])),
                                 (float(r["x1"]), float(r["y1"]))])
                    D.append(float(r["D"]))
            lc = LineCollection(segs, array=np.array(D), cmap="plasma", linewidths=1.2)
            lc.set_clim(0, 1)
            ax.add_collection(lc)
            ax.plot([0, 0.08, 0.08, 0, 0], [0, 0, 0.16, 0.16, 0], "k-", lw=0.8)
            ax.set_xlim(-0.002, 0.082)
            ax.set_ylim(-0.002, 0.162)
            ax.set_aspect("equal")
            ax.set_xlabel("x (m)", fontsize=7)
            ax.set_ylabel("y (m)", fontsize=7)
            ax.tick_params(labelsize=6)
            ax.set_title(f"{model}, A0 = {A0:g} m$^2$\n{len(segs)} segments", fontsize=8)
    if lc is not None:
        fig.colorbar(lc, ax=axes, label="damage D", shrink=0.6)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _pm(st: dict[str, Any], digits: int = 3) -> str:
    """'mean ± half' of a summary, in ``digits`` significant figures ('-' without a mean)."""
    if st.get("mean") is None:
        return "-"
    m = f"{st['mean']:.{digits}g}"
    return m if st.get("half") is None else f"{m} ± {st['half']:.2g}"


def markdown_tables(results: dict[str, Any], a0: dict[str, Any] | None) -> str:
    """The tables of docs/results.md from the JSON: per case and level, and the A0 sweep."""
    out = ["| case | h (m) | runs | nucleations / m^2 | crack length / m^2 | fully damaged "
           "| sliding | whole-crack direction (deg) | median run (s) | slowest / median "
           "| smallest cell / h_tip |", "|" + "---|" * 11]
    for name, res in results.items():
        for r in res["levels"]:
            small = r.get("min_cell_over_h_tip")
            out.append(
                f"| {name} | {r['h']:g} | {r['runs']} | {_pm(r['nucleations_per_area'])} "
                f"| {_pm(r['crack_length_per_area'])} | {_pm(r['fully_damaged_fraction'], 2)} "
                f"| {_pm(r['sliding_fraction'], 2)} | {_pm(r['crack_direction_median_abs'])} "
                f"| {r['median_run_s']:.0f} | {r['slowest_over_median']:.2f} "
                f"| {'-' if small is None else f'{small:.3f}'} |")
    wb = [(r["h"], r) for r in results.get("wellbore-mc", {}).get("levels", [])]
    if wb:
        out += ["", "| wellbore-mc h (m) | fully damaged radius (m) | fringe width (m) "
                "| fringe mean D |", "|---|---|---|---|"]
        out += [f"| {h:g} | {_pm(r['fully_damaged_radius'])} | {_pm(r['fringe_width'])} "
                f"| {_pm(r['fringe_mean_D'], 2)} |" for h, r in wb]
    conv = ["", "| case | statistic | change between the two finest levels | allowance "
            "| converged |", "|---|---|---|---|---|"]
    for name, res in results.items():
        for st, c in res.get("convergence", {}).items():
            if isinstance(c, dict) and c.get("converged") is not None:
                conv.append(f"| {name} | {st} | {c['change']:.3g} | {c['allowance']:.3g} "
                            f"| {'yes' if c['converged'] else 'no'} |")
    if len(conv) > 3:
        out += conv
    if a0:
        out += ["", "| model | A0 (m^2) | runs | nucleations | crack length per crack (m) "
                "| fully damaged | sliding | late mean D_t |", "|" + "---|" * 8]
        for model, rows in a0["models"].items():
            for r in rows:
                dt = r.get("late_mean_mean_D_target", {})
                out.append(f"| {model} | {r['A0']:g} | {r['runs']} | {_pm(r['nucleations'])} "
                           f"| {_pm(r['crack_length_per_crack'])} "
                           f"| {_pm(r['fully_damaged_fraction'], 2)} "
                           f"| {_pm(r['sliding_fraction'], 2)} | {_pm(dt, 2)} |")
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", default="all",
                    choices=["rectangle", "wellbore", "a0", "all", *CASES])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--a0-level", type=int, default=1)
    ap.add_argument("--levels", default="0,1,2",
                    help="the levels to run now (comma-separated; the JSON keeps the others)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--tables", action="store_true",
                    help="only write tables.md from the JSON already there (runs nothing)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a scene override for every run (e.g. adapt.tip_radius=0.02)")
    ap.add_argument("--out", default="benchmarks/results/crack_convergence")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds, extra = args.seeds, []
    if args.quick:
        seeds, extra = 2, ["scene.t_end=1.5e-5"]
    extra = [*extra, *args.set]
    j_path = out / "convergence.json"
    results = json.loads(j_path.read_text()) if j_path.is_file() else {}
    a_path = out / "a0.json"
    if args.tables:
        a0 = json.loads(a_path.read_text()) if a_path.is_file() else None
        (out / "tables.md").write_text(markdown_tables(results, a0))
        print(f"wrote {out / 'tables.md'}")
        return
    want = {"rectangle": ["rectangle-l2", "rectangle-mc"], "wellbore": ["wellbore-mc"],
            "all": list(CASES), "a0": [], **{c: [c] for c in CASES}}[args.part]
    levels = [int(k) for k in args.levels.split(",")]
    for name in want:
        case = CASES[name]
        # rows of levels run before (same settings; each row says how many seeds it has) are
        # kept beside the new ones
        old = results.get(name, {})
        same = old.get("sets") == [*case.get("sets", []), *extra]
        kept = {r["level"]: r for r in old.get("levels", [])} if same else {}
        kept.update({r["level"]: r for r in run_case(name, case, levels, seeds, args.jobs,
                                                     out, extra)})
        rows = [kept[k] for k in sorted(kept)]
        results[name] = {"scene": case["scene"], "model": case["model"],
                         "seeds": max(r.get("seeds", 0) for r in rows),
                         "t_end": case["t_end"], "sets": [*case.get("sets", []), *extra],
                         "levels": rows,
                         "convergence": convergence(rows, case["model"])}
        j_path.write_text(json.dumps(results, indent=2) + "\n")
    if want:
        plot_convergence(out / "convergence.png", results)
        plot_wellbore_damage(out / "wellbore_damage.png", results)
    if args.part in ("a0", "all"):
        res = run_a0(args.a0_level, seeds, args.jobs, out, extra)
        a_path.write_text(json.dumps(res, indent=2) + "\n")
        plot_a0(out / "a0.png", res)
        plot_a0_series(out / "a0_series.png", res)
        plot_fig7(out / "fig7.png", out, res)
    print(f"wrote {out}/")


if __name__ == "__main__":
    main()
