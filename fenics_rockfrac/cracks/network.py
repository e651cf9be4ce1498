"""Cracks nucleated during a run (MODEL.md §7).

Weibull strengths, critical planes, edges aligned with them, and the crack inserted as a new
interface on the same (modified) mesh.

Between solves, every ``nucleation.every`` steps: the stress at every vertex not on a crack
(from the DG traces around it) gives the largest effective stress over all orientations; where
it reaches the vertex's Weibull strength a crack nucleates on that plane (one of the two
conjugate planes, picked by the seed). The Weibull draw is the tensile strength sigma_bar;
each model compares its s_eff with the matched s_bar of (19)
(:func:`~fenics_rockfrac.interface.strength.model_strength`: sigma_bar for l2, k sigma_bar for
MC), so the uniaxial compressive strengths are the paper's 0.6 and 0.8064 sigma_bar (k = 0.3).
Edges from the vertex are made to lie along the plane on both sides
(:func:`fenics_rockfrac.adapt.align_edge`: a neighbour moved onto the ray, with a conservative
transfer), and the two edges become an interface with D = 0 whose damage then follows
(11)-(13) with the vertex's strength. At later checks each crack tip runs the same test
on its own critical plane with the crack's own strength (paper §4) and, where it passes, the
crack grows by one edge along that plane, forward; a tip on the boundary stops, and a tip
that reaches a vertex of a crack joins it there (coalescence) and stops.

Under MPI (:class:`ParallelNucleation`) rank 0 keeps a serial copy of the mesh (the same
gmsh mesh, cells matched by their original index): at each check it gathers the state, runs
the serial test and modification there, and every rank applies the moved vertices (by input
index) and the transferred cells (by original index). The decisions are those of a serial
run on the same state, so the crack network does not depend on the number of ranks.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fenics_rockfrac.cracks.adapt import align_edge, facet_nodes
from fenics_rockfrac.cracks.nucleation import (
    choose_plane,
    critical_planes,
    vertex_strengths,
    vertex_stresses,
)
from fenics_rockfrac.interface.strength import model_parameters, model_strength

__all__ = ["SNAP_DEG", "Nucleation", "ParallelNucleation", "make_nucleation",
           "node_coordinates", "set_node_coordinates"]

SNAP_DEG = 2.0  # a crack vertex this close to a tip's ray is joined as it is (coalescence)


class Nucleation:
    """Vertex strengths and the nucleation test of a scene's ``[nucleation]`` table.

    Args:
        space: The DG space of the state (its mesh is modified in place by nucleation).
        spec: The validated ``[nucleation]`` table.
    """

    def __init__(self, space: Any, spec: Any) -> None:
        if space.comm.size > 1:
            raise ValueError("Nucleation works on a serial space; use make_nucleation")
        self.spec = spec
        ids, A, s = vertex_strengths(space.msh, spec.m, spec.s0, spec.s_min, spec.A0, spec.seed)
        self._strength_of = _lookup(ids, s)
        self.on_crack: set[int] = set()  # input (global) ids of crack vertices
        self._frozen: set[int] = set()  # their geometry nodes (moves keep the node numbering)
        self.edges: set[frozenset[int]] = set()  # crack segments as pairs of input ids
        self.events: list[dict[str, Any]] = []
        self.cracks: list[dict[str, Any]] = []  # interface tables, polylines tip_b ... tip_a
        self.tips: list[list[int]] = []  # per crack: input ids of its two tips (or -1: stopped)
        self.tip_time: list[list[float]] = []  # per crack: when each tip got where it is
        self.v_max = spec.max_speed or max(m.c_R for m in space.domain.materials)
        self.growths = 0
        self.growth_log: list[tuple[float, int, int, float]] = []  # (t, crack, end, length)
        self.coalescences = 0
        self.moves = 0
        self.remesh_energy = 0.0  # energy changed by the conservative transfers (<= 0)
        self.min_angle = math.inf  # smallest angle of any modified patch (deg)

    def _align(self, space: Any, y: np.ndarray, node: int, theta: float,
               frozen: set[int], max_length: float = math.inf) -> dict[str, Any]:
        """:func:`align_edge` with the move's energy change and quality recorded."""
        r = align_edge(space, y, node, theta, self.spec.min_angle, frozen, snap_deg=SNAP_DEG,
                       max_length=max_length)
        if r["moved"] is not None:
            self.moves += 1
            self.remesh_energy += r["moved"]["energy_after"] - r["moved"]["energy_before"]
            self.min_angle = min(self.min_angle, r["moved"]["min_angle"])
        return r

    def state(self) -> dict[str, Any]:
        """Everything a resumed run needs to continue exactly (JSON-able)."""
        return {"events": self.events, "cracks": self.cracks, "tips": self.tips,
                "tip_time": self.tip_time, "growths": self.growths,
                "growth_log": self.growth_log, "coalescences": self.coalescences,
                "moves": self.moves, "remesh_energy": self.remesh_energy,
                "min_angle": self.min_angle if math.isfinite(self.min_angle) else None,
                "on_crack": sorted(self.on_crack),
                "edges": sorted(sorted(e) for e in self.edges)}

    def load_state(self, space: Any, st: dict[str, Any], node_ids: Any = None,
                   node_xy: Any = None) -> None:
        """Continue from :meth:`state` (the mesh already holds the checkpoint's vertices)."""
        self.events = st["events"]
        self.cracks = st["cracks"]
        for e, c in zip(self.events, self.cracks, strict=True):
            e["interface"] = c  # one object, as in the run (growth extends both)
        self.tips, self.tip_time = st["tips"], st["tip_time"]
        self.growths, self.coalescences = st["growths"], st["coalescences"]
        self.growth_log = [tuple(g) for g in st["growth_log"]]
        self.moves, self.remesh_energy = st["moves"], st["remesh_energy"]
        self.min_angle = math.inf if st["min_angle"] is None else st["min_angle"]
        self.on_crack = set(st["on_crack"])
        self.edges = {frozenset(e) for e in st["edges"]}
        inp = np.asarray(space.msh.geometry.input_global_indices)
        node_of = _lookup(inp, np.arange(inp.size))
        ids = np.array(st["on_crack"], dtype=np.int64)
        self._frozen = {int(n) for n in node_of(ids)} if ids.size else set()

    def _mark(self, vid: int, node: int) -> None:
        self.on_crack.add(vid)
        self._frozen.add(node)

    def check(self, space: Any, y: np.ndarray, t: float) -> bool:
        """Grow cracks from their tips, then nucleate new ones; True if the cracks changed.

        Vertices may move without a crack change (an attempt that aligned one side only):
        :attr:`moves` counts every move.

        Modifies the mesh and y; the crack tables are in :attr:`cracks`.
        """
        spec = self.spec
        ids, s = vertex_stresses(space, y)
        model = spec.model
        th, smax, conj = critical_planes(s[:, 0], s[:, 1], s[:, 2], model,
                                         model_parameters(model, spec.k))
        inp = np.asarray(space.msh.geometry.input_global_indices)
        node_of = _lookup(inp, np.arange(inp.size))
        row_of = _lookup(ids, np.arange(ids.size))
        grew = self._grow(space, y, th, smax, row_of, node_of, inp, t)
        sigma_bar = self._strength_of(ids)  # the sampled (tensile) strength
        strength = model_strength(model, spec.k, sigma_bar)  # what s_eff is compared with
        free = ~np.isin(ids, np.array(sorted(self.on_crack), dtype=np.int64))
        hit = np.flatnonzero(free & (smax >= strength))
        if hit.size == 0:
            return grew
        plane = choose_plane(th, conj, spec.seed, ids)
        order = hit[np.argsort(-(smax[hit] - strength[hit]), kind="stable")]
        nodes = node_of(ids[order])
        new: list[dict[str, Any]] = []
        for k, nd in zip(order, nodes, strict=True):
            if len(new) >= spec.max_per_check:
                break
            vid = int(ids[k])
            if vid in self.on_crack:
                continue
            node = int(nd)
            theta = float(plane[k])
            x = space.msh.geometry.x
            try:
                a = self._align(space, y, node, theta, self._frozen)
                other_a = self._other_end(space, a["facet"], node)
                b = self._align(space, y, node, theta + math.pi, self._frozen | {other_a})
                other_b = self._other_end(space, b["facet"], node)
            except ValueError:
                continue
            if other_a == other_b:
                continue
            pts = [x[other_b, :2].tolist(), x[node, :2].tolist(), x[other_a, :2].tolist()]
            ends = [int(inp[other_b]), int(inp[other_a])]
            # an end on an existing crack joins it there (coalescence): that tip is closed
            tips = [-1 if e in self.on_crack else e for e in ends]
            self.coalescences += sum(tp < 0 for tp in tips)
            for n_ in (node, other_a, other_b):
                self._mark(int(inp[n_]), n_)
            self.edges.update({frozenset((ends[0], vid)), frozenset((vid, ends[1]))})
            itf = {"name": f"crack{len(self.events)}", "polyline": pts, "D": 0.0, "eta": 1.0,
                   "k": spec.k, "model": model, "strength": float(strength[k]),
                   "c0": spec.c0, "tau": spec.tau, "a": spec.a}
            event = {"t": t, "vertex": vid, "theta_deg": math.degrees(theta % math.pi),
                     "s_eff": float(smax[k]), "strength": float(strength[k]),
                     "sigma_bar": float(sigma_bar[k]), "interface": itf}
            self.events.append(event)
            self.cracks.append(itf)
            self.tips.append(tips)
            self.tip_time.append([t, t])
            new.append(itf)
        return grew or bool(new)

    def _grow(self, space: Any, y: np.ndarray, th: np.ndarray, smax: np.ndarray,
              row_of: Any, node_of: Any, inp: np.ndarray, t: float) -> bool:
        """Extend each active tip by one edge where its critical plane fails (crack strength).

        A tip advances no faster than ``v_max`` (nucleation.max_speed, default the Rayleigh
        speed, the limit of a running crack): only edges no longer than v_max (t - t_tip) are
        candidates.
        """
        from dolfinx import mesh as dmesh

        bf = dmesh.exterior_facet_indices(space.msh.topology)
        on_boundary = set(np.unique(facet_nodes(space.msh)[bf]).tolist())
        grew = False
        x = space.msh.geometry.x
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
                reach = self.v_max * (t - self.tip_time[c][end])  # the speed limit
                pts = itf["polyline"]
                prev = np.array(pts[1] if end == 0 else pts[-2])
                fwd = x[node, :2] - prev
                theta = float(th[k])
                if math.cos(theta) * fwd[0] + math.sin(theta) * fwd[1] < 0:
                    theta += math.pi
                try:
                    r = self._align(space, y, node, theta, self._frozen, max_length=reach)
                except ValueError:
                    continue
                new_tip = self._other_end(space, r["facet"], node)
                nid = int(inp[new_tip])
                edge = frozenset((tip, nid))
                if edge in self.edges:  # already a crack segment
                    continue
                p = x[new_tip, :2].tolist()
                itf["polyline"] = [p, *pts] if end == 0 else [*pts, p]
                self.edges.add(edge)
                self.growths += 1
                self.growth_log.append((t, c, end, math.dist(p, x[node, :2].tolist())))
                grew = True
                if nid in self.on_crack:  # reached a crack: coalescence, the tip closes
                    self.coalescences += 1
                    self.tips[c][end] = -1
                    continue
                self.tips[c][end] = nid
                self.tip_time[c][end] = t
                self._mark(nid, new_tip)
        return grew

    @staticmethod
    def _other_end(space: Any, facet: int, node: int) -> int:
        fg = facet_nodes(space.msh)[facet]
        return int(fg[fg != node][0])


PUBLIC = ("events", "cracks", "tips", "growths", "growth_log", "coalescences", "moves",
          "remesh_energy", "min_angle", "on_crack", "spec")


def make_nucleation(space: Any) -> Nucleation | ParallelNucleation:
    """The nucleation driver of a run: serial, or through a serial copy on rank 0."""
    if space.comm.size == 1:
        return Nucleation(space, space.domain.scene.nucleation)
    return ParallelNucleation(space)


class ParallelNucleation:
    """Nucleation under MPI: the serial test and mesh modification on rank 0's copy.

    Args:
        space: The distributed DG space (rank 0 builds a serial copy of its scene's mesh).
    """

    def __init__(self, space: Any) -> None:
        from mpi4py import MPI

        from fenics_rockfrac.dgspace import DGSpace
        from fenics_rockfrac.domain import Domain

        self.comm = space.comm
        self.inner: Nucleation | None = None
        self.shadow: DGSpace | None = None
        scene = space.domain.scene
        if self.comm.rank == 0:
            self.shadow = DGSpace(Domain.from_scene(scene, MPI.COMM_SELF), space.degree,
                                  space.kernel)
            self.inner = Nucleation(self.shadow, scene.nucleation)
            so = np.asarray(self.shadow.msh.topology.original_cell_index)
            self._cell_of = np.empty_like(so)
            self._cell_of[so] = np.arange(so.size)
        self._sync()

    def state(self) -> dict[str, Any] | None:
        """The serial driver's state (rank 0; None elsewhere)."""
        return self.inner.state() if self.inner is not None else None

    def load_state(self, space: Any, st: dict[str, Any], node_ids: np.ndarray,
                   node_xy: np.ndarray) -> None:
        """Continue from a checkpoint: rank 0's copy takes the vertices and the state."""
        if self.inner is not None:
            assert self.shadow is not None
            set_node_coordinates(self.shadow, node_ids, node_xy)
            self.inner.load_state(self.shadow, st)
        self._sync()

    def _sync(self) -> None:
        state = {k: getattr(self.inner, k) for k in PUBLIC} if self.inner is not None else None
        for k, v in self.comm.bcast(state, root=0).items():
            setattr(self, k, v)

    def check(self, space: Any, y: np.ndarray, t: float) -> bool:
        """Gather y, run the serial check on rank 0, apply its changes everywhere."""
        nc = space.domain.num_cells_owned
        dofs = space.W.dofmap.list[:nc]
        orig = np.asarray(space.msh.topology.original_cell_index[:nc])
        parts = self.comm.gather((orig, y[dofs]), root=0)
        news: Any = None
        if self.comm.rank == 0:
            try:
                news = self._serial_check(parts, t)
            except Exception as e:  # raised on every rank, not left hanging in a collective
                news = e
        news = self.comm.bcast(news, root=0)
        if isinstance(news, Exception):
            raise news
        changed, ids, xy, ocells, vals = news
        return self._apply(space, y, changed, ids, xy, ocells, vals)

    def _serial_check(self, parts: list[Any], t: float) -> tuple[Any, ...]:
        """Rank 0: the serial check on the copy; what changed, by input / original index."""
        sh = self.shadow
        assert sh is not None and self.inner is not None
        ys = np.zeros(sh.W.dofmap.index_map.size_local * sh.W.dofmap.index_map_bs)
        sd = sh.W.dofmap.list
        for o, vals in parts:
            ys[sd[self._cell_of[o]]] = vals
        x0 = sh.msh.geometry.x.copy()
        before = ys[sd].copy()
        changed = self.inner.check(sh, ys, t)
        after = ys[sd]
        cells = np.flatnonzero(np.any(after != before, axis=1))
        nodes = np.flatnonzero(np.any(sh.msh.geometry.x != x0, axis=1))
        inp = np.asarray(sh.msh.geometry.input_global_indices)
        so = np.asarray(sh.msh.topology.original_cell_index)
        return (changed, inp[nodes], sh.msh.geometry.x[nodes].copy(), so[cells],
                after[cells].copy())

    def _apply(self, space: Any, y: np.ndarray, changed: bool, ids: np.ndarray, xy: np.ndarray,
               ocells: np.ndarray, vals: np.ndarray) -> bool:
        """Every rank: the moved vertices and the transferred cells into its local mesh."""
        if ids.size:  # every local copy of a moved node (owned or ghost)
            inp = np.asarray(space.msh.geometry.input_global_indices)
            order = np.argsort(ids)
            pos = np.searchsorted(ids[order], inp)
            pos = np.minimum(pos, ids.size - 1)
            hit = ids[order][pos] == inp
            space.msh.geometry.x[hit] = xy[order][pos[hit]]
        if ocells.size:  # owned cells take the transferred values, then the ghosts
            allc = (space.msh.topology.index_map(2).size_local
                    + space.msh.topology.index_map(2).num_ghosts)
            lorig = np.asarray(space.msh.topology.original_cell_index[:allc])
            order = np.argsort(ocells)
            pos = np.minimum(np.searchsorted(ocells[order], lorig), ocells.size - 1)
            hit = ocells[order][pos] == lorig
            local = np.flatnonzero(hit)
            y[space.W.dofmap.list[local]] = vals[order][pos[hit]]
        if ids.size or ocells.size:
            space.refresh()
        self._sync()
        return bool(changed)


def node_coordinates(space: Any) -> tuple[np.ndarray, np.ndarray]:
    """(input ids, xy) of every vertex, gathered and sorted (the same on all ranks)."""
    inp = np.asarray(space.msh.geometry.input_global_indices, dtype=np.int64)
    parts = space.comm.allgather((inp, space.msh.geometry.x[:, :2].copy()))
    ids = np.concatenate([p[0] for p in parts])
    xy = np.concatenate([p[1] for p in parts])
    ids, first = np.unique(ids, return_index=True)
    return ids, xy[first]


def set_node_coordinates(space: Any, ids: np.ndarray, xy: np.ndarray) -> None:
    """Move every local vertex to the coordinates stored for its input id."""
    inp = np.asarray(space.msh.geometry.input_global_indices, dtype=np.int64)
    pos = np.searchsorted(ids, inp)
    if np.any(pos >= ids.size) or np.any(ids[np.minimum(pos, ids.size - 1)] != inp):
        raise ValueError("checkpoint: its vertices do not match this scene's mesh")
    space.msh.geometry.x[:, :2] = xy[pos]
    space.refresh()


def _lookup(keys: np.ndarray, values: np.ndarray) -> Any:
    """A vectorised map keys -> values (every key asked for is present)."""
    order = np.argsort(keys)
    skeys, svals = keys[order], values[order]
    return lambda k: svals[np.searchsorted(skeys, k)]
