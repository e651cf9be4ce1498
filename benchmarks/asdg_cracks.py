"""aSDG with cracks against DG-RK: the crack statistics of both paper scenes, 8 seeds each.

The cases and statistics of :mod:`crack_convergence` (rectangle l2 and MC at A0 = 0.01 to
40 us, wellbore MC to 20 us), at the levels given by ``--levels`` (default: the two coarsest),
each run as an ensemble under ``numerics.method = "dg-rk"`` and ``"asdg"`` with the same seeds
and the same code. A statistic agrees when the difference of the two means lies inside the
95 % interval of the difference (Welch); ``intervals_overlap`` says whether the two methods'
own 95 % intervals overlap (the weaker reading of "within the 95 % intervals"). With six
statistics at several levels, a few Welch disagreements are expected by chance alone (each
comparison of two equal methods fails with probability 5 %). Per run it also records the
wall time (median over the seeds) and aSDG's tents, spacetime elements and rebuilds, so the
cost of the two methods on the adapted crack meshes is read off the same runs.

    python benchmarks/asdg_cracks.py [--cases rectangle-l2 rectangle-mc wellbore-mc]
        [--levels 0 1] [--seeds 8] [--jobs 2] [--out benchmarks/results/asdg_cracks]

writes asdg_cracks.json and asdg_cracks.png (every statistic, both methods, with intervals).
A finished member is kept when the script is restarted (the ensemble's rule).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from crack_convergence import CASES, STATS, run_case, welch_half  # noqa: E402

METHODS = ("dg-rk", "asdg")


def compare(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Per statistic: the difference of the means, its 95 % interval, agreement."""
    out: dict[str, Any] = {}
    for st in STATS:
        ma, mb = a[st]["mean"], b[st]["mean"]
        if ma is None or mb is None:
            out[st] = {"agree": None}
            continue
        half = welch_half(a[st], b[st])
        diff = mb - ma
        ia, ib = a[st]["ci95"], b[st]["ci95"]
        overlap = None if None in (*ia, *ib) else bool(ia[0] <= ib[1] and ib[0] <= ia[1])
        out[st] = {"difference": diff, "ci95_of_difference": half,
                   "relative": diff / abs(ma) if ma else None,
                   "agree": None if half is None else bool(abs(diff) <= half),
                   "intervals_overlap": overlap}
    return out


def asdg_costs(folder: Path, seeds: int) -> dict[str, float | None]:
    """Medians over the seeds of aSDG's tents, elements, rebuilds and cost per element."""
    rows = []
    for i in range(seeds):
        p = folder / "runs" / f"seed{i}" / "summary.json"
        if p.is_file():
            s = json.loads(p.read_text())
            rows.append([s.get("tents"), s.get("spacetime_elements"), s.get("rebuilds"),
                         s.get("us_per_element")])
    if not rows:
        return {}
    a = np.array(rows, dtype=float)
    return dict(zip(("tents", "spacetime_elements", "rebuilds", "us_per_element"),
                    (float(np.median(c)) for c in a.T), strict=True))


def plot(path: Path, results: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results)
    fig, axes = plt.subplots(len(names), len(STATS), figsize=(2.9 * len(STATS),
                                                              2.6 * len(names)),
                             constrained_layout=True, squeeze=False)
    for i, name in enumerate(names):
        res = results[name]
        for j, st in enumerate(STATS):
            ax = axes[i, j]
            for method, dx, c in (("dg-rk", -0.08, "C0"), ("asdg", 0.08, "C3")):
                rows = res[method]
                h = np.array([r["h"] for r in rows])
                m = np.array([np.nan if r[st]["mean"] is None else r[st]["mean"] for r in rows])
                e = np.array([r[st]["half"] or 0.0 for r in rows])
                ax.errorbar(h * (1 + dx), m, yerr=e, fmt="o-", color=c, capsize=3,
                            label=method if (i == 0 and j == 0) else None)
            ax.set_xscale("log")
            ax.set_xlabel("h (m)")
            ax.set_title(f"{name}\n{st.replace('_', ' ')}", fontsize=8)
            ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("crack statistics, DG-RK and aSDG (mean and 95 % interval, 8 seeds)",
                 fontsize=9)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--levels", nargs="+", type=int, default=[0, 1])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="benchmarks/results/asdg_cracks")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    j_path = out / "asdg_cracks.json"
    results = json.loads(j_path.read_text()) if j_path.is_file() else {}
    for name in args.cases:
        case = CASES[name]
        levels = [case["levels"][k] for k in args.levels]
        res: dict[str, Any] = {"scene": case["scene"], "model": case["model"],
                               "seeds": args.seeds, "t_end": case["t_end"],
                               "sets": case.get("sets", [])}
        for method in METHODS:
            res[method] = run_case(f"{name}-{method}", case, levels, args.seeds, args.jobs,
                                   out, [f"numerics.method={method}"])
        res["asdg_costs"] = [asdg_costs(out / "runs" / f"{name}-asdg" / f"level{k}",
                                        args.seeds) for k in range(len(levels))]
        res["comparison"] = [compare(a, b) for a, b in zip(res["dg-rk"], res["asdg"],
                                                            strict=True)]
        res["wall_ratio_asdg_over_dgrk"] = [
            (b["median_run_s"] / a["median_run_s"]
             if a["median_run_s"] and b["median_run_s"] else math.nan)
            for a, b in zip(res["dg-rk"], res["asdg"], strict=True)]
        results[name] = res
        j_path.write_text(json.dumps(results, indent=2) + "\n")
        for k, c in enumerate(res["comparison"]):
            bad = [st for st, v in c.items() if v["agree"] is False]
            print(f"{name} level {args.levels[k]}: "
                  f"{'all agree' if not bad else 'differ: ' + ', '.join(bad)}; wall aSDG / "
                  f"DG-RK {res['wall_ratio_asdg_over_dgrk'][k]:.2f}", flush=True)
    plot(out / "asdg_cracks.png", results)
    print(f"wrote {out}/")


if __name__ == "__main__":
    main()
