"""Interface facets in a tent: the target values of MODEL.md section 4 with iterated modes.

On a vertical facet over an interface edge the flux is the mix (9)-(10) of bonded, slip and
separation. For fixed modes (contact or separation, stick or slip, slip direction) each part
is linear in the two traces (:mod:`fenics_rockfrac.forms.spacetime`), so a tent is solved for
fixed modes, the modes are re-evaluated from the solution with the model functions of
:mod:`fenics_rockfrac.interface` (bonded traction averaged over the facet), and the tent is
solved again until the modes repeat. Modes are per spacetime facet: a switch inside a tent's
time span is resolved to the tent height (as the paper's aSDG resolves it by refinement).
Both sides of an edge use the modes evaluated from the side of the lower cell index (the modes
are side-invariant; this only removes round-off differences at s_B,1 = 0).

The normal gap is carried at the p + 1 Gauss points of every interface edge, at the front's
time there: each tent adds, along its vertical facet, the time integral of (v*- - v*+) . n of
the final modes (Gauss in time, exact for the degree-p traces). Separation holds where the
facet's mean bonded normal traction or mean gap is positive (MODEL.md section 4).

Eta (contact relaxation over t_contact) and D (the exact damage update of
:mod:`fenics_rockfrac.interface.damage` under the effective stress of the interface's model)
follow at each point from the bonded traction at the end of its span, explicitly staggered like
the other methods' step-end updates; a facet's modes use its points' mean D and eta.

Crack-face pressure p g(t) (``interface.pressure``) is the traction S = -p g(t) n on each face
(n its own outward normal) in the separation part: the separation flux is the free one plus
the data part of a prescribed traction S (``vertical:traction-data``, affine in S), so it adds
a_S times that load to the tent's right-hand side at every mode iteration, S enters the gap
rate, and its work a_S int S . v* over each face is booked (``crack_work``, part of ``work``),
as DG-RK books it.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any, overload

import basix
import numpy as np

from fenics_rockfrac.asdg.exterior import facet_normal
from fenics_rockfrac.asdg.kernels import tabulate_reference
from fenics_rockfrac.asdg.systems import Coupling, neighbour_block, solve_tents
from fenics_rockfrac.compat import quadrature
from fenics_rockfrac.interface.modes import interface_modes
from fenics_rockfrac.interface.points import advance_points
from fenics_rockfrac.interface.riemann import Side, bonded, separation, slip
from fenics_rockfrac.interface_set import GAP_TOL, law_of
from fenics_rockfrac.material import impedances
from fenics_rockfrac.timefunctions import from_spec

if TYPE_CHECKING:
    from fenics_rockfrac.asdg.dispatch import BoundaryDispatch
    from fenics_rockfrac.asdg.energy import BoundaryEnergy
    from fenics_rockfrac.asdg.tentmesh import TentMesh

__all__ = ["MAX_MODE_ITERATIONS", "InterfaceStore"]

MAX_MODE_ITERATIONS = 8
# three points on each vertical reference facet (1: vertices 0, 2, 3; 2: vertices 0, 1, 3)
_BARY = np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])
_VERTS = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
_FACET_POINTS = {f: _BARY @ _VERTS[list(vs)] for f, vs in ((1, (0, 2, 3)), (2, (0, 1, 3)))}


class InterfaceStore:
    """The interface facets of the tents: their point fields, modes and crack-face loads.

    Args:
        mesh: The solver's shared state (``iface``: the interface of each edge).
        dispatch: The boundary dispatch (the crack-face traction's data form).
        energy: The boundary energy (the crack-face pressure's work, booked in its ledger).

    Attributes:
        gap, D, eta, s_bar: (n_edges, p + 1) the point fields at the Gauss points of every
            interface edge (empty without interfaces).
        mode_iterations: Mode iterations so far (one per solve of a chunk's tents).
        mode_unconverged: Chunks whose modes did not repeat in :data:`MAX_MODE_ITERATIONS`.
    """

    def __init__(self, mesh: TentMesh, dispatch: BoundaryDispatch,
                 energy: BoundaryEnergy) -> None:
        self.mesh, self.dispatch, self.energy = mesh, dispatch, energy
        domain = mesh.domain
        specs = domain.scene.interface
        self.laws = [law_of(s) for s in specs]
        self.evolving = [s.D < 1.0 for s in specs]
        geo = domain.interfaces
        self.gap_tol = GAP_TOL * geo.shortest if geo is not None else 0.0
        self.iface_par = {key: np.array([getattr(sp, key) for sp in specs], dtype=float)
                          for key in ("D", "eta", "k")}
        self.mode_iterations = 0
        self.mode_unconverged = 0
        self._edges()

    def _edges(self) -> None:
        """Interface edges, their Gauss points (from the lower vertex) and the gap there."""
        mesh = self.mesh
        iface = mesh.iface
        rows = np.argwhere(iface >= 0)
        c = mesh.cells
        ends = np.sort(np.column_stack([c[rows[:, 0], (rows[:, 1] + 1) % 3],
                                        c[rows[:, 0], (rows[:, 1] + 2) % 3]]), axis=1)
        verts, inv = np.unique(ends.reshape(-1, 2), axis=0, return_inverse=True)
        self.iface_edge = np.full((mesh.nc, 3), -1, dtype=np.int64)
        self.iface_edge[rows[:, 0], rows[:, 1]] = inv.ravel()
        self.edge_verts = verts
        s, _ = quadrature(basix.CellType.interval, 2 * mesh.p + 1)
        self.edge_s = s[:, 0]
        ne, nq = verts.shape[0], self.edge_s.size
        self.gap = np.zeros((ne, nq))
        # the interface of each edge, and its point fields (damage, contact fraction, strength)
        self.edge_itf = np.zeros(ne, dtype=np.int64)
        self.edge_itf[inv.ravel()] = iface[rows[:, 0], rows[:, 1]]
        specs = mesh.domain.scene.interface
        par = {key: np.array([getattr(sp, key) for sp in specs], dtype=float)[self.edge_itf]
               for key in ("D", "eta", "strength", "c0", "tau", "a", "t_contact")}
        self.edge_par = par
        self.D = np.repeat(par["D"][:, None], nq, axis=1)
        self.eta = np.repeat(par["eta"][:, None], nq, axis=1)
        self.s_bar = np.repeat(par["strength"][:, None], nq, axis=1)  # per point, as in DG-RK
        th, wt = quadrature(basix.CellType.interval, 2 * mesh.p + 1)
        self.time_rule = (th[:, 0], wt)
        self.iface_p0 = np.array([float(sp.pressure) for sp in specs])
        self.iface_pg = [np.vectorize(from_spec(sp.time), otypes=[float]) for sp in specs]
        self.has_pressure = bool(np.any(self.iface_p0 != 0.0))

    def edge_points(self) -> np.ndarray:
        """(n_edges, p + 1, 2) coordinates of the Gauss points of the point fields."""
        x = self.mesh.x
        xa, xb = x[self.edge_verts[:, 0]], x[self.edge_verts[:, 1]]
        return xa[:, None, :] + self.edge_s[None, :, None] * (xb - xa)[:, None, :]

    def _crack_traction(self, itf: np.ndarray, pts: np.ndarray,
                        n: np.ndarray) -> np.ndarray:
        """S = -p g(t) n at spacetime points (ne, nq, 3) of facets on interfaces itf (ne,).

        ``n`` (ne, 2): each facet's own outward normal. Returns (ne, nq, 2).
        """
        out = np.zeros((*pts.shape[:2], 2))
        for i in np.unique(itf):
            p0 = self.iface_p0[int(i)]
            if p0 == 0.0:
                continue
            sel = itf == i
            g = self.iface_pg[int(i)](pts[sel][:, :, 2])
            out[sel] = -p0 * g[..., None] * n[sel][:, None, :]
        return out

    def pressure_load(self, X: np.ndarray, cell: np.ndarray, f: int,
                       itf: np.ndarray) -> np.ndarray | None:
        """The crack-face traction's data part of the separation flux at facets f of X.

        None where no interface has a pressure.
        """
        if not self.has_pressure or X.shape[0] == 0:
            return None
        const = np.zeros((X.shape[0], 8))
        const[:, :3] = const[:, 3:6] = self.mesh.material[cell]
        out: np.ndarray = self.dispatch.data_load(
            X, const, f, "vertical:traction-data",
            lambda pts, n: self._crack_traction(itf, pts, n))
        return out

    @overload
    def with_pressure(self, rhs: np.ndarray, blocks: list[dict[str, Any]],
                      modes: list[np.ndarray], ne: int) -> np.ndarray: ...

    @overload
    def with_pressure(self, rhs: np.ndarray | None, blocks: list[dict[str, Any]],
                      modes: list[np.ndarray], ne: int) -> np.ndarray | None: ...

    def with_pressure(self, rhs: np.ndarray | None, blocks: list[dict[str, Any]],
                      modes: list[np.ndarray], ne: int) -> np.ndarray | None:
        """The right-hand side (or extra load) plus a_S times each facet's pressure load."""
        if not any(b.get("P") is not None for b in blocks):
            return rhs
        out = np.zeros((ne, self.mesh.nd)) if rhs is None else rhs.copy()
        for b, m in zip(blocks, modes, strict=True):
            if b.get("P") is not None:
                out[b["ii"]] -= m[:, 2, None] * b["P"]
        return out

    def _pressure_work(self, blocks: list[dict[str, Any]], modes: list[np.ndarray],
                       X: np.ndarray, sol: np.ndarray, cell: np.ndarray) -> None:
        """Book a_S int S . v* over every interface face (both sides) of the solved tents."""
        for b, m in zip(blocks, modes, strict=True):
            if b.get("P") is None or not np.any(m[:, 2] > 0):
                continue
            ii, itf = b["ii"], b["itf"]
            e = self.energy.power(
                X[ii], sol[ii], cell[ii], b["f"], "traction", None,
                data=functools.partial(self._crack_traction, itf), weight=m[:, 2])
            ledger = self.energy.ledger
            ledger.work += e
            ledger.crack_work += e

    def blocks(self, isel: np.ndarray, f: int, on_itf: np.ndarray,
                          nb_cell: np.ndarray, tent: np.ndarray, key: np.ndarray,
                          srt: np.ndarray, X: np.ndarray, cm: np.ndarray,
                          fa: np.ndarray, cell: np.ndarray, lf: np.ndarray) -> dict[str, Any]:
        """Every mode's matrices and the geometry for mode evaluation at facets isel."""
        mesh = self.mesh
        kern = mesh.kern
        ii = isel
        out: dict[str, Any] = {"ii": ii, "itf": on_itf[ii], "f": f,
                               "edge": self.iface_edge[cell[ii], lf[ii]]}
        out["Bs"] = kern.tabulate("vertical:bonded", X[ii], cm[ii], fa[ii])
        out["j"], out["Bn"] = neighbour_block(mesh, "vertical:neighbour", ii, nb_cell, tent, key,
                                              srt, X, cm, fa)
        out["Fs"] = kern.tabulate("vertical:free", X[ii], cm[ii], fa[ii])
        out["P"] = self.pressure_load(X[ii], cell[ii], f, on_itf[ii])
        for sign in (1.0, -1.0):
            cmk = cm.copy()
            cmk[ii, 6] = self.iface_par["k"][on_itf[ii]]
            cmk[ii, 7] = sign
            out[f"Ss{sign:+.0f}"] = kern.tabulate("interface:slip", X[ii], cmk[ii], fa[ii])
            out[f"Sn{sign:+.0f}"] = neighbour_block(mesh, "interface:slip-neighbour", ii, nb_cell,
                                                    tent, key, srt, X, cmk, fa)[1]
        self.geometry(out, X)
        return out

    def geometry(self, out: dict[str, Any], X: np.ndarray) -> None:
        """Add to ``out`` (facets ii of side f, neighbours j) what mode evaluation needs.

        The outward spatial normal of each facet and both tetrahedra's bases at its points.
        """
        ii, f = out["ii"], out["f"]
        out["n"] = facet_normal(X[ii], f)
        R = _FACET_POINTS[f]
        p, nn = self.mesh.p, self.mesh.nn
        out["tab_own"] = tabulate_reference("tetrahedron", p, R)  # (3, nn)
        Xi, Xj = X[ii], X[out["j"]]
        Ji = np.transpose(Xi[:, 1:] - Xi[:, :1], (0, 2, 1))
        Jj = np.transpose(Xj[:, 1:] - Xj[:, :1], (0, 2, 1))
        phys = Xi[:, :1, :] + np.einsum("nij,aj->nai", Ji, R)
        ref = np.linalg.solve(Jj[:, None], (phys - Xj[:, :1, :])[..., None])[..., 0]
        out["tab_nb"] = tabulate_reference("tetrahedron", p, ref.reshape(-1, 3)).reshape(
            ii.size, R.shape[0], nn)

    def modes(self, blocks: list[dict[str, Any]], state: np.ndarray,
               cell: np.ndarray) -> list[np.ndarray]:
        """(a_B, a_SL, a_S, slip sign) per interface facet from the traces of ``state``."""
        nn, material = self.mesh.nn, self.mesh.material
        cs = state.reshape(-1, nn, 5)
        res = []
        for b in blocks:
            ii, j, n = b["ii"], b["j"], b["n"]
            Up = np.einsum("qa,eac->eqc", b["tab_own"], cs[ii])
            Um = np.einsum("eqa,eac->eqc", b["tab_nb"], cs[j])
            Z = [impedances(*material[c].T[:, :, None]) for c in (cell[ii], cell[j])]
            nv = np.broadcast_to(n.T[:, :, None], (2, ii.size, Up.shape[1]))

            def traction(U: np.ndarray, nv: np.ndarray = nv) -> np.ndarray:
                sxx, syy, sxy = U[..., 2], U[..., 3], U[..., 4]
                return np.array([sxx * nv[0] + sxy * nv[1], sxy * nv[0] + syy * nv[1]])

            vel = [np.moveaxis(U[..., :2], -1, 0) for U in (Up, Um)]
            B = bonded(Side(traction(Up), vel[0], *Z[0]), Side(traction(Um), vel[1], *Z[1]), nv)
            sB_n = (B.s[0] * nv[0] + B.s[1] * nv[1]).mean(axis=1)
            tau_s = (-B.s[0] * nv[1] + B.s[1] * nv[0]).mean(axis=1)
            itf = b["itf"]
            k = self.iface_par["k"][itf]
            D, eta = self.D[b["edge"]].mean(axis=1), self.eta[b["edge"]].mean(axis=1)
            gap = self.gap[b["edge"]].mean(axis=1)
            M = interface_modes(sB_n, np.abs(tau_s), gap - self.gap_tol, D, eta, k)
            res.append(np.column_stack([M.a_B, M.a_SL, M.a_S, np.where(tau_s < 0, -1.0, 1.0)]))
        # both sides of an edge: the modes of the side with the lower cell index
        ii_all = np.concatenate([b["ii"] for b in blocks])
        j_all = np.concatenate([b["j"] for b in blocks])
        m_all = np.concatenate(res)
        ne = cell.size
        pkey = ii_all * ne + j_all
        order = np.argsort(pkey)
        partner = order[np.searchsorted(pkey[order], j_all * ne + ii_all)]
        use = np.where(cell[ii_all] < cell[j_all], np.arange(ii_all.size), partner)
        m_all = m_all[use]
        return np.split(m_all, np.cumsum([b["ii"].size for b in blocks])[:-1])

    def solve_with_modes(self, tent: np.ndarray, A: np.ndarray, rhs: np.ndarray,
                         couple: list[Coupling], blocks: list[dict[str, Any]],
                         X: np.ndarray, cell: np.ndarray, cprev: np.ndarray
                         ) -> tuple[np.ndarray, list[np.ndarray]]:
        """Solve the tents for fixed modes, update the modes, repeat until they repeat.

        Returns:
            The solution and the modes it was solved with.
        """
        modes = self.modes(blocks, cprev, cell)  # first guess: the inflow (earlier) state
        sol = None
        used = modes
        for _ in range(MAX_MODE_ITERATIONS):
            self.mode_iterations += 1
            A2 = A.copy()
            couple2 = list(couple)
            for b, m in zip(blocks, modes, strict=True):
                plus = (m[:, 3] > 0)[:, None, None]
                Ss = np.where(plus, b["Ss+1"], b["Ss-1"])
                Sn = np.where(plus, b["Sn+1"], b["Sn-1"])
                a_B, a_SL, a_S = (m[:, q, None, None] for q in range(3))
                A2[b["ii"]] += a_B * b["Bs"] + a_SL * Ss + a_S * b["Fs"]
                couple2.append((b["ii"], b["j"], a_B * b["Bn"] + a_SL * Sn))
            sol = solve_tents(self.mesh.nd, tent, A2,
                              self.with_pressure(rhs, blocks, modes, rhs.shape[0]), couple2)
            used = modes  # the modes of this solution
            new = self.modes(blocks, sol, cell)
            if all(np.array_equal(a, c) for a, c in zip(new, modes, strict=True)):
                return sol, used
            modes = new
        self.mode_unconverged += 1
        assert sol is not None
        return sol, used

    def advance(self, blocks: list[dict[str, Any]], modes: list[np.ndarray], X: np.ndarray,
                sol: np.ndarray, cell: np.ndarray) -> None:
        """Advance gap, eta and D at the Gauss points of each tent's interface edges.

        ``modes``: those the solution ``sol`` of the tetrahedra X was solved with. Each point
        advances over its own time span on the tent's vertical facet: the gap by the time
        integral of (v*- - v*+) . n, then (explicitly staggered, as in the other methods) eta
        and D from the bonded traction at the span's end.
        """
        self._pressure_work(blocks, modes, X, sol, cell)
        mesh = self.mesh
        cs = sol.reshape(-1, mesh.nn, 5)
        th, wt = self.time_rule
        for b, m in zip(blocks, modes, strict=True):
            ii, j, n, f = b["ii"], b["j"], b["n"], b["f"]
            one = cell[ii] < cell[j]  # each edge once: from the side of the lower cell index
            ii, j, n, m, edge = ii[one], j[one], n[one], m[one], b["edge"][one]
            if ii.size == 0:
                continue
            Xi, Xj = X[ii], X[j]
            # the facet's edge: tet vertex 0 (the tent's vertex v) and w (2 for f = 1, else 1)
            wv = 2 if f == 1 else 1
            xa, xb = mesh.x[self.edge_verts[edge, 0]], mesh.x[self.edge_verts[edge, 1]]
            xv = Xi[:, 0, :2]
            v_is_a = np.linalg.norm(xv - xa, axis=1) < np.linalg.norm(xv - xb, axis=1)
            lam_v = np.where(v_is_a[:, None], 1 - self.edge_s[None, :], self.edge_s[None, :])
            xq = xa[:, None] + self.edge_s[None, :, None] * (xb - xa)[:, None]  # (ne, nq, 2)
            t0 = lam_v * Xi[:, None, 0, 2] + (1 - lam_v) * Xi[:, None, wv, 2]
            dt = lam_v * (Xi[:, None, 3, 2] - Xi[:, None, 0, 2])  # (ne, nq)
            # spacetime points (ne, nq, nr + 1, 3): Gauss times, then the span's end
            thx = np.append(th, 1.0)
            tt = t0[:, :, None] + thx[None, None, :] * dt[:, :, None]
            P = np.concatenate([np.broadcast_to(xq[:, :, None, :], (*tt.shape, 2)),
                                tt[..., None]], axis=-1)
            vals = []
            for Y, c in ((Xi, cs[ii]), (Xj, cs[j])):
                J = np.transpose(Y[:, 1:] - Y[:, :1], (0, 2, 1))
                ref = np.einsum("nij,nqrj->nqri", np.linalg.inv(J), P - Y[:, None, None, 0, :])
                tab = tabulate_reference("tetrahedron", mesh.p, ref.reshape(-1, 3)).reshape(
                    *ref.shape[:3], mesh.nn)
                vals.append(np.einsum("nqra,nac->nqrc", tab, c))
            S = None
            if b.get("P") is not None:  # the crack-face traction at the points and times
                S = self._crack_traction(b["itf"][one], P.reshape(ii.size, -1, 3), n)
                S = np.moveaxis(S.reshape(*P.shape[:3], 2), -1, 0)
            rate, sB_n, tau_B = self._gap_rate(vals[0], vals[1], n, m, cell[ii], cell[j],
                                               b["itf"][one], S)
            self.gap[edge] += np.sum(rate[:, :, :-1] * wt[None, None, :], axis=2) * dt
            self._advance_damage(edge, sB_n[:, :, -1], tau_B[:, :, -1], dt)

    def _advance_damage(self, edge: np.ndarray, s1: np.ndarray, tb: np.ndarray,
                        dt: np.ndarray) -> None:
        """Eta and D at edge points after spans dt, under bonded traction (s1, tau_B)."""
        par = self.edge_par
        itf = self.edge_itf[edge]
        laws = [(itf == i, self.laws[int(i)]) for i in np.unique(itf) if self.evolving[int(i)]]
        D, eta = advance_points(self.D[edge], self.eta[edge], s1, tb, self.gap[edge], dt,
                                gap_tol=self.gap_tol, t_contact=par["t_contact"][edge][:, None],
                                s_bar=self.s_bar[edge],
                                c0=par["c0"][edge][:, None], laws=laws)
        self.D[edge], self.eta[edge] = D, eta

    def _gap_rate(self, Up: np.ndarray, Um: np.ndarray, n: np.ndarray, m: np.ndarray,
                  cp: np.ndarray, cm: np.ndarray, itf: np.ndarray,
                  S: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(v*- - v*+) . n of the modes m, and the bonded s_B,1 and tau_B, at states Up, Um.

        ``S``: the crack-face traction (2, ...) at the points (None: zero).
        """
        nv = np.broadcast_to(n.T[:, :, None, None], (2, *Up.shape[:3]))

        def traction(U: np.ndarray) -> np.ndarray:
            return np.array([U[..., 2] * nv[0] + U[..., 4] * nv[1],
                             U[..., 4] * nv[0] + U[..., 3] * nv[1]])

        sp_ = traction(Up)
        P = Side(sp_, np.moveaxis(Up[..., :2], -1, 0),
                 *impedances(*self.mesh.material[cp].T[..., None, None]))
        M = Side(traction(Um), np.moveaxis(Um[..., :2], -1, 0),
                 *impedances(*self.mesh.material[cm].T[..., None, None]))
        B = bonded(P, M, nv)
        k = self.iface_par["k"][itf][:, None, None]
        SL = slip(P, M, k, nv)
        SE = separation(P, M, 0.0 * sp_ if S is None else S, nv)
        a_B, a_SL, a_S = (m[:, q, None, None] for q in range(3))
        jump: np.ndarray = a_B * (B.v_minus - B.v_plus)
        for a, F in ((a_SL, SL), (a_S, SE)):
            jump = jump + a * (F.v_minus - F.v_plus)
        sB_n = B.s[0] * nv[0] + B.s[1] * nv[1]
        tau_B = np.abs(-B.s[0] * nv[1] + B.s[1] * nv[0])
        return jump[0] * nv[0] + jump[1] * nv[1], sB_n, tau_B
