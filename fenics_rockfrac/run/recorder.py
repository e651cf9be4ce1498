"""The one writer of a run's outputs, whatever the method.

Probes (seismograms) at every ``output.probe_every`` steps (or where the method reads them
itself, :meth:`~fenics_rockfrac.methods.base.Method.probe_samples`: aSDG inside its tents), the
energy budget at every step,
fields for ParaView (fields.pvd, fields/*.vtu) at every ``output.every`` steps (and at the
end), interface samples (:class:`~fenics_rockfrac.diagnostics.InterfaceLog`, long format: a row
per time and interface) at t = 0, every ``output.interface_interval`` of simulated time (else
every ``output.probe_every`` steps) and at t_end, and at the end summary.json, probes.csv,
energy.csv, interfaces.csv, final.png and the crack outputs. interfaces.csv thus holds at most
(t_end / interface_interval + 2) x (interfaces) rows of fixed width, whatever the step.
Every file is written atomically by rank 0, so a killed run never leaves a half-written
table. At the end every output is tried even when one fails (a full disk): what
fits is written, summary.json last (with ``output_errors`` naming what could not be
written), and then the first error is raised (exit status 4).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.diagnostics import EnergyHistory, ExactError, InterfaceLog, Probes
from fenics_rockfrac.io import FieldWriter, plot_state, write_csv, write_json

if TYPE_CHECKING:
    from fenics_rockfrac.methods.base import Method

__all__ = ["Recorder"]


class Recorder:
    """Records and writes the outputs of a run.

    Args:
        method: The method (its views give the state; its energies and integrals the budget).
        outdir: Output folder, or None (record only).
        fields_at_end_only: Write fields only at the end (meshes that change during the run).
    """

    def __init__(self, method: Method, outdir: Path | None,
                 fields_at_end_only: bool = False) -> None:
        self.scene = method.scene
        self.outdir = outdir
        self.comm = method.domain.comm
        self.cfg = self.scene.output
        views = method.views()
        pr = self.scene.probes
        self.probes = Probes(views, [p.name for p in pr],
                             np.array([p.x for p in pr]).reshape(-1, 2))
        self.hist = EnergyHistory()
        self.interface_log = InterfaceLog()
        self.writer: FieldWriter | None = None
        self._end_only = fields_at_end_only
        kin, strain = method.energies()
        self.energy0 = kin + strain
        self.error: ExactError | None = None

    # --- during the run ---------------------------------------------------------------------
    def budget(self, method: Method, kin: float, strain: float) -> tuple[float, float, float]:
        """(work, radiated, dissipated) of the method's integrals for energy kin + strain."""
        return method.work, method.radiated, method.dissipated(kin + strain, self.energy0)

    def start(self, method: Method, t: float, resumed: bool = False) -> None:
        """Record the first row and probe (unless resumed) and open the field writer."""
        kin, strain = method.energies()
        if not resumed:
            self.hist.record(t, kin, strain, *self.budget(method, kin, strain))
            self.probes.record(t)
            self.sample_interfaces(method, t)
        if self.outdir is not None and self.cfg.fields and not self._end_only:
            views = method.views()
            self.writer = FieldWriter(self.outdir, views.v, views.sigma, views.u)
            self.writer.write(t)

    def after_step(self, method: Method, step: int, t: float, nsteps: int,
                   energy: tuple[float, float]) -> None:
        """The energy row; probes and fields when due."""
        kin, strain = energy
        t_prev = self.hist.rows[-1][0] if self.hist.rows else 0.0
        self.hist.record(t, kin, strain, *self.budget(method, kin, strain))
        own = method.probe_samples()
        if own is not None:  # read by the method between its steps (aSDG's tents)
            self.probes.extend(*own)
        elif step % self.cfg.probe_every == 0 or step == nsteps:
            method.views()
            self.probes.record(t)
        if self.interfaces_due(step, t, t_prev, nsteps):
            self.sample_interfaces(method, t)
        if self.writer is not None and self.cfg.every and step % self.cfg.every == 0:
            method.views()
            self.writer.write(t)

    def interfaces_due(self, step: int, t: float, t_prev: float, nsteps: int) -> bool:
        """Whether the step from t_prev to t (step ``step`` of ``nsteps``) takes a sample.

        The last step does; else, with ``output.interface_interval`` > 0, the first step at or
        past each multiple of it; else every ``output.probe_every`` steps. The decision reads
        only the step and its two times, so a resumed run samples where the first would have.
        """
        if step == nsteps:
            return True
        every = self.cfg.interface_interval
        if every > 0:
            return math.floor(t / every + 1e-9) > math.floor(t_prev / every + 1e-9)
        return step % self.cfg.probe_every == 0

    def sample_interfaces(self, method: Method, t: float) -> None:
        """One interface sample of the current state (collective; no interfaces: nothing)."""
        itf = method.interfaces
        if itf is None:
            return
        method.sync_state()  # the traces the point-value forms read (aSDG: builds them)
        self.interface_log.record(t, itf.sample())

    def relocate(self, method: Method) -> None:
        """The mesh changed: the probes find their cells again (their records are kept)."""
        views = method.views()
        probes = Probes(views, self.probes.names, self.probes.points[:, :2])
        probes.times, probes.rows = self.probes.times, self.probes.rows
        self.probes = probes
        if self.writer is not None:  # later frames from the new mesh's fields
            self.writer = self.writer.moved(views.v, views.sigma, views.u)

    def resume(self, data: dict[str, Any]) -> None:
        """Histories from a checkpoint."""
        self.hist.rows = [tuple(r) for r in data["history"]]
        self.energy0 = self.hist.rows[0][1] + self.hist.rows[0][2]
        self.probes.times = [float(r[0]) for r in data["probes"]]
        self.probes.rows = [np.array(r[1:]) for r in data["probes"]]
        if "interface_log" in data:
            self.interface_log.restore(data["interface_log"])

    # --- at the end -------------------------------------------------------------------------
    def energies(self, method: Method) -> dict[str, Any]:
        """The energy budget of summary.json."""
        kin, strain = method.energies()
        work, radiated, dissipated = self.budget(method, kin, strain)
        remesh = method.integrals.get("remesh", 0.0)
        out: dict[str, Any] = {
            "kinetic": kin, "strain": strain, "total": kin + strain, "initial": self.energy0,
            "work": work, "radiated": radiated, "dissipated": dissipated, "remesh": remesh,
            "balance_residual": (kin + strain) - self.energy0 - work - radiated + dissipated
            - remesh}
        for key in ("friction", "interface_dissipated", "fracture",
                    "prestress_work"):  # where the method integrates them
            if method.interfaces is not None and key in method.integrals:
                out[key] = method.integrals[key]
        if "fracture" in out and "friction" in out:  # friction = fracture energy + heat
            out["frictional_heat"] = out["friction"] - out["fracture"]
        terms = {k[5:]: v for k, v in method.integrals.items() if k.startswith("term:")}
        if terms:
            out["terms"] = terms
        return out

    def errors(self, method: Method, t: float) -> dict[str, float]:
        """Relative errors against the exact solution, where the scene has one."""
        if not method.domain.has_exact_solution or method.extensions:
            return {}  # user terms change the equations: the plane wave is no longer exact
        views = method.views()
        if self.error is None:
            deg = int(self.scene.numerics.degree)
            self.error = ExactError(views, self.scene, method.domain.mat, deg)
        return {"error_energy_rel": self.error(t), "error_velocity_rel": self.error(t, "velocity")}

    def write(self, method: Method, summary: dict[str, Any], t: float, nsteps: int) -> None:
        """Every output file (rank 0 writes; collective where the state is gathered).

        Each output is attempted even if an earlier one failed; summary.json is written last
        and names the failures (``output_errors``); the first failure is then raised as
        OSError on every rank.
        """
        outdir = self.outdir
        if outdir is None:
            return
        errors: list[tuple[str, OSError]] = []
        views = method.views()
        writer = self.writer

        def fields() -> None:
            w = writer
            if w is None and self.cfg.fields and self._end_only:
                w = FieldWriter(outdir, views.v, views.sigma, views.u)
            if w is not None and w.last_t != t:  # the end state, unless just written
                w.write(t)

        def tables() -> None:
            header, data = self.probes.table()
            write_csv(outdir / "probes.csv", header, data, self.comm)
            write_csv(outdir / "energy.csv", EnergyHistory.header, self.hist.array(), self.comm)

        def interfaces() -> None:
            table = self.interface_table(method)
            if table is not None:
                write_csv(outdir / "interfaces.csv", table[0], table[1], self.comm)

        def rupture() -> None:
            _write_rupture(method, outdir, self.cfg.png, summary)

        def png() -> None:
            if self.cfg.png:
                plot_state(outdir / "final.png", views.v, views.sigma,
                           f"{self.scene.name} ({method.name})  t = {t:.4g} s",
                           segments=_segments(method))

        _attempt("fields", fields, errors, self.comm)
        self.writer = None
        for name, fn in (("probes.csv, energy.csv", tables), ("interfaces.csv", interfaces),
                         ("rupture.csv", rupture), ("final.png", png)):
            _attempt(name, fn, errors, self.comm)
        if errors:
            summary["output_errors"] = [f"{name}: {e}" for name, e in errors]
        _attempt("summary.json", lambda: write_json(outdir / "summary.json", _strict(summary),
                                                    self.comm), errors, self.comm)
        if errors:
            raise errors[0][1]

    def interface_table(self, method: Method) -> tuple[list[str], np.ndarray] | None:
        """interfaces.csv (header, rows): the interface samples, None without any."""
        if not self.interface_log.blocks:
            return None
        return list(self.interface_log.header), self.interface_log.array()


def _write_rupture(method: Method, outdir: Path, png: bool, summary: dict[str, Any]) -> None:
    """rupture.csv and the fault stations of a fault with ``rupture = true`` (collective)."""
    itf = method.interfaces
    if itf is None or getattr(itf, "rupture_index", None) is None:
        return
    from fenics_rockfrac.rupture import summary as rupture_summary
    from fenics_rockfrac.rupture import write_rupture

    write_rupture(outdir, itf, png)
    info = rupture_summary(itf)
    if info is not None:
        summary["rupture"] = info


def _attempt(name: str, fn: Any, errors: list[tuple[str, OSError]], comm: MPI.Comm) -> None:
    """Run one output writer; an OSError on any rank is recorded on every rank, not raised."""
    err: OSError | None = None
    try:
        fn()
    except OSError as e:
        err = e
    bad = comm.allgather(None if err is None else (err.errno, str(err)))
    first = next((b for b in bad if b is not None), None)
    if first is not None:
        errors.append((name, err if err is not None else OSError(first[0], first[1])))


def _segments(method: Method) -> np.ndarray | None:
    """The straight pieces (x0, y0, x1, y1) of the domain's interfaces and cracks."""
    geo = method.domain.interfaces
    if geo is None:
        return None
    pieces = [seg for ps in geo.pieces for seg in ps]
    return np.array(pieces, dtype=float).reshape(-1, 4) if pieces else None


def _strict(obj: Any) -> Any:
    """summary.json is strict JSON: non-finite numbers become null."""
    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_strict(v) for v in obj]
    if isinstance(obj, float | np.floating) and not math.isfinite(float(obj)):
        return None
    if isinstance(obj, np.floating | np.integer):
        return obj.item()
    return obj


def wall_time(t0: float, comm: MPI.Comm) -> float:
    """Wall time since t0, the largest over ranks."""
    import time

    return float(comm.allreduce(time.perf_counter() - t0, op=MPI.MAX))
