"""What the form cache saves at a crack run's rebuilds (``fenics_rockfrac.formcache``).

Runs the compressed rectangle (l2, A0 = 0.01, h = 10 mm, to 40 us) with the global step and
with LTS, each with the form cache and without it (every form compiled by ``fem.form``), and
writes the crack checks' timings (``crack_timings``: checks, rebuilds, the network's test, the
rebuilds' wall time) and whether the two runs agree bitwise (state and energies).

    python benchmarks/rebuild_cost.py [--repeat 3] [--out benchmarks/results/rebuild_cost]
    python benchmarks/rebuild_cost.py --part memo [--repeat 3]

writes rebuild.json (medians over the repeats). ``--part memo`` times the network's test
instead, with the repair memos (``remesh.quality.EditMemo``) and without
(``MEMO_ENABLED = False``), on the rectangle at h = 5 mm to 40 us and the wellbore at
h = 10 mm to 20 us (seed 0, the global step), and checks the runs are bitwise equal;
writes memo.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

import fenics_rockfrac.formcache as fc
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene

SETS = ["scene.t_end=4e-5", "geometry.h=0.01", "nucleation.model=l2", "nucleation.A0=0.01",
        "output.png=false", "output.fields=false"]


def one(lts: bool, cache: bool) -> tuple[dict[str, Any], Any]:
    """One run: its timings, and the run for the bitwise comparison."""
    fc.ENABLED = cache
    sc = load_scene("compression-rectangle", [*SETS, f"numerics.lts={str(lts).lower()}"])
    res = run_scene(sc, None, progress=False)
    return {"wall_s": res["wall_s"], **res["crack_timings"]}, res


MEMO_SCENES = {
    "rectangle": ("compression-rectangle", ["nucleation.model=l2", "nucleation.A0=0.01",
                                            "geometry.h=0.005", "scene.t_end=4e-5"]),
    "wellbore": ("wellbore-blast", ["nucleation.model=mc", "geometry.h=0.01",
                                    "geometry.h_bore=0.003", "geometry.outer_radius=0.40",
                                    "scene.t_end=2e-5"]),
}


def memo_part(repeat: int, out_dir: Path) -> None:
    """The network's test with and without the repair memos, alternating; memo.json."""
    import fenics_rockfrac.remesh.quality as q

    out: dict[str, Any] = {"repeat": repeat}
    for name, (scene, sets) in MEMO_SCENES.items():
        runs: dict[bool, list[dict[str, Any]]] = {True: [], False: []}
        last: dict[bool, Any] = {}
        for _ in range(repeat):
            for on in (True, False):
                q.MEMO_ENABLED = on
                sc = load_scene(scene, [*sets, "nucleation.seed=0", "output.png=false",
                                        "output.fields=false"])
                last[on] = res = run_scene(sc, None, progress=False)
                runs[on].append({"wall_s": res["wall_s"], **res["crack_timings"]})
        q.MEMO_ENABLED = True
        a, b = last[True], last[False]
        same = bool(np.array_equal(a.method.y, b.method.y) and a["energies"] == b["energies"])
        med = {c: {k: float(np.median([r[k] for r in runs[c]])) for k in runs[c][0]}
               for c in (True, False)}
        out[name] = {"sets": sets, "with_memo": med[True], "without_memo": med[False],
                     "bitwise_equal": same,
                     "network_speedup": med[False]["network_s"] / med[True]["network_s"]}
        print(name, med, same, flush=True)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "memo.json").write_text(json.dumps(out, indent=1))


def main() -> None:
    """Each method with and without the cache, ``--repeat`` times; rebuild.json."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--part", choices=["cache", "memo"], default="cache")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/rebuild_cost"))
    args = ap.parse_args()
    if args.part == "memo":
        memo_part(args.repeat, args.out)
        return
    out: dict[str, Any] = {"sets": SETS, "repeat": args.repeat}
    for lts in (False, True):
        runs: dict[bool, list[dict[str, Any]]] = {True: [], False: []}
        last: dict[bool, Any] = {}
        for _ in range(args.repeat):
            for cache in (True, False):
                t, last[cache] = one(lts, cache)
                runs[cache].append(t)
        a, b = last[True], last[False]
        same = bool(np.array_equal(a.method.y, b.method.y) and a["energies"] == b["energies"])
        med = {c: {k: float(np.median([r[k] for r in runs[c]])) for k in runs[c][0]}
               for c in (True, False)}
        out["lts" if lts else "global"] = {
            "with_cache": med[True], "without_cache": med[False], "bitwise_equal": same,
            "rebuild_speedup": med[False]["rebuild_s"] / med[True]["rebuild_s"]}
        print("lts" if lts else "global", med, same, flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "rebuild.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
