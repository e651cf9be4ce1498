"""Cracks nucleated during a run (MODEL.md §7).

Weibull strengths, critical planes, edges aligned with them, and the crack inserted as a new
interface on the same (modified) mesh.

Between solves, every ``nucleation.every`` steps: the stress at every vertex not on a crack
(from the DG traces around it) gives the largest effective stress over all orientations; where
it reaches the vertex's Weibull strength a crack nucleates on that plane (one of the two
conjugate planes, picked by the seed). Edges from the vertex are made to lie along the plane
on both sides (:func:`fenics_rockfrac.adapt.align_edge`: a neighbour moved onto the ray, with a
conservative transfer), and the two edges become an interface with D = 0 whose damage then
follows (11)-(13) with the vertex's strength. Growth from crack tips is not implemented yet.

Serial only for now (vertex moves are).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fenics_rockfrac.adapt import align_edge
from fenics_rockfrac.interface.strength import model_parameters
from fenics_rockfrac.nucleation import (
    choose_plane,
    critical_planes,
    vertex_strengths,
    vertex_stresses,
)

__all__ = ["Nucleation"]


class Nucleation:
    """Vertex strengths and the nucleation test of a scene's ``[nucleation]`` table.

    Args:
        pb: The problem (its mesh is modified in place by nucleation).
        spec: The validated ``[nucleation]`` table.
    """

    def __init__(self, pb: Any, spec: dict[str, Any]) -> None:
        if pb.comm.size > 1:
            from fenics_rockfrac.scene import SceneError

            raise SceneError("nucleation.enabled: crack nucleation runs in serial only in this "
                             "version (mesh modification is serial)")
        self.spec = spec
        ids, A, s = vertex_strengths(pb.msh, spec["m"], spec["s0"], spec["s_min"], spec["A0"],
                                     spec["seed"])
        self.strength = dict(zip(ids.tolist(), s.tolist(), strict=True))
        self.on_crack: set[int] = set()
        self.events: list[dict[str, Any]] = []

    def check(self, pb: Any, y: np.ndarray, t: float) -> list[dict[str, Any]]:
        """Nucleate where the critical effective stress reaches the strength.

        Modifies the mesh and y; returns the new interface tables.
        """
        spec = self.spec
        ids, s = vertex_stresses(pb, y)
        model = spec["model"]
        th, smax, conj = critical_planes(s[:, 0], s[:, 1], s[:, 2], model,
                                         model_parameters(model, spec["k"]))
        strength = np.array([self.strength[int(i)] for i in ids])
        free = np.array([int(i) not in self.on_crack for i in ids])
        hit = np.flatnonzero(free & (smax >= strength))
        if hit.size == 0:
            return []
        plane = choose_plane(th, conj, spec["seed"], ids)
        inp = np.asarray(pb.msh.geometry.input_global_indices)
        node_of = {int(v): k for k, v in enumerate(inp)}
        order = hit[np.argsort(-(smax[hit] - strength[hit]), kind="stable")]
        new: list[dict[str, Any]] = []
        for k in order:
            if len(new) >= spec["max_per_check"]:
                break
            vid = int(ids[k])
            if vid in self.on_crack:
                continue
            node = node_of[vid]
            theta = float(plane[k])
            x = pb.msh.geometry.x
            frozen = {node_of[v] for v in self.on_crack if v in node_of}
            try:
                a = align_edge(pb, y, node, theta, spec["min_angle"], frozen)
                other_a = self._other_end(pb, a["facet"], node)
                b = align_edge(pb, y, node, theta + math.pi, spec["min_angle"],
                               frozen | {other_a})
                other_b = self._other_end(pb, b["facet"], node)
            except ValueError:
                continue
            if other_a == other_b:
                continue
            pts = [x[other_b, :2].tolist(), x[node, :2].tolist(), x[other_a, :2].tolist()]
            self.on_crack.update({vid, int(inp[other_a]), int(inp[other_b])})
            itf = {"name": f"crack{len(self.events)}", "polyline": pts, "D": 0.0, "eta": 1.0,
                   "k": spec["k"], "model": model, "strength": float(strength[k]),
                   "c0": spec["c0"], "tau": spec["tau"], "a": spec["a"]}
            event = {"t": t, "vertex": vid, "theta_deg": math.degrees(theta % math.pi),
                     "s_eff": float(smax[k]), "strength": float(strength[k]),
                     "interface": itf}
            self.events.append(event)
            new.append(itf)
        return new

    @staticmethod
    def _other_end(pb: Any, facet: int, node: int) -> int:
        from dolfinx import mesh as dmesh

        fg = dmesh.entities_to_geometry(pb.msh, 1, np.array([facet], dtype=np.int32))[0]
        return int(fg[fg != node][0])
