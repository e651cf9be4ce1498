"""Ensembles of seeds: nucleation is random, so one run is one sample (paper §5.2 trends).

``rockfrac ensemble SCENE --seeds N [--jobs J] [--sweep KEY=v1,v2,...] [--set ...]`` runs
seeds 0..N-1 (``nucleation.seed``) for every value of the swept key, J runs at a time (each a
separate ``rockfrac run`` process, serial), in ``OUT/<key>=<value>/seed<i>/``. A member whose
summary.json says ``completed`` for the same scene is kept, not re-run, so an interrupted
ensemble continues where it stopped. ensemble.json holds, per swept value and statistic, the
mean, the sample standard deviation and the 95 % interval of the mean (Student t, N - 1);
ensemble.png plots them against the swept value.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["STATISTICS", "member_statistics", "run_ensemble", "summarize"]

STATISTICS = ("nucleations", "crack_segments", "crack_length", "fully_damaged_fraction",
              "sliding_fraction", "crack_angle_mean_abs", "crack_angle_median_abs",
              "crack_direction_median_abs", "branchings")


def member_statistics(summary: dict[str, Any]) -> dict[str, float]:
    """The ensemble statistics of one run's summary.json (NaN where a run has no cracks)."""
    out = {k: float(summary.get(k, math.nan)) for k in (*STATISTICS[:5], "branchings")}
    for k, table, key in (("crack_angle_mean_abs", "crack_angle_deg", "mean_abs"),
                          ("crack_angle_median_abs", "crack_angle_deg", "median_abs"),
                          ("crack_direction_median_abs", "crack_direction_deg", "median_abs")):
        v = (summary.get(table) or {}).get(key)
        out[k] = float(v) if v is not None else math.nan
    return out


def summarize(values: list[float]) -> dict[str, Any]:
    """Mean, sample std and the 95 % Student-t interval of the mean of the finite values."""
    from scipy import stats

    x = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    n = int(x.size)
    if n == 0:
        return {"n": 0, "mean": None, "std": None, "ci95": [None, None]}
    mean = float(x.mean())
    if n == 1:
        return {"n": 1, "mean": mean, "std": None, "ci95": [None, None]}
    std = float(x.std(ddof=1))
    half = float(stats.t.ppf(0.975, n - 1)) * std / math.sqrt(n)
    return {"n": n, "mean": mean, "std": std, "ci95": [mean - half, mean + half]}


def _parse_sweep(sweep: str | None) -> tuple[str | None, list[str]]:
    from fenics_rockfrac.errors import SceneError

    if sweep is None:
        return None, [""]
    key, sep, vals = sweep.partition("=")
    values = [v.strip() for v in vals.split(",") if v.strip()]
    if not sep or not key.strip() or not values:
        raise SceneError(f"--sweep {sweep!r}: expected KEY=v1,v2,... (e.g. nucleation.A0=1,0.1)")
    return key.strip(), values


def run_ensemble(scene: str, seeds: int, out: Path, jobs: int = 1, sets: list[str] | None = None,
                 sweep: str | None = None, quiet: bool = False) -> dict[str, Any]:
    """Run the ensemble (see the module docstring) and write ensemble.json and ensemble.png.

    Every scene of the ensemble is validated before any run starts.
    """
    from fenics_rockfrac.errors import SceneError
    from fenics_rockfrac.scene import load_scene

    sets = list(sets or [])
    if seeds < 1:
        raise SceneError(f"--seeds {seeds}: at least 1")
    if jobs < 1:
        raise SceneError(f"--jobs {jobs}: at least 1")
    key, values = _parse_sweep(sweep)
    members = []
    for val in values:
        extra = [f"{key}={val}"] if key else []
        base = load_scene(scene, [*sets, *extra])  # refuses bad input before any work
        if not base.nucleation.enabled:
            raise SceneError(f"ensemble {scene}: nucleation.enabled is false, so every seed "
                             "gives the same run")
        for i in range(seeds):
            folder = out / (f"{key}={val}" if key else "runs") / f"seed{i}"
            members.append((val, i, folder, [*sets, *extra, f"nucleation.seed={i}"],
                            base.name))
    out.mkdir(parents=True, exist_ok=True)

    def one(m: tuple[str, int, Path, list[str], str]) -> dict[str, Any]:
        val, i, folder, mset, name = m
        done = folder / "summary.json"
        if done.is_file() and _same_scene(folder, scene, mset):
            s = json.loads(done.read_text())
            if s.get("status") == "completed" and s.get("scene") == name:
                return s  # a finished member of this very scene: kept
        cmd = [sys.executable, "-m", "fenics_rockfrac.cli", "run", scene, "--out", str(folder),
               "--overwrite", "--no-progress"]
        for kv in mset:
            cmd += ["--set", kv]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            msg = (r.stderr.strip().splitlines() or ["(no message)"])[-1]
            return {"status": f"failed (exit {r.returncode}): {msg}"}
        if not quiet:
            print(f"  {key or 'run'}={val} seed {i}: done", flush=True)
        return json.loads(done.read_text())

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        results = list(pool.map(one, members))
    table: dict[str, Any] = {"scene": scene, "seeds": seeds, "sweep_key": key, "sets": sets,
                             "values": {}}
    failures = []
    for val in values:
        runs = [(m, r) for m, r in zip(members, results, strict=True) if m[0] == val]
        ok = [member_statistics(r) for _, r in runs if r.get("status") == "completed"]
        failures += [f"{key}={val} seed {m[1]}: {r['status']}" for m, r in runs
                     if r.get("status") != "completed"]
        table["values"][val] = {"runs": len(ok),
                                **{s: summarize([o[s] for o in ok]) for s in STATISTICS}}
    table["failures"] = failures
    from fenics_rockfrac.io import atomic_write_text

    atomic_write_text(out / "ensemble.json", json.dumps(table, indent=2) + "\n")
    _plot(out / "ensemble.png", table)
    return table


def _same_scene(folder: Path, scene: str, sets: list[str]) -> bool:
    """Whether the run in ``folder`` was of the scene ``scene`` with ``sets`` (same hash)."""
    from fenics_rockfrac.scene import SceneError, load_scene, scene_hash

    try:
        there = load_scene(str(folder / "scene.toml"))
    except (SceneError, OSError):
        return False
    return scene_hash(there) == scene_hash(load_scene(scene, sets))


def _plot(path: Path, table: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    vals = list(table["values"])
    key = table["sweep_key"]
    try:
        xs = np.array([float(v) for v in vals])
        labels = None
    except ValueError:
        xs, labels = np.arange(len(vals), dtype=float), vals
    names = ("nucleations", "crack_length", "fully_damaged_fraction", "sliding_fraction",
             "crack_angle_median_abs")
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.2),
                             constrained_layout=True)
    for ax, name in zip(axes, names, strict=True):
        m = [table["values"][v][name]["mean"] for v in vals]
        lo = [table["values"][v][name]["ci95"][0] for v in vals]
        hi = [table["values"][v][name]["ci95"][1] for v in vals]
        mm = np.array([np.nan if a is None else a for a in m], dtype=float)
        err = np.array([[0 if a is None or b is None else b - a for a, b in zip(lo, m,
                                                                               strict=True)],
                        [0 if a is None or b is None else a - b for a, b in zip(hi, m,
                                                                               strict=True)]],
                       dtype=float)
        ax.errorbar(xs, mm, yerr=np.abs(err), fmt="o-", capsize=3)
        if labels is None and np.all(xs > 0) and xs.max() / xs.min() > 20:
            ax.set_xscale("log")
        if labels is not None:
            ax.set_xticks(xs, labels)
        ax.set_xlabel(key or "")
        ax.set_title(name.replace("_", " "), fontsize=9)
    fig.suptitle(f"{table['scene']}: mean and 95 % interval over {table['seeds']} seeds",
                 fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)
