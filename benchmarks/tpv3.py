"""Self-convergence of the built-in TPV3-like rupture (``tpv3-2d``) at three resolutions.

Each level runs the scene with h halved (structured mesh, p = 1, RK4, cfl 0.8) to t_end and
keeps its run folder (rupture.csv, fault_stations.csv, rupture.png) and a member JSON as soon
as it finishes, so a restarted study skips finished levels. Reported per level: the rupture
time and final slip at the on-fault stations (4.5, 7.5, 12 km), the rupture speed between 4.5
and 12 km, the largest slip rate over the last step anywhere on the fault (below 1 mm/s:
slip has stopped), the fracture energy and the energy residual, the wall time. Between
levels: the differences to the next finer level, their ratio and the observed rate
log2(|f_1 - f_2| / |f_2 - f_3|) (Richardson, from three levels).

    python benchmarks/tpv3.py [--h 1000 500 250] [--t-end 18] [--set KEY=VALUE ...]
        [--out benchmarks/results/tpv3_final]

writes member_h<h>.json per level (run folders under runs/), tpv3.json and tpv3.png (rupture
time and slip along the fault at every level). The studies in benchmarks/results:

- ``tpv3``: rupture times, h = 1000 ... 125 m, in a 40 x 20 km domain to 12 s (rupture times
  do not depend on the domain: equal to 1e-4 s in 100 x 60 km; the slip there has not
  stopped, so its slips are not final)::

      python benchmarks/tpv3.py --h 1000 500 250 125 --t-end 12 --set geometry.width=40000 \
          --set geometry.height=20000 --set "geometry.origin=[-20000,-10000]" \
          --out benchmarks/results/tpv3

  Costs on one core: 26 s, 44 s, 3.5 min, 42 min.
- ``tpv3_final``: the final slip, h = 1000, 500, 250 m, in the scene's 100 x 60 km domain
  to its t_end = 18 s (slip stopped everywhere): the defaults above. Costs on one core: about
  1 min, 6 min and 45 min.
- ``tpv3_domain``: h = 1000 m in 160 x 100 km to 18 s, the check that the scene's domain
  does not change the final slip (``--h 1000 --set geometry.width=160000 --set
  geometry.height=100000 --set "geometry.origin=[-80000,-50000]" --out ...``).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from fenics_rockfrac.run import run_scene
from fenics_rockfrac.rupture import read_rupture
from fenics_rockfrac.scene import load_scene

STATIONS = (4500.0, 7500.0, 12000.0)


def member(h: float, t_end: float, sets: list[str], out: Path) -> dict[str, Any]:
    """One level: run it (unless its member JSON exists) and read its rupture table."""
    path = out / f"member_h{h:g}.json"
    if path.is_file():
        done: dict[str, Any] = json.loads(path.read_text())
        return done
    run_dir = out / "runs" / f"h{h:g}"
    t0 = time.perf_counter()
    sc = load_scene("tpv3-2d", [f"geometry.h={h}", f"scene.t_end={t_end}", *sets])
    res = run_scene(sc, run_dir, progress=False)
    wall = time.perf_counter() - t0
    r = read_rupture(run_dir / "rupture.csv")
    x, rt, slip = r["x"], r["rupture_time"], r["slip"]
    at = {f"{s:g}": {"rupture_time": float(np.interp(s, x, rt)),
                     "slip": float(np.interp(s, x, slip))} for s in STATIONS}
    speed = (STATIONS[-1] - STATIONS[0]) / (at[f"{STATIONS[-1]:g}"]["rupture_time"]
                                           - at[f"{STATIONS[0]:g}"]["rupture_time"])
    e = res["energies"]
    g = sc.geometry
    rec = {"h": h, "t_end": t_end, "domain": [g.width, g.height], "wall_s": wall,
           "steps": res["steps"], "cells": res["cells"],
           "stations": at, "rupture_speed_4.5_12km": speed,
           "ruptured": [float(np.nanmin(np.where(np.isfinite(rt), x, np.nan))),
                        float(np.nanmax(np.where(np.isfinite(rt), x, np.nan)))],
           "max_final_slip_rate": float(np.max(r["final_slip_rate"])),
           "x_max_final_slip_rate": float(x[np.argmax(r["final_slip_rate"])]),
           "fracture": e.get("fracture"), "friction": e.get("friction"),
           "prestress_work": e.get("prestress_work"),
           "balance_residual_rel": e["balance_residual"] / e["prestress_work"],
           "profile": {"x": x.tolist(), "rupture_time": [None if not math.isfinite(v) else v
                                                        for v in rt.tolist()],
                       "slip": slip.tolist()}}
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_strict(rec), indent=1))
    return rec


def _strict(obj: Any) -> Any:
    """Strict JSON: NaN (a station the rupture never reached) becomes null."""
    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_strict(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def convergence(levels: list[dict[str, Any]]) -> dict[str, Any]:
    """Differences to the next finer level and the observed rate, per station quantity."""
    out: dict[str, Any] = {}
    for s in (f"{s:g}" for s in STATIONS):
        for q in ("rupture_time", "slip"):
            f = [lv["stations"][s][q] for lv in levels]
            d = [None if a is None or b is None else abs(a - b)
                 for a, b in zip(f, f[1:], strict=False)]
            rate = (math.log2(d[0] / d[1]) if len(d) > 1 and d[0] and d[1] else None)
            out[f"{s}.{q}"] = {"values": f, "differences": d, "rate": rate}
    return out


def plot(levels: list[dict[str, Any]], path: Path) -> None:
    """Rupture time and final slip along the fault, one line per level."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    for lv in levels:
        p = lv["profile"]
        x = np.asarray(p["x"]) / 1e3
        rt = np.array([np.nan if v is None else v for v in p["rupture_time"]])
        a.plot(x, rt, "-", label=f"h = {lv['h']:g} m")
        b.plot(x, p["slip"], "-", label=f"h = {lv['h']:g} m")
    a.set_ylabel("rupture time (s)")
    b.set_ylabel("final slip (m)")
    b.set_xlabel("along-fault x (km)")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend()
    a.set_title("tpv3-2d: self-convergence")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    """Run the levels (each written when done), then tpv3.json and tpv3.png."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, nargs="+", default=[1000.0, 500.0, 250.0])
    ap.add_argument("--t-end", type=float, default=18.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/tpv3_final"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    levels = []
    for h in sorted(args.h, reverse=True):
        levels.append(member(h, args.t_end, args.set, args.out))
        print(f"h = {h:g} m done ({levels[-1]['wall_s']:.0f} s)", flush=True)
    summary = {"levels": [{k: v for k, v in lv.items() if k != "profile"} for lv in levels],
               "convergence": convergence(levels) if len(levels) >= 2 else {}}
    (args.out / "tpv3.json").write_text(json.dumps(_strict(summary), indent=1))
    plot(levels, args.out / "tpv3.png")


if __name__ == "__main__":
    main()
