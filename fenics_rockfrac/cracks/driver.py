"""Crack checks between the steps of a run, and the crack outputs at its end.

At every check (``nucleation.interval`` of physical time apart, default half of
``adapt.h_tip`` / c_d; or every ``nucleation.every`` steps where given) the pipeline calls
:meth:`CrackDriver.check`: rank 0 gathers the DG state and the crack facet fields into its
serial mesh (:mod:`~fenics_rockfrac.cracks.mirror`) and runs the network's test
(:class:`~fenics_rockfrac.cracks.network.CrackNetwork`: growth, branching, nucleation,
refinement, repair, conservative transfer). If the mesh changed, every rank builds the new
distributed mesh from rank 0's arrays, a :class:`~fenics_rockfrac.domain.Domain` on it with
every crack as an interface, and hands it to the method with the transferred state; the
facet fields follow by position. Serial and parallel runs make the same decisions (they are
made once, on rank 0, from the same gathered state). The energy the transfers changed is
``integrals["remesh"]``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.cracks import mirror, stats
from fenics_rockfrac.cracks.network import FIELDS, CrackNetwork
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.interface.strength import fracture_angle
from fenics_rockfrac.io import write_csv
from fenics_rockfrac.remesh import TriMesh, rectangle_sides, reorient
from fenics_rockfrac.scene import scene_with

if TYPE_CHECKING:
    from fenics_rockfrac.methods.base import DGStateMethod
    from fenics_rockfrac.scene.schema import Scene

__all__ = ["CrackDriver", "angle_center"]

# crack_series.csv, a row per check: the body's mean stress (the load the cracks relax, paper
# 5.2's shielding) and the crack points' mean D and mean damage target D_t (13)
SERIES = ("t", "mean_sxx", "mean_syy", "mean_sxy", "crack_length", "mean_D", "mean_D_target",
          "cracks")
PUBLIC = ("events", "growths", "coalescences", "branchings", "limits_hit", "remesh_energy",
          "min_angle", "min_inscribed", "h_tip", "segment_log")


def angle_center(scene: Scene) -> tuple[float, float]:
    """Centre of the radial angle reference: nucleation.center, else the geometry's centre."""
    c = scene.nucleation.center
    if c is not None:
        return float(c[0]), float(c[1])
    g = scene.geometry
    if g.kind == "rectangle":
        return g.origin[0] + 0.5 * g.width, g.origin[1] + 0.5 * g.height
    return float(g.origin[0]), float(g.origin[1])


def boundary_labels(scene: Scene) -> Any:
    """Side ids of boundary edges.

    The rectangle's four sides (a vertex may slide along one); on the wellbore every edge its
    own (a chord of a circle is no straight side).
    """
    g = scene.geometry
    if g.kind == "rectangle":
        x0, y0 = g.origin
        return rectangle_sides(x0, y0, x0 + g.width, y0 + g.height)
    return lambda ends: np.arange(1, len(ends) + 1, dtype=np.int64)


class CrackDriver:
    """The crack network of a run with ``[nucleation] enabled``.

    Args:
        method: A DG-state method (``space``, ``y``, ``rebuild``, the displacement); its
            domain's scene is the run's scene.
    """

    # rank 0's network statistics, mirrored on every rank after each check (:meth:`_sync`)
    events: list[dict[str, Any]]
    growths: int
    coalescences: int
    branchings: int
    limits_hit: dict[str, int]
    remesh_energy: float
    min_angle: float
    min_inscribed: float  # smallest inscribed diameter of any cell over the run (m)
    h_tip: float
    segment_log: list[dict[str, Any]]

    def __init__(self, method: DGStateMethod) -> None:
        self.scene = scene = method.domain.scene
        self.comm: MPI.Comm = method.domain.comm
        self.degree = method.space.degree
        dom = method.domain
        base = dom.materials[0]
        self.h = scene.geometry.h
        self.net: CrackNetwork | None = None
        self._flipped: np.ndarray | None = None
        got = mirror.gather_mesh(dom)
        if self.comm.rank == 0:
            assert got is not None
            x, cells, region, edges = got
            mesh = TriMesh(x, cells, crack_edges=edges[:, :2], crack_labels=edges[:, 2],
                           boundary_label=boundary_labels(scene), mat=region)
            mats = np.array([[m.rho, m.lam2d, m.mu] for m in dom.materials])
            self.net = CrackNetwork(mesh, scene, self.degree, mats, self.h, dom.c_max,
                                    base.c_R, boundary_labels(scene))
            self._flipped = mesh.input_flipped.copy()
        self.interval = float(self.comm.bcast(self.net.interval if self.net else None, 0))
        self.t_next = self.interval
        # wall time (s, this rank) of the checks: the mirror's gather, the network's test on
        # rank 0 (with the others waiting), the rebuild of the mesh, the method and its state
        self.timings = {"checks": 0, "rebuilds": 0, "gather_s": 0.0, "network_s": 0.0,
                        "rebuild_s": 0.0}
        self._sync()

    # --- shared view of rank 0's network --------------------------------------------------
    def _sync(self) -> None:
        st = {k: getattr(self.net, k) for k in PUBLIC} if self.net is not None else None
        for k, v in self.comm.bcast(st, root=0).items():
            setattr(self, k, v)

    def due(self, step: int, nsteps: int, t: float, dt: float = 0.0) -> bool:
        """A check after this step (not after the last).

        On the interval schedule the check is taken at the end of the step (of size ``dt``)
        nearest its time, so that steps coarser than the interval (aSDG's flat fronts) do not
        drift it by a step each time.
        """
        if step >= nsteps:
            return False
        every = self.scene.nucleation.every
        if every:
            return step % every == 0
        return t >= self.t_next * (1 - 1e-12) - 0.5 * dt

    # --- the check --------------------------------------------------------------------------
    def check(self, method: DGStateMethod, t: float) -> bool:
        """Run the network's test at time t; True if the mesh (and the method) changed."""
        self.t_next = t + self.interval
        tm = self.timings
        t0 = time.perf_counter()
        y = mirror.gather_cells(method.space, method.y)
        u = mirror.gather_cells(method.space, method.displacement_state())
        itf = method.interfaces
        pts = mirror.gather_points(itf) if itf is not None else None
        means = itf.damage_means() if itf is not None else (0.0, 0.0, 0.0)
        out: Any = None
        t1 = time.perf_counter()
        if self.comm.rank == 0:
            assert u is not None
            try:
                out = self._serial_check(t, y, pts, u[:, : 2 * self._nb], means)
            except Exception as e:  # raised on every rank, not left hanging in a collective
                import os
                import traceback

                if os.environ.get("ROCKFRAC_DEBUG"):
                    traceback.print_exc()
                out = e
        out = self.comm.bcast(out, root=0)
        if isinstance(out, Exception):
            raise out
        self._sync()
        t2 = time.perf_counter()
        tm["checks"] += 1
        tm["gather_s"] += t1 - t0
        tm["network_s"] += t2 - t1
        if out is None:
            return False
        self._rebuild(method, *out)
        tm["rebuilds"] += 1
        tm["rebuild_s"] += time.perf_counter() - t2
        return True

    @property
    def _nb(self) -> int:
        """Nodes of DG P_p on a triangle."""
        return (self.degree + 1) * (self.degree + 2) // 2

    def _serial_check(self, t: float, y: np.ndarray | None,
                      pts: tuple[np.ndarray, dict[str, np.ndarray]] | None,
                      u: np.ndarray, means: tuple[float, float, float]) -> Any:
        """Rank 0: the test on the serial mesh; the new mesh's arrays if it changed."""
        net = self.net
        assert net is not None and y is not None
        mesh = net.mesh
        if self._flipped is not None and self._flipped.any():
            y = reorient(y, self._flipped, self.degree)  # the TriMesh stores cells ccw
            u = reorient(u, self._flipped, self.degree, blocks=(2,))
        net.series.append([t, *net.mean_stress(y), *means, float(len(net.cracks))])
        changed, y2, f2 = net.check(t, y, self._facet_fields(mesh, pts), carry=u)
        if not changed:
            return None
        self._flipped = None  # the new DOLFINx mesh takes the TriMesh's orientation
        tables = net.interface_tables()
        return (mesh.x.copy(), mesh.cells.copy(), tables, y2,
                mirror.gauss_points(mesh, self.degree).reshape(-1, 2),
                {k: f2[k].ravel() for k in FIELDS}, net.carried)

    def _facet_fields(self, mesh: TriMesh,
                      pts: tuple[np.ndarray, dict[str, np.ndarray]] | None
                      ) -> dict[str, np.ndarray]:
        gp = mirror.gauss_points(mesh, self.degree)
        if pts is None or not len(gp):
            return {k: np.zeros(gp.shape[:2]) for k in FIELDS}
        j = mirror.match(pts[0], gp.reshape(-1, 2), self.h)
        return {k: pts[1][k][j].reshape(gp.shape[:2]) for k in FIELDS}

    def _rebuild(self, method: DGStateMethod, x: np.ndarray, cells: np.ndarray,
                 tables: list[dict[str, Any]], coeffs: np.ndarray, gp: np.ndarray,
                 fields: dict[str, np.ndarray], disp: np.ndarray) -> None:
        """Every rank: the new distributed mesh, its domain, the method on it, its state."""
        msh = mirror.build_mesh(self.comm, x, cells)
        base = list(self.scene.to_dict().get("interface", []))
        domain = Domain(scene_with(self.scene, {"interface": base + tables}), self.comm, msh)
        method.rebuild(domain, coeffs=coeffs)
        rows = np.zeros((disp.shape[0], 5 * self._nb))
        rows[:, : disp.shape[1]] = disp  # the velocity block of the layout
        method.set_displacement_state(mirror.scatter_cells(method.space, rows))
        itf = method.interfaces
        if itf is not None and len(gp):
            mirror.set_points(itf, gp, fields, self.h)
        method.integrals["remesh"] = self.remesh_energy

    # --- checkpoints ------------------------------------------------------------------------
    def state(self) -> dict[str, Any] | None:
        """The network (rank 0; None elsewhere)."""
        return self.net.state() if self.net is not None else None

    def arrays(self) -> dict[str, np.ndarray]:
        """Rank 0: the serial mesh, for a checkpoint."""
        if self.net is None:
            return {}
        m = self.net.mesh
        ce, lab = m.crack_edges()
        return {"crack_x": m.x.copy(), "crack_cells": m.cells.copy(), "crack_vid": m.vid.copy(),
                "crack_mat": m.mat.copy(), "crack_edges": ce, "crack_labels": lab,
                "crack_next_vid": np.array(m.next_vid),
                "crack_flipped": (self._flipped if self._flipped is not None
                                  else np.zeros(m.nc, dtype=bool))}

    def resume(self, method: DGStateMethod, meta: dict[str, Any], data: dict[str, Any]) -> None:
        """Continue from a checkpoint: the serial mesh, the network, the method on it."""
        out: Any = None
        if self.comm.rank == 0:
            assert self.net is not None
            mesh = TriMesh(data["crack_x"], data["crack_cells"],
                           crack_edges=data["crack_edges"], crack_labels=data["crack_labels"],
                           boundary_label=boundary_labels(self.scene), mat=data["crack_mat"],
                           vid=data["crack_vid"])
            mesh.next_vid = int(data["crack_next_vid"])  # ids of collapsed vertices stay used
            self.net.mesh = mesh
            self.net.load_state(meta)
            flipped = np.asarray(data["crack_flipped"], dtype=bool)
            self._flipped = flipped if flipped.any() else None
            if self.net.cracks:
                out = (mesh.x.copy(), mesh.cells.copy(), self.net.interface_tables())
        out = self.comm.bcast(out, root=0)
        self._sync()
        if out is not None:
            x, cells, tables = out
            msh = mirror.build_mesh(self.comm, x, cells)
            base = list(self.scene.to_dict().get("interface", []))
            domain = Domain(scene_with(self.scene, {"interface": base + tables}), self.comm,
                            msh)
            method.rebuild(domain, coeffs=None)

    # --- outputs ----------------------------------------------------------------------------
    def outputs(self, summary: dict[str, Any], method: DGStateMethod, outdir: Path | None, t: float,
                png: bool) -> dict[str, Any]:
        """Crack statistics into the summary; cracks.csv, nucleations.csv and the figures."""
        spec = self.scene.nucleation
        ref, center = spec.angle_from, angle_center(self.scene)
        net_zone = self.comm.bcast(self.net.zone if self.net is not None else None, root=0)
        summary.update({"effective_stress": spec.model, "A0": spec.A0, "seed": spec.seed,
                        "zone": net_zone,
                        "nucleations": len(self.events), "crack_growths": self.growths,
                        "coalescences": self.coalescences, "branchings": self.branchings,
                        "limits_hit": dict(self.limits_hit),
                        "min_angle_deg": (self.min_angle if math.isfinite(self.min_angle)
                                          else None),
                        "min_angle_floor_deg": spec.min_angle,
                        "crack_timings": dict(self.timings),
                        # the smallest cell of the run, which the time step followed
                        "min_inscribed_diameter": (self.min_inscribed
                                                   if math.isfinite(self.min_inscribed)
                                                   else None),
                        "min_inscribed_over_h_tip": (self.min_inscribed / self.h_tip
                                                     if math.isfinite(self.min_inscribed)
                                                     else None)})
        table: dict[str, Any] = {"length": np.zeros(0)}
        itf = method.interfaces
        first = len(self.scene.interface)
        if itf is not None and len(itf.specs) > first:
            method.sync_state()
            table = stats.segment_table(itf, first)
            summary.update(stats.crack_summary(table, ref, center))
            summary["crack_direction_deg"] = stats.whole_crack_directions(
                itf.specs[first:], ref, center)
            if ref == "radial":
                summary["damage_vs_radius"] = stats.damage_profile(table, center)
        else:
            summary.update({"crack_segments": 0, "crack_length": 0.0,
                            "fully_damaged_fraction": 0.0, "sliding_fraction": 0.0,
                            "crack_angle_deg": {"reference": ref, "mean_abs": None,
                                                "median_abs": None, "std": None}})
        try:
            predicted: float | None = math.degrees(fracture_angle(spec.model, spec.k))
        except ValueError:  # a user-registered model: no closed form
            predicted = None
        summary["predicted_angle_deg"] = predicted
        if outdir is None:
            return table
        if self.comm.rank == 0:
            cols = ["t", "x", "y", "vertex", "theta_deg", "s_eff", "sigma_bar", "strength"]
            rows = [[i] + [e.get(c, math.nan) for c in cols] for i, e in enumerate(self.events)]
            write_csv(outdir / "nucleations.csv", ["crack", *cols],
                      np.array(rows, dtype=float).reshape(-1, len(cols) + 1), MPI.COMM_SELF)
            if table["length"].size:
                stats.write_table(outdir / "cracks.csv", table, ref, center)
            write_csv(outdir / "crack_series.csv", list(SERIES),
                      np.array(self.net.series if self.net else [],
                               dtype=float).reshape(-1, len(SERIES)), MPI.COMM_SELF)
        if png and table["length"].size:
            method.sync_state()
            stats.plot_cracks(outdir, method.space, table,
                              f"{self.scene.name}  t = {t:.4g} s", ref, center, predicted)
        return table
