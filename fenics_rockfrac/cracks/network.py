"""The crack network on a serial mesh: nucleation, growth, branching, coalescence (MODEL.md §7).

Works on a :class:`~fenics_rockfrac.remesh.TriMesh` and the DG state in its cell order (rank 0
keeps both; the run's distributed mesh is rebuilt from them when they change). At a check at
time t, for the stress at every vertex (the area-weighted mean of the DG traces around it) and
the critical planes of the cracks' effective stress:

1. **Growth.** An active tip whose largest effective stress reaches its crack's strength
   advances along the critical plane closest to the crack's current direction (the two
   conjugate planes are equally critical: the mirror images about the principal axes), by the
   distance the tip speed allows since it last moved (``nucleation.max_speed``, default the
   Rayleigh speed), once that distance reaches half the tip cell size; the segment is a chain
   of mesh edges exactly on the ray (:func:`~fenics_rockfrac.remesh.insert_segment`: crossed
   edges split on the ray, nearby free vertices moved onto it). Where the effective stress
   also exceeds the strength by ``nucleation.branch_margin`` the tip branches: a new crack
   starts there along the other plane. A tip stops at the boundary, or where it meets another
   crack (coalescence); a tip below its strength is arrested (it restarts from the time it
   next passes).
2. **Nucleation.** Every vertex off the cracks and the boundary, farther than
   ``adapt.tip_radius`` from an active tip (a tip's neighbourhood belongs to the tip), whose
   largest effective stress reaches its Weibull strength nucleates a crack on its critical
   plane (one of the two conjugates, picked by the seed), ``nucleation.length`` along each side.
   Strengths are (22) for the vertex's current patch area at a uniform u keyed to the
   vertex's id and the seed: a vertex whose patch is refined keeps its quantile, so the
   failure probability of a region does not depend on how finely it is meshed.
3. **Mesh.** Refinement to ``adapt.h_tip`` within ``adapt.tip_radius`` of every active tip and
   along the cracks that have one, then flips and smoothing toward the angle floor; the DG
   state and the crack facet fields move by the conservative transfer of
   :mod:`~fenics_rockfrac.remesh` and the energy change is booked (``remesh_energy``).

Every limit that binds is counted in ``limits_hit``: ``speed`` (a growth step limited by the
tip speed), ``max_per_check`` (a cap on nucleations), ``blocked`` (a segment that could not be
inserted), ``quality`` (a check that left an angle below the floor).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from fenics_rockfrac.cracks.nucleation import (
    choose_plane,
    patch_areas,
    vertex_strengths,
    vertex_stresses,
)
from fenics_rockfrac.interface.strength import (
    critical_planes,
    effective_stress,
    model_parameters,
    model_strength,
)
from fenics_rockfrac.remesh import (
    BOUNDARY,
    TriMesh,
    coarsen,
    insert_segment,
    refine_to,
    repair,
    state_energy,
    transfer,
    transfer_facet_fields,
    triangle_diameters,
)

__all__ = ["Crack", "CrackNetwork", "Tip", "check_interval"]

FIELDS = ("D", "eta", "gap", "s_bar")
# a crack or fixed boundary vertex this close (seen from the segment's start) to where a new
# segment would cross an edge is joined as it is, rather than leaving a sliver beside it
JOIN_DEG = 2.0
# ... and so is one within JOIN_DIST h_tip of the crossing, whatever the angle: a ray passing
# a vertex that cannot move that closely cuts its fan edges as close to it, leaving cells of
# the size of the gap (which later checks cut again); no split is closer to such a vertex.
# A join is a coalescence that bends the chain's last edge by up to JOIN_DIST h_tip: 0.1
# turned the wellbore's whole-crack direction at h = 0.04 from 35.9 to 34.3 deg (8 seeds);
# 0.03 leaves it at 35.9 and still ends the collapse (rectangle, h = 0.01, seed 3: smallest
# altitude 5.2e-5 m against 2e-6 m without it; run 85 s against 765 s)
JOIN_DIST = 0.03
# a segment ends at a crossing within END_SNAP of the local edge length, or MIN_EDGE h_tip, of
# its requested end (no last edge is shorter); the tip's clock keeps the difference (_extend)
END_SNAP = 0.5
MIN_EDGE = 0.25


@dataclass
class Tip:
    """A crack tip: its vertex id, the direction it grows in, whether it still runs."""

    vid: int
    direction: tuple[float, float]
    active: bool = True
    t_last: float = 0.0


@dataclass
class Crack:
    """One crack: its interface label, strengths, tips and where it came from."""

    label: int
    strength: float  # what the model's s_eff is compared with (model_strength of sigma_bar)
    sigma_bar: float
    t: float
    vertex: int  # vid it nucleated at (or branched from)
    theta_deg: float
    tips: list[Tip] = field(default_factory=list)
    parent: int | None = None  # the crack it branched from


def _unit(theta: float) -> np.ndarray:
    return np.array([math.cos(theta), math.sin(theta)])



def check_interval(scene: Any, h: float, c_d: float) -> float:
    """Physical time between crack checks: ``nucleation.interval``, else h_tip / (2 c_d)."""
    h_tip = scene.adapt.h_tip or 0.5 * h
    return float(scene.nucleation.interval or 0.5 * h_tip / c_d)

class CrackNetwork:
    """Cracks nucleated and grown on a serial mesh (see the module docstring).

    Args:
        mesh: The mesh (cells counter-clockwise; interface edges tagged with their label).
        scene: The validated scene.
        degree: DG degree of the state.
        materials: (rho, lam, mu) per material tag of ``mesh.mat``.
        h: The scene's cell size (defaults of h_tip).
        c_d, c_R: Fastest wave speed and the Rayleigh speed of the base material.
        boundary_label: Side ids of boundary edges (:func:`~fenics_rockfrac.remesh.TriMesh`).
    """

    def __init__(self, mesh: TriMesh, scene: Any, degree: int, materials: np.ndarray,
                 h: float, c_d: float, c_R: float, boundary_label: Any = None) -> None:
        self.mesh, self.scene, self.degree = mesh, scene, degree
        self.h = h
        self.boundary_label = boundary_label
        self.spec, ad = scene.nucleation, scene.adapt
        self.materials = np.asarray(materials, dtype=float)
        self.h_tip = ad.h_tip or 0.5 * h
        self.radius = ad.tip_radius or 2 * h
        self.length = self.spec.length or self.h_tip
        self.v_max = self.spec.max_speed or c_R
        self.interval = check_interval(scene, h, c_d)
        self.first = len(scene.interface)  # scene interfaces keep labels 0..first-1
        model, k = self.spec.model, self.spec.k
        self._f = effective_stress(model)
        self._params = model_parameters(model, k)
        self.cracks: list[Crack] = []
        self.events: list[dict[str, Any]] = []
        self.segment_log: list[dict[str, Any]] = []  # every inserted segment vs its plane
        self.growths = self.coalescences = self.branchings = 0
        self.limits_hit: dict[str, int] = {}
        self.remesh_energy = 0.0
        self.min_angle = float(mesh.min_angles().min()) if mesh.nc else math.inf

    # --- the check --------------------------------------------------------------------------
    def check(self, t: float, y: np.ndarray, fields: dict[str, np.ndarray],
              carry: np.ndarray | None = None
              ) -> tuple[bool, np.ndarray, dict[str, np.ndarray]]:
        """Grow, branch and nucleate at time t; refine and repair; transfer y and the fields.

        Args:
            t: The time.
            y: DG coefficients per cell of the mesh (mesh.nc, 5 nb).
            fields: Facet fields (D, eta, gap, s_bar) at the Gauss points of every crack edge
                of the mesh (``mesh.crack_edges()`` order).
            carry: A vector field per cell (mesh.nc, 2 nb), e.g. the displacement, moved by
                the same transfer; the result is left in ``self.carried`` (None without).

        Returns:
            (changed, y, fields) on the (possibly) modified mesh.
        """
        self.carried = carry
        mesh = self.mesh
        old = mesh.copy()
        s = self.decision_stresses(vertex_stresses(mesh, y, self.degree))
        th, smax, conj = critical_planes(s[:, 0], s[:, 1], s[:, 2], self._f, self._params)
        touched: list[int] = []
        self._grow(t, s, touched)
        self._nucleate(t, th, smax, conj, touched)
        if not touched:
            return False, y, fields
        self._adapt(touched)
        y_new = transfer(old, mesh, y, self.degree)
        if carry is not None:
            self.carried = transfer(old, mesh, carry, self.degree, blocks=(2,))
        e_old = self._energy(old, y)
        self.remesh_energy += self._energy(mesh, y_new) - e_old
        labels = self.crack_strengths()
        new_fields, fresh = transfer_facet_fields(
            old, mesh, fields, self.degree, bounds={"D": (0.0, 1.0), "eta": (0.0, 1.0)},
            fill={"D": 0.0, "eta": 1.0, "gap": 0.0, "s_bar": 0.0})
        _, lab = mesh.crack_edges()
        if np.any(fresh):
            new_fields["s_bar"][fresh] = np.array([labels.get(int(k), 0.0)
                                                   for k in lab[fresh]])[:, None]
        self.mesh = self.fresh_mesh(mesh)
        return True, y_new, new_fields

    def decision_stresses(self, s: np.ndarray) -> np.ndarray:
        """The vertex stresses the check decides on: rounded to a fixed quantum.

        The DG state of a run on several ranks differs from the serial one by round-off (sums
        in another order), and every decision of the network (a test against a strength, a
        direction that places vertices, and all the geometric predicates of the mesh
        operations after it) would carry that difference and, over many checks, now and then
        flip. Rounded to 1e-9 of the Weibull scale (mPa for MPa rock), the inputs are the same
        on any partition except when a value lies within round-off of a rounding boundary
        (about 1e-7 per value), far below any stress the model resolves.
        """
        q = 1e-9 * max(self.spec.s0, self.spec.s_min, 1.0)
        return np.round(s / q) * q

    def fresh_mesh(self, mesh: TriMesh) -> TriMesh:
        """The same mesh built anew from its arrays (rows, ids and tags kept).

        An edited TriMesh keeps free slots and a parent log that decide where its next edits
        go; a mesh rebuilt from the arrays (as a resumed run does from its checkpoint) has
        none. Starting every check from the rebuilt one makes a resumed run repeat the
        uninterrupted run exactly.
        """
        ce, lab = mesh.crack_edges()
        out = TriMesh(mesh.x.copy(), mesh.cells.copy(), crack_edges=ce, crack_labels=lab,
                      boundary_label=self.boundary_label, mat=mesh.mat.copy(),
                      vid=mesh.vid.copy())
        out.next_vid = mesh.next_vid
        return out

    def _energy(self, mesh: TriMesh, y: np.ndarray) -> float:
        rho, lam, mu = self.materials[mesh.mat].T
        return float(state_energy(mesh, y, self.degree, lam, mu, rho)["total"])

    def crack_strengths(self) -> dict[int, float]:
        """Label -> the strength s_bar of every crack (for the facet field s_bar)."""
        return {c.label: c.strength for c in self.cracks}

    # --- growth -----------------------------------------------------------------------------
    def _index(self) -> dict[int, int]:
        vid = self.mesh.vid
        return {int(v): i for i, v in enumerate(vid[: self.mesh.nv])}

    def _on_boundary(self) -> np.ndarray:
        mesh = self.mesh
        out = np.zeros(mesh.nv, dtype=bool)
        c, j = np.nonzero(mesh.edge_kind == BOUNDARY)
        out[mesh.cells[c, (j + 1) % 3]] = True
        out[mesh.cells[c, (j + 2) % 3]] = True
        return out

    def tip_stresses(self, s: np.ndarray, tips: list[int]) -> np.ndarray:
        """The stress at tips: the mean of the vertex stresses within ``adapt.tip_radius``.

        A process-zone average, weighted by patch area: the tip vertex's own stress grows
        without bound as the mesh is refined at a singular tip; the disk's mean does not.
        Read on the mesh of the check's start (the vertices whose stress ``s`` holds).
        """
        from scipy.spatial import cKDTree

        out = np.zeros((len(tips), 3))
        if not tips:
            return out
        x = self.mesh.x[: s.shape[0]]
        w = patch_areas(self.mesh)[: s.shape[0]]
        near = cKDTree(x).query_ball_point(x[tips], self.radius)
        for k, idx in enumerate(near):
            idx = np.asarray(idx, dtype=np.int64)
            out[k] = (w[idx, None] * s[idx]).sum(axis=0) / w[idx].sum()
        return out

    def _grow(self, t: float, s: np.ndarray, touched: list[int]) -> None:
        """Every active tip, tested on the process-zone stress of the check's start."""
        index = self._index()
        tips = [(c, tp) for c in list(self.cracks) for tp in c.tips if tp.active]
        at = [index[tp.vid] for _, tp in tips]
        st = self.tip_stresses(s, at)
        th, sm, cj = critical_planes(st[:, 0], st[:, 1], st[:, 2], self._f, self._params)
        for k, (crack, tip) in enumerate(tips):
            self._grow_tip(t, (float(th[k]), float(sm[k]), float(cj[k])), crack, tip,
                           touched)

    def _grow_tip(self, t: float, plane: tuple[float, float, float], crack: Crack, tip: Tip,
                  touched: list[int]) -> None:
        """One tip: the test on its (theta, s_eff, conjugate theta), the step, a branch."""
        th, sm, cj = plane
        if sm < crack.strength:
            tip.t_last = t  # arrested: it restarts from when it next passes
            return
        reach = self.v_max * (t - tip.t_last)
        if reach < 0.5 * self.h_tip:
            return  # not yet half a tip cell since it last moved
        self._count("speed")  # the step is the distance the tip speed allows
        i = self._index()[tip.vid]
        d = np.asarray(tip.direction)
        planes = [_unit(th), _unit(cj)]
        planes = [p if p @ d >= 0 else -p for p in planes]
        best = int(np.argmax([p @ d for p in planes]))
        self._extend(crack, tip, i, planes[best], reach, t, touched)
        other = planes[1 - best]
        if (sm >= (1.0 + self.spec.branch_margin) * crack.strength
                and abs(other @ planes[best]) < math.cos(math.radians(5.0))):
            self._branch(crack, i, other, reach, t, touched)

    def _insert(self, i: int, d: np.ndarray, length: float, label: int, t: float) -> Any:
        """insert_segment from vertex i along d; the chain's direction is logged against d."""
        res = insert_segment(self.mesh, i, d, length, label, min_angle_floor=self.spec.min_angle,
                             join_angle=JOIN_DEG, join_dist=JOIN_DIST * self.h_tip,
                             end_snap=END_SNAP, min_edge=MIN_EDGE * self.h_tip)
        if len(res.vertices) >= 2:
            x = self.mesh.x
            e = x[res.vertices[-1]] - x[res.vertices[0]]
            dev = math.degrees(math.atan2(abs(float(d[0] * e[1] - d[1] * e[0])), float(d @ e)))
            self.segment_log.append({"t": t, "crack": label - self.first,
                                     "asked_deg": math.degrees(math.atan2(d[1], d[0])),
                                     "deviation_deg": dev, "stop": res.stop,
                                     "length": float(np.linalg.norm(e))})
        return res

    def _extend(self, crack: Crack, tip: Tip, i: int, d: np.ndarray, reach: float, t: float,
                touched: list[int]) -> None:
        res = self._insert(i, d, reach, crack.label, t)
        if len(res.vertices) < 2:
            self._count("blocked")  # the tip waits (refinement may open a way)
            return
        self.growths += 1
        touched += res.vertices
        tip.vid = int(self.mesh.vid[res.vertices[-1]])
        tip.direction = (float(d[0]), float(d[1]))
        # the clock of the tip speed: a segment ending short of (past) what the speed allows
        # leaves the difference for the next step (takes it from it)
        tip.t_last = t - (reach - float(res.length)) / self.v_max
        if res.stop in ("boundary", "coalescence", "blocked"):
            tip.active = False
            if res.stop == "coalescence":
                self.coalescences += 1

    def _branch(self, crack: Crack, i: int, d: np.ndarray, reach: float, t: float,
                touched: list[int]) -> None:
        label = self.first + len(self.cracks)
        vid = int(self.mesh.vid[i])
        new = Crack(label, crack.strength, crack.sigma_bar, t, vid,
                    math.degrees(math.atan2(d[1], d[0]) % math.pi),
                    parent=self.cracks.index(crack))
        tip = Tip(vid, (float(d[0]), float(d[1])), True, t)
        new.tips = [Tip(vid, (-float(d[0]), -float(d[1])), False, t), tip]
        res = self._insert(i, d, reach, label, t)
        if len(res.vertices) < 2:
            self._count("blocked")
            return
        self.cracks.append(new)
        self.branchings += 1
        touched += res.vertices
        tip.vid = int(self.mesh.vid[res.vertices[-1]])
        if res.stop in ("boundary", "coalescence", "blocked"):
            tip.active = False
            self.coalescences += res.stop == "coalescence"

    # --- nucleation -------------------------------------------------------------------------
    def strengths(self) -> tuple[np.ndarray, np.ndarray]:
        """(sigma_bar, model strength) of every vertex for its current patch area."""
        sigma_bar = vertex_strengths(self.mesh, self.spec)
        return sigma_bar, model_strength(self.spec.model, self.spec.k, sigma_bar)

    def _eligible(self) -> np.ndarray:
        """Vertices that may nucleate: off cracks and the boundary, away from active tips."""
        mesh = self.mesh
        ok = ~self._on_boundary()
        ce, _ = mesh.crack_edges()
        ok[ce.ravel()] = False
        index = self._index()
        tips = [index[tp.vid] for c in self.cracks for tp in c.tips if tp.active]
        if tips:
            x = mesh.x[: mesh.nv]
            d = np.min(np.linalg.norm(x[:, None, :] - x[tips][None, :, :], axis=2), axis=1)
            ok &= d > self.radius
        return ok

    def _nucleate(self, t: float, th: np.ndarray, smax: np.ndarray, conj: np.ndarray,
                  touched: list[int]) -> None:
        n0 = smax.size  # the vertices of the check's start (growth may have added some)
        sigma_bar, strength = (a[:n0] for a in self.strengths())
        ok = self._eligible()[:n0]
        hit = np.flatnonzero(ok & (smax >= strength))
        if not hit.size:
            return
        vid = np.asarray(self.mesh.vid[:n0])
        plane = choose_plane(th, conj, self.spec.seed, vid)
        order = hit[np.argsort(-(smax[hit] / strength[hit]), kind="stable")]
        done = 0
        # vertex indices of the check's start stay valid: edits only append vertices
        for i in order:
            if self.spec.max_per_check and done >= self.spec.max_per_check:
                self._count("max_per_check")
                break
            if not self._eligible()[i]:
                continue  # a crack of this check came too close
            self._new_crack(t, int(i), float(plane[i]), float(smax[i]), float(sigma_bar[i]),
                            float(strength[i]), touched)
            done += 1

    def _new_crack(self, t: float, i: int, theta: float, s_eff: float, sigma_bar: float,
                   strength: float, touched: list[int]) -> None:
        label = self.first + len(self.cracks)
        vid = int(self.mesh.vid[i])
        crack = Crack(label, strength, sigma_bar, t, vid, math.degrees(theta % math.pi))
        for d in (_unit(theta), -_unit(theta)):
            i = self._index()[vid]
            res = self._insert(i, d, self.length, label, t)
            tip = Tip(vid, (float(d[0]), float(d[1])), True, t)
            if len(res.vertices) >= 2:
                touched += res.vertices
                tip.vid = int(self.mesh.vid[res.vertices[-1]])
                if res.stop in ("boundary", "coalescence", "blocked"):
                    tip.active = False
                    self.coalescences += res.stop == "coalescence"
            else:
                self._count("blocked")
                tip.active = False
            crack.tips.append(tip)
        if not self._chain(label):
            return  # nothing was inserted
        self.cracks.append(crack)
        self.events.append({"t": t, "vertex": vid, "theta_deg": crack.theta_deg,
                            "s_eff": s_eff, "sigma_bar": sigma_bar, "strength": strength})

    # --- the mesh ---------------------------------------------------------------------------
    def size_field(self) -> Any:
        """Target cell size: h_tip near active tips and along their cracks, h elsewhere.

        h_tip within tip_radius, growing by adapt.grading per unit distance beyond, up to the
        scene's h. The distance of a triangle is its centroid's distance to points sampled h_tip / 4
        apart along those cracks (and the tips), less its circumradius bound (half its
        diameter): never more than the true distance, so no cell is left too large.
        """
        from scipy.spatial import cKDTree

        mesh = self.mesh
        index = self._index()
        tips = [mesh.x[index[tp.vid]] for c in self.cracks for tp in c.tips if tp.active]
        pts = list(tips)
        for a, b in self._active_segments():
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / (0.25 * self.h_tip))))
            pts += list(a + np.linspace(0, 1, n + 1)[:, None] * (b - a))
        h, h_tip, r, g = self.h, self.h_tip, self.radius, self.scene.adapt.grading
        if not pts:
            return lambda T: np.full(len(T), h)
        tree = cKDTree(np.array(pts))

        def size(T: np.ndarray) -> np.ndarray:
            d, _ = tree.query(T.mean(axis=1))
            d = np.maximum(d - 0.5 * triangle_diameters(T), 0.0)
            return np.minimum(h, h_tip + g * np.maximum(d - r, 0.0))

        return size

    def _adapt(self, touched: list[int]) -> None:
        """Refine toward the size field, repair the angles, collapse cells far below it."""
        mesh = self.mesh
        floor = self.spec.min_angle
        chains = np.unique(np.array(touched, dtype=np.int64))
        size = self.size_field() if self.scene.adapt.refine else (
            lambda T: np.full(len(T), self.h))
        if self.scene.adapt.refine:
            refine_to(mesh, size)
        region = np.unique(np.concatenate([chains, self._low_quality_vertices(floor)]))
        repair(mesh, floor, region=region)
        # slivers left by crossings near vertices, and refinement a tip has left behind
        coarsen(mesh, size, min_angle_floor=floor)
        q = float(mesh.min_angles().min())
        self.min_angle = min(self.min_angle, q)
        if q < floor:
            self._count("quality")

    def _low_quality_vertices(self, floor: float) -> np.ndarray:
        bad = np.flatnonzero(self.mesh.min_angles() < floor)
        return np.unique(self.mesh.cells[bad].ravel())

    def _active_segments(self) -> np.ndarray:
        """Segments (n, 2, 2) of the cracks that still have an active tip."""
        active = {c.label for c in self.cracks if any(tp.active for tp in c.tips)}
        ce, lab = self.mesh.crack_edges()
        keep = np.isin(lab, list(active))
        return self.mesh.x[ce[keep]].reshape(-1, 2, 2)

    def _chain(self, label: int) -> list[int]:
        """The vertices (indices) of crack ``label`` in order along it."""
        ce, lab = self.mesh.crack_edges()
        e = ce[lab == label]
        if not len(e):
            return []
        nbrs: dict[int, list[int]] = {}
        for a, b in e:
            nbrs.setdefault(int(a), []).append(int(b))
            nbrs.setdefault(int(b), []).append(int(a))
        ends = [v for v, n in nbrs.items() if len(n) == 1]
        start = min(ends, key=lambda v: int(self.mesh.vid[v])) if ends else int(e[0, 0])
        out, prev = [start], -1
        while True:
            nxt = [w for w in nbrs[out[-1]] if w != prev]
            if not nxt or nxt[0] == start:
                break
            prev = out[-1]
            out.append(nxt[0])
        return out

    def interface_tables(self) -> list[dict[str, Any]]:
        """Every crack as an interface table (a polyline through its chain), labels in order."""
        sp = self.spec
        out = []
        x = self.mesh.x
        for c in self.cracks:
            chain = self._chain(c.label)
            out.append({"name": f"crack{c.label - self.first}",
                        "polyline": [[float(x[v, 0]), float(x[v, 1])] for v in chain],
                        "D": 0.0, "eta": 1.0, "k": sp.k, "model": sp.model,
                        "strength": c.strength, "c0": sp.c0, "tau": sp.tau, "a": sp.a})
        return out

    def _count(self, what: str) -> None:
        self.limits_hit[what] = self.limits_hit.get(what, 0) + 1

    # --- checkpoints ------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """The network (JSON-able); the mesh is stored by the caller."""
        return {"cracks": [asdict(c) for c in self.cracks], "events": self.events,
                "segment_log": self.segment_log,
                "growths": self.growths, "coalescences": self.coalescences,
                "branchings": self.branchings, "limits_hit": self.limits_hit,
                "remesh_energy": self.remesh_energy,
                "min_angle": self.min_angle if math.isfinite(self.min_angle) else None}

    def load_state(self, st: dict[str, Any]) -> None:
        """Continue from :meth:`state`."""
        self.cracks = []
        for c in st["cracks"]:
            tips = [Tip(int(tp["vid"]), tuple(tp["direction"]), bool(tp["active"]),
                        float(tp["t_last"])) for tp in c["tips"]]
            self.cracks.append(Crack(**{**c, "tips": tips}))
        self.events = st["events"]
        self.segment_log = st["segment_log"]
        self.growths, self.coalescences = st["growths"], st["coalescences"]
        self.branchings, self.limits_hit = st["branchings"], dict(st["limits_hit"])
        self.remesh_energy = st["remesh_energy"]
        self.min_angle = math.inf if st["min_angle"] is None else st["min_angle"]
