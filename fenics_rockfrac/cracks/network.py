"""The crack network on a serial mesh: nucleation, growth, branching, coalescence (MODEL.md §7).

Works on a :class:`~fenics_rockfrac.remesh.TriMesh` and the DG state in its cell order (rank 0
keeps both; the run's distributed mesh is rebuilt from them when they change). At a check at
time t, for the stress at every vertex (the area-weighted mean of the DG traces around it) and
the critical planes of the cracks' effective stress:

1. **Growth.** An active tip whose largest effective stress, on the mean stress of the disc of
   radius ``nucleation.zone`` around it (the process zone, :mod:`~fenics_rockfrac.cracks.zone`),
   reaches its crack's strength advances along the critical plane closest to the crack's
   current direction (the two conjugate planes are equally critical: the mirror images about
   the principal axes), by the distance the tip speed allows since it last moved
   (``nucleation.max_speed``, default the Rayleigh speed), once that distance reaches half the
   tip cell size; the segment is a chain of mesh edges exactly on the ray
   (:func:`~fenics_rockfrac.remesh.insert_segment`: crossed edges split on the ray, nearby free
   vertices moved onto it). Where the effective stress also exceeds the strength by
   ``nucleation.branch_margin`` the tip branches: a new crack starts there along the other
   plane. A tip stops at the boundary, or where it meets another crack (coalescence); a tip
   below its strength is arrested (it restarts from the time it next passes).
2. **Nucleation.** The flaws of the body (one per zone^2 of a fixed lattice, positions and
   Weibull strengths keyed to the seed and the lattice square, not to the mesh:
   :class:`~fenics_rockfrac.cracks.zone.Flaws`) farther than the zone from every crack, whose
   largest effective stress on the disc-mean stress reaches their strength, nucleate a crack at
   their position on the critical plane (one of the two conjugates, picked by the seed),
   ``nucleation.length`` (default the zone) along each side; most critical first, each new
   crack shielding the flaws within the zone of it. Why the count per area then does not
   depend on h: :mod:`~fenics_rockfrac.cracks.zone`.
3. **Mesh.** Refinement to ``adapt.h_tip`` within ``adapt.tip_radius`` (default the larger of
   the zone and 4 h_tip) of every active tip and
   along the cracks that have one, then flips and smoothing toward the angle floor, and the
   removal of the cells at the cracks below SLIVER_AIM h_tip (flips, and collapses that may
   remove crack vertices along straight runs: the crack geometry stays exact); the DG
   state and the crack facet fields move by the conservative transfer of
   :mod:`~fenics_rockfrac.remesh` and the energy change is booked (``remesh_energy``).

Every limit that binds is counted in ``limits_hit``: ``speed`` (a growth step limited by the
tip speed), ``max_per_check`` (a cap on nucleations), ``blocked`` (a segment that could not be
inserted), ``quality`` (a check that left an angle below the floor), ``sliver`` (a check that
left a cell whose inscribed diameter, which the time step follows, is below SLIVER_LIMIT h_tip:
after the refinement and repair the cells below SLIVER_AIM h_tip next to the cracks are
flipped or collapsed, crack and boundary vertices on straight runs included,
:func:`~fenics_rockfrac.remesh.remove_slivers`; what is left is the geometry of two cracks
that meet or pass at a small angle).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from fenics_rockfrac.cracks.nucleation import choose_plane
from fenics_rockfrac.cracks.zone import (
    MONOTONE_MODELS,
    Flaws,
    Locator,
    disc_mean,
    segment_distances,
    stress_bound,
    stresses_at,
    zone_length,
)
from fenics_rockfrac.interface.strength import (
    critical_planes,
    effective_stress,
    model_parameters,
    model_strength,
)
from fenics_rockfrac.remesh import (
    FREE,
    SLIVER_AIM,
    EditMemo,
    TriMesh,
    coarsen,
    insert_segment,
    refine_to,
    remove_slivers,
    repair,
    state_energy,
    transfer,
    transfer_facet_fields,
    triangle_diameters,
)
from fenics_rockfrac.remesh.quality import grow_region

if TYPE_CHECKING:
    from fenics_rockfrac.scene.schema import Scene

__all__ = ["Crack", "CrackNetwork", "Tip", "check_interval", "insert_options"]

FIELDS = ("D", "eta", "gap", "s_bar", "slip")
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
# a segment crossing a crack edge at less than ACUTE_DEG ends at that edge's nearer end (ahead
# of it) instead of splitting it next to a crack vertex: at 15 deg the wedge cell between the
# two cracks, sides of h_tip, still has an inscribed diameter of 0.23 h_tip, above the aim
ACUTE_DEG = 15.0
# ... and one passing a crack (fixed boundary) vertex ahead within ACUTE_GAP h_tip of its ray
# ends there: the cells between the ray and that vertex would be about the gap thin, so the
# gap is the study's bound on the inscribed diameter (SLIVER_LIMIT)
ACUTE_GAP = 0.05
# a segment ending on a crack or boundary edge (a coalescence, the boundary) within END_JOIN
# h_tip of a vertex of it that no sliver pass can remove (a crack bend, end or junction, a
# corner of the bore polygon) ends at that vertex: the edge between the two, of length L, would
# bound every cell at it to an inscribed diameter below L (0.58 L when equilateral), so L must
# be about 2 SLIVER_LIMIT for the cells to clear it; it bends the last edge by at most that
# (measured: rectangle seed 0 and the wellbore seeds, crack_direction_deg in the report)
END_JOIN = 0.1
# a check that leaves a cell with an inscribed diameter below SLIVER_LIMIT h_tip counts a
# ``sliver`` limit: the bound of the study (issue 19), the time step 20x below the tip cells'
SLIVER_LIMIT = 0.05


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



def insert_options(h_tip: float, sliver_rules: bool = True) -> dict[str, float]:
    """The options the network inserts every segment with (:func:`insert_segment` keywords).

    Args:
        h_tip: The tip cell size the lengths are scaled by (m).
        sliver_rules: False turns the acute-crossing, gap and end joins off (what they
            prevent can then be seen).
    """
    on = 1.0 if sliver_rules else 0.0
    return {"join_angle": JOIN_DEG, "join_dist": JOIN_DIST * h_tip, "end_snap": END_SNAP,
            "min_edge": MIN_EDGE * h_tip, "acute_deg": on * ACUTE_DEG,
            "acute_gap": on * ACUTE_GAP * h_tip, "end_join": on * END_JOIN * h_tip}


def check_interval(scene: Scene, h: float, c_d: float) -> float:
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

    def __init__(self, mesh: TriMesh, scene: Scene, degree: int, materials: np.ndarray,
                 h: float, c_d: float, c_R: float, boundary_label: Any = None) -> None:
        self.mesh, self.scene, self.degree = mesh, scene, degree
        self.h = h
        self.boundary_label = boundary_label
        self.spec, ad = scene.nucleation, scene.adapt
        self.materials = np.asarray(materials, dtype=float)
        self.h_tip = ad.h_tip or 0.5 * h
        self.zone = zone_length(self.spec, c_R)
        self.radius = ad.tip_radius or max(self.zone, 4.0 * self.h_tip)  # refined around tips
        self.length = self.spec.length or self.zone
        if self.zone < self.h_tip:
            warnings.warn(f"nucleation.zone = {self.zone:.3g} m is smaller than adapt.h_tip = "
                          f"{self.h_tip:.3g} m: the tip cells do not resolve the process zone "
                          "(the stresses at tips and flaws follow the mesh there); set "
                          "adapt.h_tip <= zone / 2 or a larger zone", stacklevel=2)
        self.v_max = self.spec.max_speed or c_R
        self.interval = check_interval(scene, h, c_d)
        self.first = len(scene.interface)  # scene interfaces keep labels 0..first-1
        model, k = self.spec.model, self.spec.k
        self._f = effective_stress(model)
        self._params = model_parameters(model, k)
        self.cracks: list[Crack] = []
        self.events: list[dict[str, Any]] = []
        self.segment_log: list[dict[str, Any]] = []  # every inserted segment vs its plane
        self.series: list[list[float]] = []  # a row per check (driver.SERIES)
        self.growths = self.coalescences = self.branchings = 0
        self.limits_hit: dict[str, int] = {}
        self.remesh_energy = 0.0
        self.min_angle = float(mesh.min_angles().min()) if mesh.nc else math.inf
        self.min_inscribed = float(mesh.inscribed_diameters().min()) if mesh.nc else math.inf
        # the sliver and coarsening tries that found no edit, skipped while their cells stay
        # as they were (the same edits: remesh.quality.EditMemo)
        self._sliver_memo, self._coarsen_memo = EditMemo("cell"), EditMemo("vertex")
        be, _ = mesh.boundary_edges()
        self.flaws = Flaws.in_body(Locator(mesh.x, mesh.cells),
                                   (mesh.x[be[:, 0]], mesh.x[be[:, 1]]), self.zone, self.spec)
        self.flaw_strength = np.asarray(model_strength(model, k, self.flaws.sigma_bar),
                                        dtype=float)
        self._flaw_guess: np.ndarray | None = None  # the cells of their disc points, last check

    # --- the check --------------------------------------------------------------------------
    def check(self, t: float, y: np.ndarray, fields: dict[str, np.ndarray],
              carry: np.ndarray | None = None
              ) -> tuple[bool, np.ndarray, dict[str, np.ndarray]]:
        """Grow, branch and nucleate at time t; refine and repair; transfer y and the fields.

        Args:
            t: The time.
            y: DG coefficients per cell of the mesh (mesh.nc, 5 nb).
            fields: Facet fields (D, eta, gap, s_bar, slip) at the Gauss points of every crack edge
                of the mesh (``mesh.crack_edges()`` order).
            carry: A vector field per cell (mesh.nc, 2 nb), e.g. the displacement, moved by
                the same transfer; the result is left in ``self.carried`` (None without).

        Returns:
            (changed, y, fields) on the (possibly) modified mesh.
        """
        self.carried = carry
        mesh = self.mesh
        old = mesh.copy()
        loc = Locator(mesh.x, mesh.cells)
        hits = self._critical_flaws(loc, y)  # on the state of the check's start
        touched: list[int] = []
        self._grow(t, loc, y, touched)
        self._nucleate(t, hits, touched)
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
            fill={"D": 0.0, "eta": 1.0, "gap": 0.0, "s_bar": 0.0, "slip": 0.0})
        _, lab = mesh.crack_edges()
        if np.any(fresh):
            new_fields["s_bar"][fresh] = np.array([labels.get(int(k), 0.0)
                                                   for k in lab[fresh]])[:, None]
        self.mesh = self.fresh_mesh(mesh)
        return True, y_new, new_fields

    def mean_stress(self, y: np.ndarray) -> tuple[float, float, float]:
        """The area mean of the stress over the body (sxx, syy, sxy) of the state y.

        Edge-midpoint rule per cell (exact for the P1 and P2 fields of degrees 1 and 2).
        """
        mesh = self.mesh
        nc = mesh.nc
        A = mesh.areas()
        tot = np.zeros(3)
        for lam in ((0.5, 0.5, 0.0), (0.0, 0.5, 0.5), (0.5, 0.0, 0.5)):
            L = np.broadcast_to(np.array(lam), (nc, 3))
            tot += A @ stresses_at(y, self.degree, np.arange(nc), L) / 3.0
        sxx, syy, sxy = tot / A.sum()
        return float(sxx), float(syy), float(sxy)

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

    def zone_stresses(self, loc: Locator, y: np.ndarray, centres: np.ndarray,
                      guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The process-zone stress at points: the mean over the disc of radius ``zone``.

        Rounded as :meth:`decision_stresses`. A tip's own stress grows without bound as the
        mesh is refined at a singular tip; the disc's mean does not. Returns the stresses and
        the cells of the disc points (:func:`~fenics_rockfrac.cracks.zone.disc_mean`).
        """
        s, cells = disc_mean(loc, y, self.degree, centres, self.zone, guess)
        return self.decision_stresses(s), cells

    def _grow(self, t: float, loc: Locator, y: np.ndarray, touched: list[int]) -> None:
        """Every active tip, tested on the process-zone stress of the check's start."""
        index = self._index()
        tips = [(c, tp) for c in list(self.cracks) for tp in c.tips if tp.active]
        at = [index[tp.vid] for _, tp in tips]
        st, _ = self.zone_stresses(loc, y, self.mesh.x[at])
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
                             **insert_options(self.h_tip))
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
        """(sigma_bar, model strength) of every flaw (:class:`~.zone.Flaws`)."""
        return self.flaws.sigma_bar, self.flaw_strength

    def _crack_segments(self) -> tuple[np.ndarray, np.ndarray]:
        ce, _ = self.mesh.crack_edges()
        x = self.mesh.x
        return x[ce[:, 0]], x[ce[:, 1]]

    def eligible_flaws(self) -> np.ndarray:
        """Flaws that may nucleate: not yet nucleated, farther than the zone from every crack."""
        fl = self.flaws
        ok = ~fl.used
        if ok.any():
            a, b = self._crack_segments()
            ok[ok] = segment_distances(fl.x[ok], a, b, within=self.zone) > self.zone
        return ok

    def _critical_flaws(self, loc: Locator, y: np.ndarray) -> dict[str, np.ndarray]:
        """The eligible flaws whose disc-mean s_eff reaches their strength, and their planes."""
        fl = self.flaws
        if self._flaw_guess is None or len(self._flaw_guess) != len(fl.x):
            self._flaw_guess = np.full((len(fl.x), 16), -1, dtype=np.int64)
        idx = np.flatnonzero(self.eligible_flaws())
        s, cells = self.zone_stresses(loc, y, fl.x[idx], self._flaw_guess[idx])
        if cells.shape[1] == self._flaw_guess.shape[1]:
            self._flaw_guess[idx] = cells
        strength = self.flaw_strength[idx]
        if self.spec.model in MONOTONE_MODELS:  # most flaws are far below their strength
            keep = stress_bound(s, self._f, self._params) >= strength
            idx, s, strength = idx[keep], s[keep], strength[keep]
        th, smax, conj = critical_planes(s[:, 0], s[:, 1], s[:, 2], self._f, self._params)
        hit = smax >= strength
        return {"flaw": idx[hit], "theta": th[hit], "conj": conj[hit], "s_eff": smax[hit]}

    def _nucleate(self, t: float, hits: dict[str, np.ndarray], touched: list[int]) -> None:
        """The critical flaws, most critical first, each crack shielding those near it."""
        fl = self.flaws
        k = hits["flaw"]
        if not k.size:
            return
        strength = self.flaw_strength[k]
        plane = choose_plane(hits["theta"], hits["conj"], self.spec.seed, fl.key[k])
        order = np.argsort(-(hits["s_eff"] / strength), kind="stable")
        # shielded by the cracks as they are after this check's growth, then by each new one
        a, b = self._crack_segments()
        dist = segment_distances(fl.x[k], a, b, within=self.zone)
        done = 0
        for j in order:
            if dist[j] <= self.zone:
                continue
            if self.spec.max_per_check and done >= self.spec.max_per_check:
                self._count("max_per_check")
                break
            label = self._new_crack(t, int(k[j]), float(plane[j]), float(hits["s_eff"][j]),
                                    touched)
            if label is None:
                continue
            done += 1
            # the crack as asked (its chain on the mesh differs by the end snap): shielding
            # within one check does not depend on how the mesh resolves it
            d = self.length * _unit(float(plane[j]))
            p = fl.x[k[j]]
            dist = np.minimum(dist, segment_distances(fl.x[k], (p - d)[None], (p + d)[None]))

    def _vertex_at(self, p: np.ndarray) -> int | None:
        """A mesh vertex at p (a flaw): made where p lies, the mesh resolving it.

        The cell holding p split at p where p is well inside it (every barycentric >= 0.2:
        the three cells keep a fifth of its area or more); else the free vertex of that cell
        nearest p moved onto it where the star stays above the angle floor; else, next to a
        free edge, that edge split at p's projection (clipped to its middle half); else that
        nearest free vertex as it is (p resolved to within the cell size). None where p lies
        in no cell or its cell has no free vertex.
        """
        mesh = self.mesh
        c, lam = Locator(mesh.x, mesh.cells).locate(p[None])
        if c[0] < 0:
            return None
        tri = [int(v) for v in mesh.cells[c[0]]]
        lam = lam[0]
        if lam.min() >= 0.2:
            return mesh.split_cell(int(c[0]), p)[0]
        free = [k for k in np.argsort(-lam) if mesh.is_free_vertex(tri[k])]
        if free and mesh.move_vertex(tri[free[0]], p, min_angle=self.spec.min_angle):
            return tri[free[0]]
        i = int(np.argmin(lam))
        a, b = tri[(i + 1) % 3], tri[(i + 2) % 3]
        xa, xb = mesh.x[a], mesh.x[b]
        s = float(np.clip((p - xa) @ (xb - xa) / ((xb - xa) @ (xb - xa)), 0.25, 0.75))
        if mesh.edge_tag(a, b)[0] == FREE:
            return mesh.split_edge(a, b, xa + s * (xb - xa))[0]
        return tri[free[0]] if free else None

    def _new_crack(self, t: float, flaw: int, theta: float, s_eff: float,
                   touched: list[int]) -> int | None:
        """A crack at a flaw along theta; its label, or None where nothing could be inserted."""
        fl = self.flaws
        fl.used[flaw] = True  # a flaw nucleates once (or is given up where it cannot)
        start = self._vertex_at(fl.x[flaw])
        if start is None:
            self._count("blocked")
            return None
        label = self.first + len(self.cracks)
        vid = int(self.mesh.vid[start])
        touched.append(start)
        sigma_bar, strength = float(fl.sigma_bar[flaw]), float(self.flaw_strength[flaw])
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
            return None  # nothing was inserted
        self.cracks.append(crack)
        self.events.append({"t": t, "vertex": vid, "x": float(fl.x[flaw, 0]),
                            "y": float(fl.x[flaw, 1]), "theta_deg": crack.theta_deg,
                            "s_eff": s_eff, "sigma_bar": sigma_bar, "strength": strength})
        return label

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
        chain_vids = mesh.vid[chains].copy()  # coarsening renames vertices: keep the ids
        size = self.size_field() if self.scene.adapt.refine else (
            lambda T: np.full(len(T), self.h))
        if self.scene.adapt.refine:
            refine_to(mesh, size)
        region = np.unique(np.concatenate([chains, self._low_quality_vertices(floor)]))
        repair(mesh, floor, region=region)
        # slivers left by crossings near vertices, and refinement a tip has left behind
        coarsen(mesh, size, min_angle_floor=floor, memo=self._coarsen_memo)
        self._remove_slivers(chain_vids, floor)
        q = float(mesh.min_angles().min())
        self.min_angle = min(self.min_angle, q)
        if q < floor:
            self._count("quality")
        d = float(mesh.inscribed_diameters().min())
        self.min_inscribed = min(self.min_inscribed, d)
        if d < SLIVER_LIMIT * self.h_tip:
            self._count("sliver")

    def _remove_slivers(self, chain_vids: np.ndarray, floor: float) -> None:
        """Cells below SLIVER_AIM h_tip at the cracks or near this check's chains, removed.

        Only there: a fine part of the scene's own mesh (e.g. a wellbore's wall) is left as
        it was made. Every tip stays (its vertex is where the crack grows from).
        """
        mesh = self.mesh
        ce, _ = mesh.crack_edges()
        index = self._index()
        chains = np.array([index[int(v)] for v in chain_vids if int(v) in index], dtype=np.int64)
        near = grow_region(mesh, chains, 2)
        region = np.unique(np.concatenate([ce.ravel(), near]))
        keep = [tp.vid for c in self.cracks for tp in c.tips]
        remove_slivers(mesh, self.h_tip, SLIVER_AIM, floor, region=region, keep=keep,
                       memo=self._sliver_memo)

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
                        "strength": c.strength, "c0": sp.c0, "tau": sp.tau, "a": sp.a,
                        "friction": asdict(sp.friction)})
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
                "min_angle": self.min_angle if math.isfinite(self.min_angle) else None,
                "min_inscribed": (self.min_inscribed if math.isfinite(self.min_inscribed)
                                  else None),
                "flaws_used": [int(i) for i in np.flatnonzero(self.flaws.used)],
                "series": self.series}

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
        mi = st.get("min_inscribed")  # absent in checkpoints written before it was kept
        if mi is not None:
            self.min_inscribed = float(mi)
        self.series = [list(r) for r in st.get("series", [])]
        self.flaws.used[:] = False
        self.flaws.used[np.asarray(st.get("flaws_used", []), dtype=np.int64)] = True
        self._flaw_guess = None
