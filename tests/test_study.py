"""The speed-accuracy study's front problem measures what it claims."""

import numpy as np
import pytest
from mpi4py import MPI

from fenics_rockfrac.study import METHODS, run_front


def test_front_error_falls_with_h_for_dg_and_cg():
    methods = dict(METHODS)
    for label in ("DG-RK p=2", "CG-Newmark P2"):
        coarse = run_front(methods[label], 0.01, MPI.COMM_WORLD)
        fine = run_front(methods[label], 0.005, MPI.COMM_WORLD)
        assert fine["error"] < 0.7 * coarse["error"], label
        assert 0.0 <= fine["overshoot"] < 0.05  # the front is resolved, not ringing


def test_time_to_error_interpolates_in_log_log_and_bounds_the_rest():
    from fenics_rockfrac.study import time_to_error

    rows = [{"problem": "front", "method": "DG-RK p=2", "cells": c, "setup_s": 0.0,
             "stepping_s": t, "error": e} for c, t, e in ((10, 1.0, 0.2), (40, 8.0, 0.02),
                                                         (160, 64.0, 0.002))]
    (t,) = time_to_error(rows)
    assert t["10%"]["s"] == pytest.approx(8.0 ** (np.log(0.5) / np.log(0.1)))
    assert t["1%"]["s"] == pytest.approx(8.0 * 8.0 ** (np.log(0.5) / np.log(0.1)))
    assert t["0.1%"] == {"s": 64.0, "bound": "more than"} and t["min_error"] == 0.002
    rows[0]["error"] = 0.05
    assert time_to_error(rows)[0]["10%"] == {"s": 1.0, "bound": "at most"}


def test_quick_study_writes_every_table(tmp_path):
    """What `rockfrac bench --quick` runs: every method, the three problems, the tables."""
    import json

    from fenics_rockfrac.study import LEVELS, run_study

    data = run_study(tmp_path, quick=True)
    assert {r["problem"] for r in data["rows"]} == {"plane-wave", "front", "graded"}
    lts = [r for r in data["rows"] if "LTS" in r["method"]]
    assert lts and all(r["problem"] == "graded" for r in lts)
    for r in lts:  # the same discretisation as the global step, on the graded mesh
        glob = next(g for g in data["rows"] if g["problem"] == "graded" and g["h"] == r["h"]
                    and g["method"] == r["method"].replace(" LTS", ""))
        assert r["error"] == pytest.approx(glob["error"], rel=0.02)
    assert all(r["setup_s"] > 0 and r["stepping_s"] > 0 for r in data["rows"])
    assert len(data["time_to_error"]) == len({(r["problem"], r["method"])
                                               for r in data["rows"]})
    saved = json.loads((tmp_path / "study.json").read_text())
    assert saved["levels"] == list(LEVELS)
    md = (tmp_path / "study.md").read_text()
    assert "| 10 % | 1 % | 0.1 % |" in md and (tmp_path / "study.png").stat().st_size > 10_000
