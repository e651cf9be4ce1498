"""Speed-accuracy study (same as `rockfrac bench`): error against wall time for every method.

    python benchmarks/speed_accuracy.py [--quick] [--out benchmarks/results/speed_accuracy]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import fenics_rockfrac  # noqa: F401
from fenics_rockfrac.study import run_study

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="benchmarks/results/speed_accuracy")
    args = ap.parse_args()
    run_study(Path(args.out), quick=args.quick)
