"""Crack checks between the steps of a run, and the crack outputs at its end.

Every ``nucleation.every`` steps the pipeline calls :meth:`CrackDriver.check`: the
nucleation/growth test runs on the method's DG state (:mod:`~fenics_rockfrac.cracks.network`;
under MPI through rank 0's serial copy); vertices it moved make the method re-read its
geometry, new or longer cracks give a new :class:`~fenics_rockfrac.domain.Domain` on the same
mesh (the scene's interfaces plus every crack) that the method rebuilds itself on. The energy
the conservative transfers changed is ``integrals["remesh"]``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.cracks import stats
from fenics_rockfrac.cracks.network import make_nucleation, set_node_coordinates
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.interface.strength import fracture_angle
from fenics_rockfrac.io import write_csv
from fenics_rockfrac.scene import scene_with

__all__ = ["CrackDriver", "angle_center"]


def angle_center(scene: Any) -> tuple[float, float]:
    """Centre of the radial angle reference: nucleation.center, else the geometry's centre."""
    c = scene.nucleation.center
    if c is not None:
        return float(c[0]), float(c[1])
    g = scene.geometry
    if g.kind == "rectangle":
        return g.origin[0] + 0.5 * g.width, g.origin[1] + 0.5 * g.height
    return float(g.origin[0]), float(g.origin[1])


class CrackDriver:
    """The crack network of a run with ``[nucleation] enabled``.

    Args:
        method: The method (a DG-state method: ``space``, ``y``, ``rebuild``,
            ``refresh_geometry``); its domain's scene is the run's scene.
    """

    def __init__(self, method: Any) -> None:
        self.scene = method.domain.scene  # the run's scene: its own interfaces come first
        # strengths from the unmodified mesh; serial, or through rank 0's copy (same surface)
        self.nuc: Any = make_nucleation(method.space)

    @property
    def events(self) -> list[dict[str, Any]]:
        """The nucleation events."""
        return self.nuc.events

    def due(self, step: int, nsteps: int) -> bool:
        """A check after this step (not after the last)."""
        return step % self.scene.nucleation.every == 0 and step < nsteps

    def check(self, method: Any, t: float) -> bool:
        """Run the test; hand the method its modified domain. True if the mesh changed."""
        moves0 = self.nuc.moves
        cracked = self.nuc.check(method.space, method.y, t)
        moved = cracked or self.nuc.moves != moves0
        if cracked:
            method.rebuild(self.domain_with_cracks(method.domain))
        elif moved:
            method.refresh_geometry()
        method.integrals["remesh"] = self.nuc.remesh_energy
        return moved

    def domain_with_cracks(self, domain: Domain) -> Domain:
        """The run's scene with every crack as an interface, on the domain's mesh."""
        base = list(self.scene.to_dict().get("interface", []))
        every = base + list(self.nuc.cracks)
        return domain.with_scene(scene_with(self.scene, {"interface": every}))

    # --- checkpoints ------------------------------------------------------------------------
    def state(self) -> dict[str, Any] | None:
        """What a resumed run needs (JSON-able; rank 0)."""
        return self.nuc.state()

    def resume(self, method: Any, meta: dict[str, Any], node_ids: np.ndarray,
               node_xy: np.ndarray) -> None:
        """Continue from a checkpoint: the vertices, the network, the domain with the cracks."""
        set_node_coordinates(method.space, node_ids, node_xy)
        self.nuc.load_state(method.space, meta, node_ids, node_xy)
        if self.nuc.cracks:
            method.rebuild(self.domain_with_cracks(method.domain))
        else:
            method.refresh_geometry()

    # --- outputs ----------------------------------------------------------------------------
    def outputs(self, summary: dict[str, Any], method: Any, outdir: Path | None, t: float,
                png: bool) -> dict[str, Any]:
        """Crack statistics into the summary; cracks.csv, nucleations.csv and the figures."""
        spec = self.scene.nucleation
        nuc = self.nuc
        ref, center = spec.angle_from, angle_center(self.scene)
        summary.update({"effective_stress": spec.model, "A0": spec.A0, "seed": spec.seed,
                        "nucleations": len(nuc.events), "crack_growths": nuc.growths,
                        "coalescences": nuc.coalescences, "mesh_moves": nuc.moves,
                        "min_angle_deg": nuc.min_angle if nuc.moves else None,
                        "min_angle_floor_deg": spec.min_angle})
        table: dict[str, Any] = {"length": np.zeros(0)}
        itf = method.interfaces
        first = len(self.scene.interface)
        if itf is not None and len(itf.specs) > first:
            method.sync_state()
            table = stats.segment_table(itf, first)
            summary.update(stats.crack_summary(table, ref, center))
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
        if method.domain.comm.rank == 0:
            rows = [[i, e["t"], e["vertex"], e["theta_deg"], e["s_eff"], e["sigma_bar"],
                     e["strength"]] for i, e in enumerate(nuc.events)]
            write_csv(outdir / "nucleations.csv", ["crack", "t", "vertex", "theta_deg", "s_eff",
                                                   "sigma_bar", "strength"],
                      np.array(rows).reshape(-1, 7), MPI.COMM_SELF)
            if table["length"].size:
                stats.write_table(outdir / "cracks.csv", table, ref, center)
        if png and table["length"].size:
            method.sync_state()
            stats.plot_cracks(outdir, method.space, table,
                              f"{self.scene.name}  t = {t:.4g} s", ref, center, predicted)
        return table
