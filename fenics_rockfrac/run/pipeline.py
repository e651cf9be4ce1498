"""One run pipeline for every method: set-up, stepping, crack checks, health, checkpoints.

:func:`run_scene` builds the :class:`~fenics_rockfrac.domain.Domain` and the scene's method
from the registry, divides t_end into steps of the size the method asks for, and after every
step records the budget (and probes and fields when due), checks health, runs the crack check
when due (the method continues on the modified domain; the rest of the run is re-divided to
its new step) and writes a checkpoint when due. Whatever happens during stepping (an
exception, Ctrl-C, SIGTERM), the outputs and a summary with ``status`` are written for what
was computed; a signal is acted on between steps, on every rank together, and held back while
the outputs are written (:mod:`~fenics_rockfrac.run.interrupt`). Nothing is written before
the method is built (a run stopped or refused during its set-up leaves the folder as it was).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.diagnostics import InterfaceLog
from fenics_rockfrac.domain import Domain, build_mesh
from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.forms.user import Extensions
from fenics_rockfrac.methods.base import DGStateMethod, Method
from fenics_rockfrac.methods.registry import METHODS, method_class, refuse_unsupported
from fenics_rockfrac.run import interrupt
from fenics_rockfrac.run.health import check_health
from fenics_rockfrac.run.recorder import Recorder, wall_time
from fenics_rockfrac.scene import Scene, scene_hash

if TYPE_CHECKING:
    from fenics_rockfrac.cracks.driver import CrackDriver
    from fenics_rockfrac.diagnostics import Probes

__all__ = ["ResolutionWarning", "RunResult", "StepPlan", "run_scene"]


@dataclass
class StepPlan:
    """Steps of equal size to t_end, re-divided when the method's step changes.

    t = t_base + (step - step_base) dt; a re-division moves (t_base, step_base) to now.
    """

    t_end: float
    dt: float = 0.0
    nsteps: int = 0
    t_base: float = 0.0
    step_base: int = 0

    def divide(self, t: float, step: int, target: float) -> None:
        """Equal steps no larger than ``target`` from (t, step) to t_end."""
        n = max(1, math.ceil((self.t_end - t) / target - 1e-12))
        self.t_base, self.step_base, self.dt = t, step, (self.t_end - t) / n
        self.nsteps = step + n

    def time(self, step: int) -> float:
        """The time after ``step`` steps (t_end exactly after the last)."""
        if step == self.nsteps:
            return self.t_end
        return self.t_base + (step - self.step_base) * self.dt

    def adapt(self, t: float, step: int, target: float) -> bool:
        """Re-divide if the current step is unstable (> target) or wasteful (< 0.8 target)."""
        if self.dt > target or self.dt < 0.8 * target:
            self.divide(t, step, target)
            return True
        return False


@dataclass
class RunResult:
    """What a run returns: its summary (also summary.json) and the objects behind it.

    ``interface_log`` holds the interface samples of interfaces.csv
    (:class:`~fenics_rockfrac.diagnostics.InterfaceLog`). ``result["key"]`` reads
    ``summary["key"]``. ``extra["timings"]``: wall time (s) of the
    meshing (``mesh_s``), the method's set-up (``method_s``: spaces, forms and their JIT),
    everything before the first step (``setup_s``, both included) and the stepping
    (``stepping_s``: steps, records, crack checks, checkpoints), on this rank.
    """

    summary: dict[str, Any]
    method: Method
    probes: Probes
    history: np.ndarray
    cracks: CrackDriver | None = None
    crack_table: dict[str, Any] | None = None
    out: Path | None = None
    interface_log: InterfaceLog | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> Any:
        return self.summary[key]

    def __contains__(self, key: str) -> bool:
        return key in self.summary

    @property
    def state(self) -> np.ndarray | None:
        """The final DG state (DG-state methods)."""
        return self.method.state_vector()


def _build(scene: Scene, comm: MPI.Comm, extensions: Extensions | None,
           timings: dict[str, float], mesh: Any = None) -> Method:
    refuse_unsupported(scene, comm.size)
    cls = method_class(scene.numerics.method)
    if extensions and not cls.capabilities().user_terms:
        takes = ", ".join(repr(n) for n, e in METHODS.items() if e.capabilities.user_terms)
        raise SetupError(f"numerics.method = {scene.numerics.method!r} does not take user "
                         f"terms; methods that do: {takes}")
    t0 = time.perf_counter()
    msh = build_mesh(scene, comm) if mesh is None else mesh
    t1 = time.perf_counter()
    method = cls(Domain.from_scene(scene, comm, mesh=msh), extensions)
    if scene.nucleation.enabled and not isinstance(method, DGStateMethod):
        raise SetupError(f"numerics.method = {scene.numerics.method!r}: nucleation: only for "
                         "methods with a DG state (a DGStateMethod)")
    timings.update(mesh_s=t1 - t0, method_s=time.perf_counter() - t1)
    return method


def run_scene(scene: Scene, out: Path | str | None = None, comm: MPI.Comm = MPI.COMM_WORLD,
              progress: bool = True, resume: dict[str, Any] | None = None,
              extensions: Extensions | None = None, max_cells: int | None = None,
              mesh: Any = None, max_steps: int | None = None,
              on_start: Callable[[], None] | None = None) -> RunResult:
    """Run a validated scene and write its outputs to ``out`` (None: write nothing).

    Args:
        scene: The validated scene.
        out: Output folder, or None.
        comm: Communicator.
        progress: Show a progress bar (rank 0).
        resume: A checkpoint (:func:`~fenics_rockfrac.run.checkpoint.load_checkpoint`).
        extensions: User terms of the form (:mod:`fenics_rockfrac.forms.user`).
        max_cells: Refuse a mesh estimated above this many cells, before meshing (None: what
            fits in half of the available memory, :mod:`fenics_rockfrac.run.budget`).
        mesh: A DOLFINx triangle mesh of the scene's geometry to run on instead of the one
            the scene's ``[geometry]`` makes (its boundary sides are found by position).
        max_steps: Refuse a run of more steps than this, estimated before meshing and counted
            once the method is built (None:
            :data:`~fenics_rockfrac.run.budget.DEFAULT_MAX_STEPS`).
        on_start: Called on every rank once the method is built and before anything is
            written to ``out`` (the command line clears an earlier run's outputs there).

    Returns:
        The :class:`RunResult`.
    """
    from fenics_rockfrac.run.budget import check_cell_budget, check_planned_steps, check_steps

    check_cell_budget(scene, max_cells)
    check_steps(scene, max_steps)
    wall0 = time.perf_counter()
    outdir = Path(out) if out is not None else None
    if outdir is not None and comm.rank == 0:
        outdir.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}  # wall time of the phases (RunResult.extra, rank 0's)
    method = _build(scene, comm, extensions, timings, mesh)
    interrupt.poll(comm)  # a signal during the set-up: stop before anything is written
    plan = StepPlan(scene.scene.t_end)
    plan.divide(0.0, 0, method.target_dt())
    if method.counts_planned_steps:  # aSDG's steps are its flat fronts, not its tents
        check_planned_steps(plan.nsteps, plan.dt, plan.t_end, max_steps)
    notes = _time_resolution(scene, method, plan, comm) if resume is None else []
    with interrupt.held():  # from the first output on, a signal stops at the first step
        if on_start is not None:
            on_start()
        cracks = None
        if scene.nucleation.enabled:  # strengths from the patches of the unmodified mesh
            from fenics_rockfrac.cracks.driver import CrackDriver

            assert isinstance(method, DGStateMethod)  # refused in _build otherwise
            cracks = CrackDriver(method)
        rec = Recorder(method, outdir)  # crack runs too: the writer moves with the mesh
        step, t = 0, 0.0
        if resume is not None:  # the plan as the checkpoint left it
            step, t = _resume(resume, scene, method, cracks, rec, plan)
            notes = _time_resolution(scene, method, plan, comm)
        rec.start(method, t, resumed=resume is not None)
        run = _Stepper(scene, method, cracks, rec, plan, outdir, progress)
        run.notes = notes
        if resume is not None:
            run.kept = (step, t)
    status = "running"
    failure: Exception | None = None
    t_step = time.perf_counter()
    timings["setup_s"] = t_step - wall0
    try:
        step, t = run.loop(step, t)
        status = "completed"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    except Exception as e:  # keep what was computed, then re-raise
        status = f"failed: {e}"
        failure = e
        raise
    finally:
        step, t = run.step, run.t
        timings["stepping_s"] = time.perf_counter() - t_step
        result = _finish_reporting(failure, scene, method, cracks, rec, plan, status, step, t,
                                   wall0, outdir, notes)
        result.extra["timings"] = timings
    return result


def _finish_reporting(failure: Exception | None, *args: Any) -> RunResult:
    """:func:`_finish` with signals held back.

    If the run failed and finishing fails too (its state half rebuilt), the run's own error
    is the one raised.
    """
    with interrupt.shielded():  # a signal now would lose the summary: held back
        try:
            return _finish(*args)
        except Exception:
            if failure is not None:
                raise failure from None
            raise


class _Stepper:
    """The step loop (kept apart so that the run's state survives an exception)."""

    def __init__(self, scene: Scene, method: Method, cracks: CrackDriver | None, rec: Recorder,
                 plan: StepPlan, outdir: Path | None, progress: bool) -> None:
        self.scene, self.method, self.cracks, self.rec, self.plan = (scene, method, cracks, rec,
                                                                      plan)
        self.outdir, self.progress = outdir, progress
        self.step, self.t = 0, 0.0
        self.hash = scene_hash(scene)
        self.notes: list[str] = []  # the loads the step does not resolve
        self.kept: tuple[int, float] | None = None  # (step, t) of this run's last checkpoint

    def loop(self, step: int, t: float) -> tuple[int, float]:
        method, plan, rec, cracks = self.method, self.plan, self.rec, self.cracks
        self.step, self.t = step, t
        comm = method.domain.comm
        bar = _progress_bar(self.scene.name, plan.t_end, t) if (
            self.progress and comm.rank == 0) else None
        step0, clock0 = step, time.perf_counter()
        last_ckpt = time.perf_counter()
        try:
            while self.step < plan.nsteps:
                interrupt.poll(comm)  # a signal on any rank stops every rank here
                # a step is whole or not taken: a signal during it is acted on at the next
                # poll, so the state, the step count and the tables the outputs are written
                # from always agree
                with interrupt.held():
                    before = method.before_step()
                    method.step(self.t, plan.dt)
                    method.after_step(plan.dt, before)
                    self.step += 1
                    self.t = plan.time(self.step)
                    if cracks is not None and cracks.due(self.step, plan.nsteps, self.t, plan.dt):
                        if cracks.check(_dg_state(method, "nucleation"), self.t):
                            rec.relocate(method)
                            plan.adapt(self.t, self.step, method.target_dt())
                    energy = method.energies()
                    try:
                        check_health(method, sum(energy), rec.energy0, self.step, self.t)
                    except FloatingPointError as e:
                        raise FloatingPointError(f"{e}{self.failure_note()}") from None
                    rec.after_step(method, self.step, self.t, plan.nsteps, energy)
                    if self.outdir is not None and self.step < plan.nsteps and _checkpoint_due(
                            self.scene.output, self.step, last_ckpt, comm):
                        self.checkpoint()
                        last_ckpt = time.perf_counter()
                    if bar is not None:
                        rate = (self.step - step0) / max(time.perf_counter() - clock0, 1e-9)
                        bar.set_postfix_str(f"step {self.step}, {rate:.3g} steps/s", refresh=False)
                        bar.update(self.t - bar.n)
        finally:
            if bar is not None:
                bar.close()
        return self.step, self.t

    def failure_note(self) -> str:
        """What the health check's message adds: the kept checkpoint, the unresolved loads."""
        note = ""
        if self.notes:
            note += "; the step does not resolve " + "; ".join(
                n.split(":")[0] for n in self.notes) + " (see the warnings)"
        if self.kept is not None and self.outdir is not None:
            note += (f"; the last checkpoint (step {self.kept[0]}, t = {self.kept[1]:.6g} s) is "
                     f"kept in {self.outdir / 'checkpoint.npz'}")
        return note

    def checkpoint(self) -> None:
        from fenics_rockfrac.run.checkpoint import save_checkpoint

        assert self.outdir is not None
        plan = self.plan
        save_checkpoint(self.outdir, _dg_state(self.method, "checkpoints"), self.step, self.t,
                        plan.dt, self.rec.hist.array(),
                        self.rec.probes, cracks=self.cracks,
                        extra={"nsteps": plan.nsteps, "t_base": plan.t_base,
                               "step_base": plan.step_base, "scene_hash": self.hash},
                        interface_log=self.rec.interface_log.array())
        self.kept = (self.step, self.t)


def _dg_state(method: Method, what: str) -> DGStateMethod:
    """The method as a DG-state method (checkpoints hold a DG state), else refused."""
    if not isinstance(method, DGStateMethod):
        raise SetupError(f"numerics.method = {method.name!r}: {what}: only for methods with a "
                         "DG state (a DGStateMethod)")
    return method


def _progress_bar(name: str, t_end: float, t: float) -> Any:
    """A progress bar in physical time, t / t_end (the step count changes with the mesh).

    The steps taken and their rate are its postfix; its remaining time follows the physical
    time, so a crack check that shortens the step shows as a later end, not a new total.
    """
    from tqdm import tqdm

    return tqdm(total=t_end, initial=t, desc=name, leave=False,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.4g} / {total:.4g} s "
                           "[{elapsed}<{remaining}{postfix}]")


def _resume(data: dict[str, Any], scene: Scene, method: Method, cracks: CrackDriver | None,
            rec: Recorder, plan: StepPlan) -> tuple[int, float]:
    """Continue from a checkpoint of this scene (refused in one line if it does not fit)."""
    meta = data["meta"]
    if meta.get("scene_hash") != scene_hash(scene):
        raise SetupError("--resume: the checkpoint was written by another scene (its hash "
                         "differs from this folder's scene.toml); rerun without --resume")
    try:
        return _restore_run(data, method, cracks, rec, plan)
    except SetupError:
        raise
    except (ValueError, IndexError, KeyError, TypeError) as e:  # arrays of another layout
        raise SetupError(f"--resume: checkpoint.npz does not fit this run ({type(e).__name__} "
                         "while restoring it); rerun without --resume") from None


def _restore_run(data: dict[str, Any], method: Method, cracks: CrackDriver | None,
                 rec: Recorder, plan: StepPlan) -> tuple[int, float]:
    """The network, the state, the integrals and histories of a checkpoint into the run."""
    from fenics_rockfrac.run.checkpoint import restore

    meta = data["meta"]
    method = _dg_state(method, "--resume")
    if cracks is not None:
        if "nucleation" not in meta:
            raise SetupError("--resume: the checkpoint holds no crack network (written by a "
                             "run without nucleation?)")
        cracks.resume(method, meta["nucleation"], data)
        cracks.t_next = float(meta.get("crack_t_next", cracks.t_next))
        rec.relocate(method)
        plan.dt, plan.nsteps = float(meta["dt"]), int(meta["nsteps"])
        plan.t_base, plan.step_base = float(meta["t_base"]), int(meta["step_base"])
    elif not math.isclose(meta["dt"], plan.dt, rel_tol=1e-12):
        raise SetupError(f"--resume: the checkpoint's dt {meta['dt']:.6g} s differs from this "
                         f"run's {plan.dt:.6g} s (scene changed?)")
    restore(data, method)
    method.integrals.clear()
    method.integrals.update(meta["integrals"])
    method.steps_by_method.update(meta.get("steps_by_method", {}))
    rec.resume(data)
    return int(meta["step"]), float(meta["t"])


def _time_resolution(scene: Scene, method: Method, plan: StepPlan, comm: MPI.Comm) -> list[str]:
    """Refuse a pulse the step cannot represent; warn (rank 0) of under-resolved loads."""
    import warnings

    from fenics_rockfrac.run.resolution import check_time_resolution

    notes = check_time_resolution(scene, method.load_dt(plan.dt))
    if comm.rank == 0:
        for line in notes:
            warnings.warn(line, ResolutionWarning, stacklevel=3)
    return notes


class ResolutionWarning(UserWarning):
    """A load the time step does not resolve, or an energy balance that does not close."""


def _finish(scene: Scene, method: Method, cracks: CrackDriver | None, rec: Recorder,
            plan: StepPlan, status: str, step: int, t: float, wall0: float,
            outdir: Path | None, notes: list[str] | None = None) -> RunResult:
    """The summary and every output, for whatever was computed."""
    import warnings

    from fenics_rockfrac.run.resolution import BALANCE_TOLERANCE, balance_flag, balance_fraction
    domain = method.domain
    summary: dict[str, Any] = {
        "scene": scene.name, "status": status, "method": method.name,
        "steps_by_method": dict(method.steps_by_method), "t_end": plan.t_end, "t": t,
        "steps": step, "dt": plan.dt, "cells": domain.num_cells, "ranks": domain.comm.size,
        **method.summary(), "energies": rec.energies(method), "model": method.model_terms()}
    table = None
    if cracks is not None:
        table = cracks.outputs(summary, _dg_state(method, "nucleation"), outdir, t,
                               scene.output.png)
    if method.interfaces is not None:
        method.sync_state()
        summary["interfaces"] = method.interfaces.stats()
    summary.update(rec.errors(method, t))
    flag = balance_flag(summary["energies"])
    summary["balance"] = {"closed": flag is None, "tolerance": BALANCE_TOLERANCE,
                          "residual_rel": balance_fraction(summary["energies"])}
    summary["warnings"] = [*(notes or []), *([flag] if flag else [])]
    if flag and domain.comm.rank == 0 and not status.startswith("failed"):  # else said
        warnings.warn(flag, ResolutionWarning, stacklevel=3)
    summary["wall_s"] = wall_time(wall0, domain.comm)
    rec.write(method, summary, t, plan.nsteps)
    return RunResult(summary=summary, method=method, probes=rec.probes,
                     history=rec.hist.array(), cracks=cracks, crack_table=table, out=outdir,
                     interface_log=rec.interface_log)


def _checkpoint_due(outcfg: Any, step: int, last: float, comm: MPI.Comm) -> bool:
    """Checkpoint every output.checkpoint_every steps or output.checkpoint_seconds (wall)."""
    n, secs = outcfg.checkpoint_every, outcfg.checkpoint_seconds
    due = bool(n) and step % n == 0
    if secs > 0:  # the same decision on every rank
        due = due or bool(comm.allreduce(time.perf_counter() - last >= secs, op=MPI.LOR))
    return due
