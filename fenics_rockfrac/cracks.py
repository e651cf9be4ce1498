"""Cracks nucleated during a run (MODEL.md §7).

Weibull strengths, critical planes, edges aligned with them, and the crack inserted as a new
interface on the same (modified) mesh.

Between solves, every ``nucleation.every`` steps: the stress at every vertex not on a crack
(from the DG traces around it) gives the largest effective stress over all orientations; where
it reaches the vertex's Weibull strength a crack nucleates on that plane (one of the two
conjugate planes, picked by the seed). Edges from the vertex are made to lie along the plane
on both sides (:func:`fenics_rockfrac.adapt.align_edge`: a neighbour moved onto the ray, with a
conservative transfer), and the two edges become an interface with D = 0 whose damage then
follows (11)-(13) with the vertex's strength. At later checks each crack tip runs the same test
on its own critical plane with the crack's own strength (paper §4) and, where it passes, the
crack grows by one edge along that plane, forward; a tip on the boundary stops.

Serial only for now (vertex moves are).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fenics_rockfrac.adapt import _facet_nodes, align_edge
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
        self._strength_of = _lookup(ids, s)
        self.on_crack: set[int] = set()
        self.events: list[dict[str, Any]] = []
        self.cracks: list[dict[str, Any]] = []  # interface tables, polylines tip_b ... tip_a
        self.tips: list[list[int]] = []  # per crack: input ids of its two tips (or -1: stopped)
        self.growths = 0

    def check(self, pb: Any, y: np.ndarray, t: float) -> bool:
        """Grow cracks from their tips, then nucleate new ones; True if the cracks changed.

        Modifies the mesh and y; the crack tables are in :attr:`cracks`.
        """
        spec = self.spec
        ids, s = vertex_stresses(pb, y)
        model = spec["model"]
        th, smax, conj = critical_planes(s[:, 0], s[:, 1], s[:, 2], model,
                                         model_parameters(model, spec["k"]))
        inp = np.asarray(pb.msh.geometry.input_global_indices)
        node_of = _lookup(inp, np.arange(inp.size))
        row_of = _lookup(ids, np.arange(ids.size))
        grew = self._grow(pb, y, th, smax, row_of, node_of, inp)
        strength = self._strength_of(ids)
        free = ~np.isin(ids, np.array(sorted(self.on_crack), dtype=np.int64))
        hit = np.flatnonzero(free & (smax >= strength))
        if hit.size == 0:
            return grew
        plane = choose_plane(th, conj, spec["seed"], ids)
        order = hit[np.argsort(-(smax[hit] - strength[hit]), kind="stable")]
        new: list[dict[str, Any]] = []
        for k in order:
            if len(new) >= spec["max_per_check"]:
                break
            vid = int(ids[k])
            if vid in self.on_crack:
                continue
            node = int(node_of(vid))
            theta = float(plane[k])
            x = pb.msh.geometry.x
            frozen = {int(node_of(v)) for v in self.on_crack}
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
            self.cracks.append(itf)
            self.tips.append([int(inp[other_b]), int(inp[other_a])])
            new.append(itf)
        return grew or bool(new)

    def _grow(self, pb: Any, y: np.ndarray, th: np.ndarray, smax: np.ndarray,
              row_of: Any, node_of: Any, inp: np.ndarray) -> bool:
        """Extend each active tip by one edge where its critical plane fails (crack strength)."""
        from dolfinx import mesh as dmesh

        bf = dmesh.exterior_facet_indices(pb.msh.topology)
        on_boundary = set(np.unique(_facet_nodes(pb.msh)[bf]).tolist())
        grew = False
        x = pb.msh.geometry.x
        for c, itf in enumerate(self.cracks):
            for end in (0, 1):
                tip = self.tips[c][end]
                if tip < 0:
                    continue
                node = int(node_of(tip))
                if node in on_boundary:
                    self.tips[c][end] = -1
                    continue
                k = int(row_of(tip))
                if smax[k] < itf["strength"]:
                    continue
                pts = itf["polyline"]
                prev = np.array(pts[1] if end == 0 else pts[-2])
                fwd = x[node, :2] - prev
                theta = float(th[k])
                if math.cos(theta) * fwd[0] + math.sin(theta) * fwd[1] < 0:
                    theta += math.pi
                frozen = {int(node_of(v)) for v in self.on_crack}
                try:
                    r = align_edge(pb, y, node, theta, self.spec["min_angle"], frozen)
                except ValueError:
                    continue
                new_tip = self._other_end(pb, r["facet"], node)
                if int(inp[new_tip]) in self.on_crack:
                    continue  # coalescence with another crack is not handled yet
                p = x[new_tip, :2].tolist()
                itf["polyline"] = [p, *pts] if end == 0 else [*pts, p]
                self.tips[c][end] = int(inp[new_tip])
                self.on_crack.add(int(inp[new_tip]))
                self.growths += 1
                grew = True
        return grew

    @staticmethod
    def _other_end(pb: Any, facet: int, node: int) -> int:
        fg = _facet_nodes(pb.msh)[facet]
        return int(fg[fg != node][0])


def _lookup(keys: np.ndarray, values: np.ndarray) -> Any:
    """A vectorised map keys -> values (every key asked for is present)."""
    order = np.argsort(keys)
    skeys, svals = keys[order], values[order]
    return lambda k: svals[np.searchsorted(skeys, k)]
