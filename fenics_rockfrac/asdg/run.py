"""Run a scene with the aSDG solver: the same outputs as the other methods.

The front is made flat at the output times (numerics.dt apart when given, else 20 equal
intervals): there the per-triangle traces are a DG state, from which the energies, the probes,
the fields (output.fields: fields.bp at every output time), the error against an exact
solution and the final figure come exactly as for DG-RK.
numerics.cfl is the pitcher's safety factor: the fraction (< 1) of the causal front slope.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.asdg.solver import ASDGSolver, output_times
from fenics_rockfrac.diagnostics import EnergyHistory, Probes, StateViews
from fenics_rockfrac.io import plot_state, write_csv, write_json
from fenics_rockfrac.problem import Elastodynamics
from fenics_rockfrac.scene import SceneError

__all__ = ["run_asdg"]


def run_asdg(scene: dict[str, Any], out: Path | str | None, comm: MPI.Comm = MPI.COMM_WORLD,
             progress: bool = True) -> dict[str, Any]:
    """Run a validated scene with numerics.method = 'asdg'.

    Writes summary.json, energy.csv and probes.csv (and final.png when output.png) to ``out``
    (None: write nothing).

    Args:
        scene: The validated scene.
        out: Output folder, or None.
        comm: Communicator (one rank only).
        progress: Show a progress bar.

    Returns:
        The summary dictionary.
    """
    num = scene["numerics"]
    if not 0 < num["cfl"] < 1:
        raise SceneError(f"numerics.cfl = {num['cfl']:g}: for method 'asdg' it is the fraction "
                         "of the causal front slope; use 0 < cfl < 1")
    if comm.size > 1:
        raise SceneError("numerics.method = 'asdg' runs in serial only (use one MPI rank)")
    wall0 = time.perf_counter()
    outdir = Path(out) if out is not None else None
    if outdir is not None:
        outdir.mkdir(parents=True, exist_ok=True)
    pb = Elastodynamics(scene, comm)
    try:
        solver = ASDGSolver(pb, safety=float(num["cfl"]))
    except ValueError as e:
        raise SceneError(str(e)) from None
    t_end = scene["scene"]["t_end"]
    times = output_times(t_end, num["dt"])
    views = StateViews(pb.W)
    pr = scene["probes"]
    probes = Probes(views, [p["name"] for p in pr], np.array([p["x"] for p in pr]).reshape(-1, 2))
    y = solver.state()
    views.update(y)
    kin0, str0 = pb.energies(y)
    kinds = {part.kind for part, n in zip(pb.parts, pb._part_counts[:-1], strict=True) if n}
    rows = [(0.0, kin0, str0, 0.0, 0.0, 0.0)]
    gaps: list[tuple[float, ...]] = []  # t, min, mean, max gap, mean D (all interfaces)

    def record_gap(t: float) -> None:
        if scene["interface"]:
            g = solver.gap
            gaps.append((t, float(g.min()), float(g.mean()), float(g.max()),
                         float(solver.D.mean())))

    record_gap(0.0)
    probes.record(0.0)
    writer = None
    if outdir is not None and scene["output"]["fields"]:  # fields at every flat-front time
        from fenics_rockfrac.io import FieldWriter

        writer = FieldWriter(outdir / "fields.bp", views.v, views.sigma)
        writer.write(0.0)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(times), desc=scene["scene"]["name"], unit="output", leave=False)
    status, t = "running", 0.0
    solve_s = 0.0
    try:
        for target in times:
            s0 = time.perf_counter()
            solver.advance(float(target))
            solve_s += time.perf_counter() - s0
            t = float(target)
            y = solver.state()
            views.update(y)
            kin, strain = pb.energies(y)
            if not math.isfinite(kin + strain):
                raise FloatingPointError(f"non-finite energy at t = {t:.6g} s")
            # what the boundary fluxes do not account for is the upwind dissipation
            rows.append((t, kin, strain, solver.work, solver.radiated,
                         (kin0 + str0) + solver.work + solver.radiated - (kin + strain)))
            probes.record(t)
            record_gap(t)
            if writer is not None:
                writer.write(t)
            if bar is not None:
                bar.update(1)
        status = "completed"
    except Exception as e:
        status = f"failed: {e}"
        raise
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
        kin, strain = pb.energies(y)
        n_el = solver.elements
        summary: dict[str, Any] = {
            "scene": scene["scene"]["name"], "status": status, "method": "asdg", "t_end": t_end,
            "t": t, "outputs": len(times), "steps": solver.pitcher.tents,  # one step = one tent
            "tents": solver.pitcher.tents,
            "spacetime_elements": n_el, "safety": float(num["cfl"]), "cells": pb.num_cells,
            "dofs": pb.num_dofs, "degree": pb.degree, "ranks": comm.size, "h_min": pb.h_min,
            "energies": {"kinetic": kin, "strain": strain, "total": kin + strain,
                         "initial": kin0 + str0, "work": solver.work,
                         "radiated": solver.radiated,
                         "dissipated": (kin0 + str0) + solver.work + solver.radiated
                         - (kin + strain)},
            "solve_s": solve_s,
            "us_per_element": 1e6 * solve_s / n_el if n_el else math.nan,
            "model": ["spacetime:volume", "spacetime:front", "spacetime:vertical:bonded",
                      *sorted(f"spacetime:vertical:{k}" for k in kinds)],
        }
        if gaps:
            summary["interfaces"] = {"min_gap": gaps[-1][1], "mean_gap": gaps[-1][2],
                                     "max_gap": gaps[-1][3], "mean_D": gaps[-1][4],
                                     "mode_iterations": solver.mode_iterations,
                                     "tents_unconverged_modes": solver.mode_unconverged}
        if pb.error_form is not None:
            summary["error_energy_rel"] = pb.error(y, t)
            summary["error_velocity_rel"] = pb.error(y, t, "velocity")
        summary["wall_s"] = time.perf_counter() - wall0
        if outdir is not None:
            header, data = probes.table()
            write_csv(outdir / "probes.csv", header, data, comm)
            write_csv(outdir / "energy.csv", EnergyHistory.header, np.array(rows), comm)
            if gaps:
                write_csv(outdir / "interfaces.csv",
                          ["t", "min_gap", "mean_gap", "max_gap", "mean_D"], np.array(gaps), comm)
            if scene["output"]["png"]:
                plot_state(outdir / "final.png", views.v, views.sigma,
                           f"{scene['scene']['name']} (aSDG P{pb.degree})  t = {t:.4g} s")
            write_json(outdir / "summary.json", summary, comm)
    summary["_probes"] = probes
    summary["_history"] = np.array(rows)
    summary["_problem"] = pb
    summary["_solver"] = solver
    summary["_gaps"] = np.array(gaps).reshape(-1, 5)
    summary["_state"] = y
    return summary
