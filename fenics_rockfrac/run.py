"""Run one scene: build the problem, step it, write every output.

Whatever happens during stepping (an exception, Ctrl-C), the probes, the energy history and a
summary with ``status`` are written for what was computed.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.diagnostics import EnergyHistory, Probes, StateViews
from fenics_rockfrac.io import FieldWriter, plot_state, write_csv, write_json
from fenics_rockfrac.problem import Elastodynamics
from fenics_rockfrac.scene import SceneError
from fenics_rockfrac.timestepping import ExplicitRK

__all__ = ["choose_dt", "run_scene"]


def choose_dt(pb: Elastodynamics, t_end: float) -> tuple[float, int]:
    """Step size and count: numerics.dt if given (refused above the limit), else cfl * limit."""
    num = pb.scene["numerics"]
    limit = pb.dt_limit
    if num["method"] == "dg-rk" and num["cfl"] > 1:
        raise SceneError(
            f"numerics.cfl = {num['cfl']:g} exceeds the explicit stability limit (cfl <= 1: "
            f"dt <= {limit:.4g} s for RK{pb.rk_order}, degree {pb.degree}); use an implicit "
            "method (numerics.method = 'dg-slab' or 'cg-newmark') for larger steps")
    if num["dt"] > 0:
        if num["dt"] > limit and num["method"] == "dg-rk":
            raise SceneError(
                f"numerics.dt = {num['dt']:.4g} s exceeds the explicit stability limit "
                f"{limit:.4g} s (RK{pb.rk_order}, degree {pb.degree}, smallest cell "
                f"{pb.h_min:.3g} m, c_d = {pb.c_max:.4g} m/s); use numerics.dt <= {limit:.4g}"
                " or numerics.dt = 0 with numerics.cfl")
        dt = num["dt"]
    else:
        dt = num["cfl"] * limit
    n = max(1, math.ceil(t_end / dt - 1e-12))
    return t_end / n, n


def _step_target(pb: Elastodynamics) -> float:
    """The step the scene asks for on the current mesh.

    cfl * limit, or numerics.dt capped at the limit (a modified mesh can lower the limit below
    a fixed dt).
    """
    num = pb.scene["numerics"]
    return num["cfl"] * pb.dt_limit if num["dt"] <= 0 else min(num["dt"], pb.dt_limit)


def run_scene(scene: dict[str, Any], out: Path | str | None, comm: MPI.Comm = MPI.COMM_WORLD,
              progress: bool = True, resume: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run a validated scene and write its outputs to ``out`` (None: write nothing).

    Args:
        scene: The validated scene.
        out: Output folder, or None.
        comm: Communicator.
        progress: Show a progress bar (rank 0).
        resume: A checkpoint (:func:`fenics_rockfrac.checkpoint.load_checkpoint`) to continue.

    Returns:
        The summary dictionary (also written as out/summary.json).
    """
    if scene["numerics"]["method"] == "cg-newmark":
        return run_cg(scene, out, comm, progress)
    if scene["numerics"]["method"] == "asdg":
        from fenics_rockfrac.asdg.run import run_asdg

        return run_asdg(scene, out, comm, progress)
    wall0 = time.perf_counter()
    outdir = Path(out) if out is not None else None
    if outdir is not None and comm.rank == 0:
        outdir.mkdir(parents=True, exist_ok=True)
    pb = Elastodynamics(scene, comm)
    t_end = scene["scene"]["t_end"]
    dt, nsteps = choose_dt(pb, t_end)
    views = StateViews(pb.W)
    pr = scene["probes"]
    probes = Probes(views, [p["name"] for p in pr],
                    np.array([p["x"] for p in pr]).reshape(-1, 2))
    outcfg = scene["output"]
    y = pb.initial_state()
    views.update(y)
    itf = pb.interfaces
    if scene["numerics"]["method"] == "dg-slab":
        from fenics_rockfrac.timestepping.slab import DGSlab

        rk: Any = DGSlab(pb, scene["numerics"]["q"], scene["numerics"]["solver"])
    else:
        rk = ExplicitRK(pb.rk_order, pb.new_vector, pb.rhs, pb.rates, stage=pb.q.x,
                        aux=pb.aux_rate if itf is not None else None)
    hist = EnergyHistory()
    kin0, str0 = pb.energies(y)
    step0 = 0
    t = 0.0
    nuc = None
    if scene["nucleation"]["enabled"]:  # strengths from the patches of the unmodified mesh
        from fenics_rockfrac.cracks import make_nucleation

        nuc = make_nucleation(pb, scene)
    # t = t_base + (step - step_base) dt; a mesh modification that lowers the stable step
    # re-divides the rest of the run (t_base, step_base move there)
    t_base, step_base = 0.0, 0
    if resume is None:
        hist.record(0.0, kin0, str0, rk)
        probes.record(0.0)
    else:
        from fenics_rockfrac.checkpoint import restore

        meta = resume["meta"]
        if nuc is not None:
            if "nucleation" not in meta:
                raise SceneError("--resume: the checkpoint holds no crack network (written "
                                 "by a run without nucleation?)")
            from fenics_rockfrac.cracks import set_node_coordinates

            set_node_coordinates(pb, resume["node_ids"], resume["node_xy"])
            nuc.load_state(pb, meta["nucleation"], resume["node_ids"], resume["node_xy"])
            if nuc.cracks:
                pb, rk, views, probes = _rebuild(pb, rk, probes, scene, nuc.cracks)
                itf = pb.interfaces
            dt, nsteps = float(meta["dt"]), int(meta["nsteps"])
            t_base, step_base = float(meta["t_base"]), int(meta["step_base"])
        elif not math.isclose(meta["dt"], dt, rel_tol=1e-12):
            raise SceneError(f"--resume: the checkpoint's dt {meta['dt']:.6g} s differs from "
                             f"this run's {dt:.6g} s (scene changed?)")
        restore(resume, pb, y)
        rk.integrals = dict(meta["integrals"])
        hist.rows = [tuple(r) for r in resume["history"]]
        kin0, str0 = hist.rows[0][1], hist.rows[0][2]
        probes.times = [float(r[0]) for r in resume["probes"]]
        probes.rows = [np.array(r[1:]) for r in resume["probes"]]
        step0, t = int(meta["step"]), float(meta["t"])
        views.update(y)
    base_scene = scene
    writer = None
    if outdir is not None and outcfg["fields"] and nuc is None:  # nucleation: fields at the end
        writer = FieldWriter(outdir / "fields.bp", views.v, views.sigma)
        writer.write(t)
    status = "running"
    step = step0
    last_ckpt = time.perf_counter()
    bar = None
    if progress and comm.rank == 0:
        from tqdm import tqdm

        bar = tqdm(total=nsteps, initial=step0, desc=scene["scene"]["name"], unit="step",
                   leave=False)
    try:
        step = step0
        while step < nsteps:
            step += 1
            rk.step(t, y, dt)
            t = t_base + (step - step_base) * dt
            if itf is not None:
                pb.q.x.array[:] = y
                pb.set_time(t)
                itf.after_step(dt, rk.aux_increment)
            if nuc is not None and step % scene["nucleation"]["every"] == 0 and step < nsteps:
                moves0 = nuc.moves
                cracked = nuc.check(pb, y, t)
                moved = cracked or nuc.moves != moves0
                if cracked:  # same mesh (vertices moved), new cracks: rebuild
                    pb, rk, views, probes = _rebuild(pb, rk, probes, base_scene, nuc.cracks)
                    itf = pb.interfaces
                elif moved:  # vertices moved only: the probes find their cells again
                    probes = _relocate(probes, views)
                target = _step_target(pb)
                if moved and (dt > target or dt < 0.8 * target):  # unstable, or wasteful
                    n2 = max(1, math.ceil((t_end - t) / target - 1e-12))
                    t_base, step_base, dt = t, step, (t_end - t) / n2
                    nsteps = step + n2
                    if bar is not None:
                        bar.total = nsteps
                rk.integrals["remesh"] = nuc.remesh_energy
            kin, strain = pb.energies(y)
            _check_health(pb, y, kin + strain, kin0 + str0, rk, step, t)
            hist.record(t, kin, strain, rk)
            if step % outcfg["probe_every"] == 0 or step == nsteps:
                views.update(y)
                probes.record(t)
            if writer is not None and outcfg["every"] and step % outcfg["every"] == 0:
                views.update(y)
                writer.write(t)
            if outdir is not None and step < nsteps and _checkpoint_due(outcfg, step, last_ckpt,
                                                                        comm):
                from fenics_rockfrac.checkpoint import save_checkpoint

                save_checkpoint(outdir, pb, y, rk, step, t, dt, hist.array(), probes,
                                nucleation=nuc, extra={"nsteps": nsteps, "t_base": t_base,
                                                       "step_base": step_base})
                last_ckpt = time.perf_counter()
            if bar is not None:
                bar.update(1)
        status = "completed"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    except Exception as e:  # keep what was computed, then re-raise
        status = f"failed: {e}"
        raise
    finally:
        if bar is not None:
            bar.close()
        views.update(y)
        kin, strain = pb.energies(y)
        summary: dict[str, Any] = {
            "scene": scene["scene"]["name"],
            "status": status,
            "t_end": t_end,
            "t": t,
            "steps": step,
            "dt": dt,
            "dt_limit": pb.dt_limit,
            "cells": pb.num_cells,
            "dofs": pb.num_dofs,
            "degree": pb.degree,
            "rk_order": pb.rk_order,
            "ranks": comm.size,
            "h_min": pb.h_min,
            "energies": {
                "kinetic": kin,
                "strain": strain,
                "total": kin + strain,
                "initial": kin0 + str0,
                "work": rk.work,
                "radiated": rk.radiated,
                "dissipated": rk.dissipated,
                "remesh": rk.integrals.get("remesh", 0.0),
                "balance_residual": (kin + strain) - (kin0 + str0) - rk.work - rk.radiated
                + rk.dissipated - rk.integrals.get("remesh", 0.0),
            },
            "model": pb.model_terms(),
        }
        if nuc is not None:
            crack_table = _crack_outputs(summary, nuc, pb, y, scene, outdir, t)
        if itf is not None:
            summary["energies"]["friction"] = rk.integrals.get("friction", 0.0)
            summary["energies"]["interface_dissipated"] = rk.integrals.get(
                "interface_dissipated", 0.0)
            pb.q.x.array[:] = y
            summary["interfaces"] = itf.stats()
        if pb.error_form is not None:
            summary["error_energy_rel"] = pb.error(y, t)
            summary["error_velocity_rel"] = pb.error(y, t, "velocity")
        summary["wall_s"] = comm.allreduce(time.perf_counter() - wall0, op=MPI.MAX)
        if outdir is not None:
            if writer is None and outcfg["fields"] and nuc is not None:
                writer = FieldWriter(outdir / "fields.bp", views.v, views.sigma)
            if writer is not None:
                if outcfg["every"] == 0 or nsteps % outcfg["every"] != 0:
                    writer.write(t)
                writer.close()
            header, data = probes.table()
            write_csv(outdir / "probes.csv", header, data, comm)
            write_csv(outdir / "energy.csv", EnergyHistory.header, hist.array(), comm)
            if itf is not None and itf.history:
                times = hist.array()[1: len(itf.history) + 1, :1]
                write_csv(outdir / "interfaces.csv", ["t", *itf.history_header()],
                          np.column_stack([times, np.array(itf.history)]), comm)
            if outcfg["png"]:
                plot_state(outdir / "final.png", views.v, views.sigma,
                           f"{scene['scene']['name']}  t = {t:.4g} s")
            write_json(outdir / "summary.json", summary, comm)
    summary["_probes"] = probes
    summary["_history"] = hist.array()
    summary["_problem"] = pb
    summary["_state"] = y
    summary["_nucleation"] = nuc
    if nuc is not None:
        summary["_cracks"] = crack_table
    return summary


def _crack_outputs(summary: dict[str, Any], nuc: Any, pb: Elastodynamics, y: np.ndarray,
                   scene: dict[str, Any], outdir: Path | None, t: float) -> dict[str, Any]:
    """Crack statistics into the summary; cracks.csv, nucleations.csv and the crack figures."""
    from fenics_rockfrac import crackstats
    from fenics_rockfrac.interface.strength import fracture_angle

    spec = scene["nucleation"]
    ref, center = spec["angle_from"], _angle_center(scene)
    summary.update({"effective_stress": spec["model"], "A0": spec["A0"], "seed": spec["seed"],
                    "nucleations": len(nuc.events), "crack_growths": nuc.growths,
                    "coalescences": nuc.coalescences, "mesh_moves": nuc.moves,
                    "min_angle_deg": nuc.min_angle if nuc.moves else None,
                    "min_angle_floor_deg": spec["min_angle"]})
    table: dict[str, Any] = {"length": np.zeros(0)}
    itf = pb.interfaces
    first = len(scene["interface"])
    if itf is not None and len(itf.specs) > first:
        pb.q.x.array[:] = y
        table = crackstats.segment_table(itf, first)
        summary.update(crackstats.crack_summary(table, ref, center))
    else:
        summary.update({"crack_segments": 0, "crack_length": 0.0,
                        "fully_damaged_fraction": 0.0, "sliding_fraction": 0.0,
                        "crack_angle_deg": {"reference": ref, "mean_abs": None,
                                            "median_abs": None, "std": None}})
    try:
        predicted = math.degrees(fracture_angle(spec["model"], spec["k"]))
    except ValueError:  # a user-registered model: no closed form
        predicted = None
    summary["predicted_angle_deg"] = predicted
    if outdir is None:
        return table
    if pb.comm.rank == 0:
        rows = [[i, e["t"], e["vertex"], e["theta_deg"], e["s_eff"], e["sigma_bar"],
                 e["strength"]] for i, e in enumerate(nuc.events)]
        write_csv(outdir / "nucleations.csv", ["crack", "t", "vertex", "theta_deg", "s_eff",
                                               "sigma_bar", "strength"],
                  np.array(rows).reshape(-1, 7), MPI.COMM_SELF)
        if table["length"].size:
            crackstats.write_table(outdir / "cracks.csv", table, ref, center)
    if scene["output"]["png"] and table["length"].size:
        crackstats.plot_cracks(outdir, pb, table, f"{scene['scene']['name']}  t = {t:.4g} s",
                               ref, center, predicted)
    return table


def _angle_center(scene: dict[str, Any]) -> tuple[float, float]:
    """Centre of the radial angle reference: nucleation.center, else the geometry's centre."""
    c = scene["nucleation"]["center"]
    if c is not None:
        return float(c[0]), float(c[1])
    g = scene["geometry"]
    if g["kind"] == "rectangle":
        return g["origin"][0] + 0.5 * g["width"], g["origin"][1] + 0.5 * g["height"]
    return float(g["origin"][0]), float(g["origin"][1])


def _check_health(pb: Elastodynamics, y: np.ndarray, energy: float, energy0: float, rk: Any,
                  step: int, t: float) -> None:
    """Stop at once on a non-finite state or on energy growing beyond the work supplied.

    The bound allows 0.1 % of (initial energy + |work| + |radiated|) for the time scheme's own
    balance residual (orders of magnitude below that in a healthy run); an unstable run grows
    exponentially past it within a few steps. Names the step, the time and the worst cell.
    """
    supplied = energy0 + rk.work + rk.radiated
    scale = energy0 + abs(rk.work) + abs(rk.radiated)
    bad = not math.isfinite(energy)
    if not bad and energy <= supplied + 1e-3 * scale + 1e-300:
        return
    nc = pb.num_cells_owned
    yc = np.abs(y[pb.W.dofmap.list[:nc]])
    worst = np.where(np.isfinite(yc), yc, np.inf).max(axis=1) if nc else np.zeros(0)
    local = (float(worst.max()), pb.comm.rank) if nc else (-1.0, pb.comm.rank)
    val, rank = pb.comm.allreduce(local, op=MPI.MAXLOC)
    where = None
    if pb.comm.rank == rank and nc:
        from dolfinx import mesh as dmesh

        c = int(np.argmax(worst))
        mid = dmesh.compute_midpoints(pb.msh, 2, np.array([c], dtype=np.int32))[0]
        where = (int(pb.msh.topology.original_cell_index[c]), float(mid[0]), float(mid[1]))
    where = pb.comm.bcast(where, root=rank)
    what = ("non-finite state" if bad else
            f"energy {energy:.6g} above initial energy + work {supplied:.6g}")
    raise FloatingPointError(f"{what} at step {step}, t = {t:.6g} s, largest in cell {where[0]} "
                             f"at ({where[1]:.4g}, {where[2]:.4g}); the last checkpoint is kept")


def _rebuild(pb: Elastodynamics, rk: Any, probes: Probes, scene: dict[str, Any],
             cracks: list[dict[str, Any]]) -> tuple[Any, Any, Any, Any]:
    """The problem with the scene's interfaces and the cracks, on the same mesh.

    The state, the facet fields at every point that existed before and the integrals carry
    over.
    """
    from fenics_rockfrac.checkpoint import interface_point_coordinates
    from fenics_rockfrac.scene import validate

    raw = dict(scene)
    raw["interface"] = [*scene["interface"], *cracks]
    pb2 = Elastodynamics(validate(raw), pb.comm, mesh=pb.msh)
    if pb2.W.dofmap.index_map.size_local != pb.W.dofmap.index_map.size_local:
        raise RuntimeError("rebuild changed the dof layout")
    old, itf = pb.interfaces, pb2.interfaces
    if old is not None and itf is not None:
        index = {(round(a, 12), round(b, 12)): i
                 for i, (a, b) in enumerate(interface_point_coordinates(old))}
        for j, (a, b) in enumerate(interface_point_coordinates(itf)):
            i = index.get((round(a, 12), round(b, 12)))
            if i is not None:
                for name in ("D", "eta", "gap", "s_bar"):
                    getattr(itf, name).x.array[j] = getattr(old, name).x.array[i]
        ncol = len(itf.history_header())
        itf.history = [list(r) + [np.nan] * (ncol - len(r)) for r in old.history]
    elif itf is not None:
        itf.history = []
    rk2 = ExplicitRK(pb2.rk_order, pb2.new_vector, pb2.rhs, pb2.rates, stage=pb2.q.x,
                     aux=pb2.aux_rate if itf is not None else None)
    rk2.integrals = dict(rk.integrals)
    views = StateViews(pb2.W)
    return pb2, rk2, views, _relocate(probes, views)


def _relocate(probes: Probes, views: StateViews) -> Probes:
    """The probes located again on the (modified) mesh, their records kept."""
    probes2 = Probes(views, probes.names, probes.points[:, :2])
    probes2.times, probes2.rows = probes.times, probes.rows
    return probes2


def _checkpoint_due(outcfg: dict[str, Any], step: int, last: float, comm: MPI.Comm) -> bool:
    """Checkpoint every output.checkpoint_every steps or output.checkpoint_seconds (wall)."""
    n, secs = outcfg["checkpoint_every"], outcfg["checkpoint_seconds"]
    due = bool(n) and step % n == 0
    if secs > 0:  # the same decision on every rank
        due = due or bool(comm.allreduce(time.perf_counter() - last >= secs, op=MPI.LOR))
    return due


def run_cg(scene: dict[str, Any], out: Path | str | None, comm: MPI.Comm = MPI.COMM_WORLD,
           progress: bool = True) -> dict[str, Any]:
    """Run a scene with the CG-Newmark baseline; same outputs as :func:`run_scene`.

    The step is numerics.dt, or cfl * h_min / c_d (the CG Courant number; Newmark average
    acceleration is unconditionally stable, so any cfl runs).
    """
    import basix.ufl
    from dolfinx import fem

    from fenics_rockfrac.cg import CGNewmark
    from fenics_rockfrac.forms import cg_newmark as CGF

    wall0 = time.perf_counter()
    outdir = Path(out) if out is not None else None
    if outdir is not None and comm.rank == 0:
        outdir.mkdir(parents=True, exist_ok=True)
    cg = CGNewmark(scene, comm)
    num = scene["numerics"]
    t_end = scene["scene"]["t_end"]
    dt = num["dt"] if num["dt"] > 0 else num["cfl"] * cg.h_min / cg.c_max
    nsteps = max(1, math.ceil(t_end / dt - 1e-12))
    dt = t_end / nsteps
    cg.setup(dt)
    cg.initial_state()
    p = cg.degree
    T = fem.functionspace(cg.msh, basix.ufl.element("DG", "triangle", max(p - 1, 0),
                                                    shape=(2, 2)))
    sig = fem.Function(T, name="stress")
    sig_expr = fem.Expression(CGF.stress(cg.u, cg.mat.lam, cg.mat.mu),
                              T.element.interpolation_points)

    class Views:
        v = cg.v
        sigma = sig

    def refresh() -> None:
        sig.interpolate(sig_expr)

    refresh()
    pr = scene["probes"]
    probes = Probes(Views, [q["name"] for q in pr], np.array([q["x"] for q in pr]).reshape(-1, 2))
    probes.record(0.0)
    kin0, str0 = cg.energies()
    rows = [(0.0, kin0, str0, 0.0, 0.0, 0.0)]
    w_int = r_int = 0.0
    pw0 = cg.power(0.0)
    t = 0.0
    status = "running"
    step = 0
    try:
        for step in range(1, nsteps + 1):
            cg.step(t)
            t = step * dt
            pw1 = cg.power(t)
            w_int += 0.5 * dt * (pw0[0] + pw1[0])  # trapezoid: second order like the scheme
            r_int += 0.5 * dt * (pw0[1] + pw1[1])
            pw0 = pw1
            kin, strain = cg.energies()
            if not math.isfinite(kin + strain):
                raise FloatingPointError(f"non-finite energy at step {step}, t = {t:.6g} s")
            rows.append((t, kin, strain, w_int, r_int,
                         w_int + r_int - (kin + strain - kin0 - str0)))
            if step % scene["output"]["probe_every"] == 0 or step == nsteps:
                refresh()
                probes.record(t)
        status = "completed"
    except Exception as e:
        status = f"failed: {e}"
        raise
    finally:
        kin, strain = cg.energies()
        summary: dict[str, Any] = {
            "scene": scene["scene"]["name"], "status": status, "method": "cg-newmark",
            "t_end": t_end, "t": t, "steps": step if status != "completed" else nsteps,
            "dt": dt, "cells": cg.num_cells, "dofs": cg.num_dofs, "degree": p,
            "ranks": comm.size, "h_min": cg.h_min,
            "energies": {"kinetic": kin, "strain": strain, "total": kin + strain,
                         "initial": kin0 + str0, "work": w_int, "radiated": r_int,
                         "dissipated": w_int + r_int - (kin + strain - kin0 - str0),
                         "balance_residual": 0.0},
            "model": cg.terms,
        }
        if cg.geo.has_exact_solution:
            summary["error_energy_rel"] = cg.error(t)
            summary["error_velocity_rel"] = cg.error(t, "velocity")
        summary["wall_s"] = comm.allreduce(time.perf_counter() - wall0, op=MPI.MAX)
        if outdir is not None:
            header, data = probes.table()
            write_csv(outdir / "probes.csv", header, data, comm)
            write_csv(outdir / "energy.csv", EnergyHistory.header, np.array(rows), comm)
            if scene["output"]["png"]:
                plot_state(outdir / "final.png", cg.v, sig,
                           f"{scene['scene']['name']} (CG-Newmark P{p})  t = {t:.4g} s")
            write_json(outdir / "summary.json", summary, comm)
    summary["_probes"] = probes
    summary["_history"] = np.array(rows)
    summary["_problem"] = cg
    return summary
