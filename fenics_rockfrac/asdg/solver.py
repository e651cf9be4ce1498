"""The aSDG solver: tents pitched by :mod:`~fenics_rockfrac.asdg.pitch`, solved one patch at a time.

State: per spatial triangle K, the trace of the last solution on the current front over K.
The front is affine over K and the solution is P_p in spacetime, so that trace is a spatial
P_p polynomial: it is stored as its values at the DG P_p Lagrange nodes of K, the dof layout of
the problem's mixed (v, sigma) space, so that on a flat front (an output time) the traces are a
DOLFINx state vector directly (:meth:`ASDGSolver.state`).

One tent (vertex v, patch triangles K_1..K_m) is m spacetime tetrahedra (v_old, a, b, v_new).
Its unknowns are the tetrahedra's P_p states; the equations are the element forms of
:mod:`fenics_rockfrac.forms.spacetime`:

    (volume - front[bottom] + sum_vertical self) c_j + sum_vertical neighbour E_ij c_i
        = -front[bottom] P c_prev - data[boundary] g,

with c_prev the stored trace extended constantly in time (exact: a P_p function of x is P_p on
the tetrahedron), E_ij the extension of the neighbour's polynomial to this tetrahedron's nodes,
and g the boundary data (exterior state, prescribed traction or velocity) at the nodes of DG
P_{p+1}. Tetrahedra over source cells add their source load to the right-hand side
(:mod:`~fenics_rockfrac.asdg.sources`). The tent's top facets are outflow: after the solve, the
new traces are read off them.
All tents of a batch (independent by construction) are solved together, in chunks: with
``kernel="c"`` (the default) one C call per chunk tabulates, assembles and solves every tent
(:mod:`~fenics_rockfrac.asdg.ctents`: structured block LU around each tent's ring or chain);
with ``kernel="numpy"`` (the reference, :meth:`ASDGSolver.solve`) the element matrices are
tabulated together and the tents solved as a stack of dense systems. Interface facets
(:mod:`~fenics_rockfrac.asdg.contact`) iterate their modes per tent; boundary energy
(:mod:`~fenics_rockfrac.asdg.energy`) is integrated per tent.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fenics_rockfrac.asdg.contact import InterfaceTents
from fenics_rockfrac.asdg.ctents import CompiledTents, has_c_code
from fenics_rockfrac.asdg.energy import BoundaryPower, load_values
from fenics_rockfrac.asdg.geometry import Exterior, facet_normal, plane_wave_exterior
from fenics_rockfrac.asdg.kernels import ElementKernels, reference_points, tabulate_reference
from fenics_rockfrac.asdg.pitch import Batch, TentPitcher
from fenics_rockfrac.asdg.sources import SourceTents
from fenics_rockfrac.diagnostics import collapse_dg
from fenics_rockfrac.forms.boundary import MAX_PARAMS, boundary_kind
from fenics_rockfrac.interface_set import GAP_TOL, law_of

__all__ = ["ASDGSolver"]

CHUNK = 256  # tents per stacked assembly and solve


class ASDGSolver(InterfaceTents, BoundaryPower, SourceTents, CompiledTents):
    """Tent-by-tent spacetime DG on a (serial) DG space.

    Args:
        space: The DG space (its domain: mesh, material, boundary parts, interfaces; its layout
            is the one of the flat-front state).
        safety: Fraction of the causal front slope used by the pitcher.
        exterior: Exterior state for 'exact' boundaries (default: the scene's plane wave).
        kernel: "c" (tents compiled, :mod:`~fenics_rockfrac.asdg.ctents`) or "numpy" (the
            reference :meth:`solve`); default: the scene's numerics.kernel ("c" -> "c",
            otherwise "numpy"). A boundary kind the C kernel has no code for (a registered
            kind with its own self form or parameters, :func:`~fenics_rockfrac.asdg.ctents.
            has_c_code`) runs the whole solver on the NumPy path.

    Boundary facets have one dispatch, shared by both paths, read off each part's
    :class:`~fenics_rockfrac.forms.boundary.BoundaryKind`: the self form of the kind's trace
    part (with the kind's parameters in the constant's neighbour entries,
    :meth:`_self_constants`), the data part of the flux (:meth:`_boundary_data`: the plane
    wave, a static exterior state or a load) and the energy booking
    (:meth:`~fenics_rockfrac.asdg.energy.BoundaryPower._book_power`).
        t0: The flat front's time at the start (a solver built on a modified mesh continues
            from the time of the flat front where the mesh changed).
    """

    def __init__(self, space: Any, safety: float = 0.9, exterior: Exterior | None = None,
                 kernel: str | None = None, t0: float = 0.0) -> None:
        domain = space.domain
        if domain.comm.size > 1:
            raise ValueError("numerics.method = 'asdg' runs in serial only (use one MPI rank)")
        sc = domain.scene
        kinds = [boundary_kind(part.kind) for part in domain.parts]
        for part, kd in zip(domain.parts, kinds, strict=True):
            if part.count > 0 and not kd.runs_under("asdg"):
                raise ValueError(f"numerics.method = 'asdg': boundary kind {part.kind!r} is not "
                                 "supported")
        if kernel is None:
            kernel = "c" if domain.scene.numerics.kernel == "c" else "numpy"
        if kernel not in ("c", "numpy"):
            raise ValueError(f"aSDG kernel {kernel!r}: use 'c' or 'numpy'")
        if kernel == "c" and not all(has_c_code(kd) for prt, kd in zip(domain.parts, kinds,
                                                                       strict=True)
                                     if prt.count):
            kernel = "numpy"  # a kind without C code: the NumPy path runs it
        self.kernel = kernel
        self.space, self.domain = space, domain
        self.p = p = space.degree
        self.x = np.asarray(domain.msh.geometry.x[:, :2], dtype=float)
        self.cells = np.asarray(domain.msh.geometry.dofmaps[0], dtype=np.int64)
        self.nc = self.cells.shape[0]
        self.pitcher = TentPitcher(self.x, self.cells, domain.c_max, safety, t0=t0)
        self.kern = ElementKernels(p)
        self.nn, self.nd = self.kern.nn, self.kern.nd
        rho, lam, mu = domain.cell_material
        self.material = np.column_stack([rho, lam, mu])[: self.nc]
        self.exterior: Exterior | None = exterior
        self.laws = [law_of(s) for s in sc.interface]
        self.evolving = [s.D < 1.0 for s in sc.interface]
        geo = domain.interfaces
        self.gap_tol = GAP_TOL * geo.shortest if geo is not None else 0.0
        # the static exterior state (the in-situ state v = 0, sigma_far outside an absorbing
        # part; zero: at rest) of each boundary part, whether it has one, and its parameters
        ext = [(kd.exterior(prt.spec) if kd.exterior is not None else None)
               for prt, kd in zip(domain.parts, kinds, strict=True)]
        self.far = np.array([e if e is not None else [0.0] * 5 for e in ext]).reshape(-1, 5)
        self.has_far = np.any(self.far != 0.0, axis=1)
        self.params = np.zeros((len(kinds), MAX_PARAMS))
        for i, (prt, kd) in enumerate(zip(domain.parts, kinds, strict=True)):
            vals = kd.param_values(prt.spec)
            self.params[i, : len(vals)] = vals
        self._reference(p)
        self._topology()
        self._interfaces()
        self._layout()
        self._sources()
        self.trace = self.from_state(space.initial_state())
        self.elements = 0
        self.work = 0.0  # energy put in by loads, and by exact/absorbing boundaries (radiated)
        self.radiated = 0.0
        self.dissipated: dict[str, float] = {}  # taken out by dissipative boundary parts
        self.crack_work = 0.0  # the crack-face pressures' share of work
        self._cache: dict[Any, Any] = {}

    # --- set-up ---------------------------------------------------------------------------
    def _reference(self, p: int) -> None:
        Xt = reference_points("tetrahedron", p)
        xi = reference_points("triangle", p)
        self.X_tet = Xt
        self.X_data = reference_points("tetrahedron", p + 1)
        P, Q = [], []
        for k in range(3):
            lam = np.zeros((Xt.shape[0], 3))
            lam[:, k] = 1 - Xt[:, 0] - Xt[:, 1]
            lam[:, (k + 1) % 3], lam[:, (k + 2) % 3] = Xt[:, 0], Xt[:, 1]
            P.append(tabulate_reference("triangle", p, lam[:, 1:]))  # (nn, nb)
            lt = np.column_stack([1 - xi[:, 0] - xi[:, 1], xi[:, 0], xi[:, 1]])
            Xtop = np.column_stack([lt[:, (k + 1) % 3], lt[:, (k + 2) % 3], lt[:, k]])
            Q.append(tabulate_reference("tetrahedron", p, Xtop))  # (nb, nn)
        self.P, self.Q = np.array(P), np.array(Q)
        self.nb = xi.shape[0]

    def _topology(self) -> None:
        """Per (cell, local edge opposite vertex f): the cell across it, or a boundary kind."""
        from fenics_rockfrac.domain import FREE_TAG

        c = self.cells
        nc = self.nc
        e = np.stack([np.sort(c[:, [(f + 1) % 3, (f + 2) % 3]], axis=1) for f in range(3)],
                     axis=1).reshape(-1, 2)
        _, inv, counts = np.unique(e, axis=0, return_inverse=True, return_counts=True)
        inv = inv.ravel()
        across = np.full(3 * nc, -1, dtype=np.int64)
        order = np.argsort(inv, kind="stable")
        pair = order.reshape(-1)
        first = np.ones(inv.size, dtype=bool)
        first[1:] = inv[pair[1:]] != inv[pair[:-1]]
        for i in np.flatnonzero(~first):  # consecutive rows of one edge: the two sides
            a, b = pair[i - 1], pair[i]
            across[a], across[b] = b // 3, a // 3
        if np.any(counts > 2):
            raise ValueError("aSDG: an edge is shared by more than two triangles")
        self.across = across.reshape(nc, 3)
        # boundary kinds from the problem's facet tags, matched by the facet's local index
        kinds = {FREE_TAG: "free"}
        kinds.update({part.tag: part.kind for part in self.domain.parts})
        msh = self.domain.msh
        msh.topology.create_connectivity(1, 2)
        msh.topology.create_connectivity(2, 1)
        f2c, c2f = msh.topology.connectivity(1, 2), msh.topology.connectivity(2, 1)
        self.kind = np.full((nc, 3), "", dtype=object)
        self.part = np.full((nc, 3), -1, dtype=np.int64)  # boundary part index (-1: free)
        tags = self.domain.facet_tags
        for facet, tag in zip(tags.indices, tags.values, strict=True):
            cs = f2c.links(facet)
            if cs.size != 1:
                continue
            cell = int(cs[0])
            lf = int(np.flatnonzero(c2f.links(cell) == facet)[0])
            self.kind[cell, lf] = kinds[int(tag)]
            if int(tag) != FREE_TAG:
                self.part[cell, lf] = int(tag) - 1
        bnd = self.across < 0
        if np.any(self.kind[bnd] == ""):
            raise RuntimeError("aSDG: a boundary edge has no boundary kind")
        self.boundary_names = tuple(sorted(set(self.kind[bnd].tolist())))

    def _interfaces(self) -> None:
        """Per (cell, local edge): the interface it lies on (-1: none) and its parameters."""
        self.iface = np.full((self.nc, 3), -1, dtype=np.int64)
        specs = self.domain.scene.interface
        self.iface_par = {key: np.array([getattr(sp, key) for sp in specs], dtype=float)
                          for key in ("D", "eta", "k")}
        self.mode_iterations = 0
        self.mode_unconverged = 0
        self.has_pressure = False
        if not specs:
            return
        msh = self.domain.msh
        f2c, c2f = msh.topology.connectivity(1, 2), msh.topology.connectivity(2, 1)
        assert self.domain.interfaces is not None
        for i, facets in enumerate(self.domain.interfaces.facets):
            for facet in facets:
                for cell in f2c.links(int(facet)):
                    lf = int(np.flatnonzero(c2f.links(cell) == facet)[0])
                    self.iface[cell, lf] = i
        self._interface_edges()

    def _layout(self) -> None:
        """Index (cell, node, component) -> entry of the mixed state vector."""
        W = self.space.W
        V, vmap = collapse_dg(W, 0)
        S, smap = collapse_dg(W, 1)
        vl, sl = V.dofmap.list[: self.nc], S.dofmap.list[: self.nc]
        vmap, smap = np.asarray(vmap).reshape(-1), np.asarray(smap).reshape(-1)
        idx = np.empty((self.nc, self.nb, 5), dtype=np.int64)
        idx[:, :, 0], idx[:, :, 1] = vmap[2 * vl], vmap[2 * vl + 1]
        # symmetric tensor block: xx, xy, yy (see kernels/reference.py)
        idx[:, :, 2], idx[:, :, 4], idx[:, :, 3] = smap[3 * sl], smap[3 * sl + 1], smap[3 * sl + 2]
        self.index = idx

    def from_state(self, y: np.ndarray) -> np.ndarray:
        """Per-cell nodal values (nc, nb, 5) of a mixed state vector."""
        return np.asarray(y)[self.index].copy()

    def state(self) -> np.ndarray:
        """The traces as a mixed state vector (meaningful when the front is flat)."""
        W = self.space.W
        y = np.zeros(W.dofmap.index_map.size_local * W.dofmap.index_map_bs)
        y[self.index] = self.trace
        return y

    @property
    def time(self) -> float:
        """The front's time where it is flat (else its lowest time)."""
        return float(self.pitcher.t.min())

    # --- tents ----------------------------------------------------------------------------
    def advance(self, target: float, mode: str = "batched",
                rng: np.random.Generator | None = None) -> int:
        """Pitch and solve tents until the whole front is at ``target``; returns the tents.

        ``mode``: "batched" (all tents of a batch in stacked solves) or "sequential" (one tent
        at a time, in batch order or shuffled by ``rng``): the results agree, as tents of a
        batch are independent.
        """
        if mode not in ("batched", "sequential"):
            raise ValueError(f"mode = {mode!r}: use 'batched' or 'sequential'")
        if target < self.pitcher.t.max():
            raise ValueError(f"target {target:g} is behind the front ({self.pitcher.t.max():g})")
        n = 0
        while (b := self.pitcher.pitch(target)) is not None:
            order = np.arange(b.vertices.size)
            if rng is not None:
                order = rng.permutation(order)
            if mode == "batched":  # in chunks: memory and cache stay bounded on large meshes
                for ch in np.array_split(order, -(-order.size // CHUNK)):
                    self.solve(Batch(b.vertices[ch], b.t_old[ch], b.t_new[ch]))
            else:
                for i in order:
                    self.solve(Batch(b.vertices[i: i + 1], b.t_old[i: i + 1], b.t_new[i: i + 1]))
            self.pitcher.commit(b)
            n += b.vertices.size
        return n

    def _tets(self, batch: Batch) -> dict[str, np.ndarray]:
        """Tetrahedra of a batch of tents: cell, local vertex, tent, coordinates."""
        pt = self.pitcher
        cl, kl, tent = [], [], []
        for i, v in enumerate(batch.vertices):
            cs, ks = pt.patch(int(v))
            cl.append(cs)
            kl.append(ks)
            tent.append(np.full(cs.size, i))
        cell, k, tent_ = np.concatenate(cl), np.concatenate(kl), np.concatenate(tent)
        c = self.cells[cell]
        r = np.arange(cell.size)
        v, a, b = c[r, k], c[r, (k + 1) % 3], c[r, (k + 2) % 3]
        t = pt.t
        coords = np.zeros((cell.size, 4, 3))
        for j, (node, tt) in enumerate(((v, t[v]), (a, t[a]), (b, t[b]),
                                        (v, batch.t_new[tent_]))):
            coords[:, j, :2] = self.x[node]
            coords[:, j, 2] = tt
        return {"cell": cell, "k": k, "tent": tent_, "coords": coords}

    def solve(self, batch: Batch) -> None:
        """Assemble and solve every tent of an independent batch; update the traces."""
        if self.kernel == "c":
            self._solve_compiled(batch)
            return
        T = self._tets(batch)
        cell, k, tent, X = T["cell"], T["k"], T["tent"], T["coords"]
        ne, nd = cell.size, self.nd
        kern = self.kern
        mat = self.material[cell]
        const = np.column_stack([mat, mat, np.zeros((ne, 2))])
        A = kern.tabulate("volume", X, const)
        B = kern.tabulate("front", X, const, np.full(ne, 3))
        cprev = (self.P[k] @ self.trace[cell]).reshape(ne, nd)
        rhs = -(B @ cprev[:, :, None])[:, :, 0]
        A -= B
        src = self._source_load(X, cell, k)
        if src is not None:
            rhs[src[0]] += src[1]
        # vertical facets: 1 = over edge (v, b) (opposite a), 2 = over edge (v, a)
        key = tent * self.nc + cell
        srt = np.argsort(key)
        couple: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        itf: list[dict[str, np.ndarray]] = []
        bnd: list[tuple[int, str, np.ndarray, np.ndarray]] = []
        for f, lf in ((1, (k + 1) % 3), (2, (k + 2) % 3)):
            nb_cell = self.across[cell, lf]
            kind = self.kind[cell, lf]
            on_itf = self.iface[cell, lf]
            inner = nb_cell >= 0
            ii = np.flatnonzero(inner & (on_itf < 0))
            cm = const.copy()
            inn = np.flatnonzero(inner)
            cm[inn, 3:6] = self.material[nb_cell[inn]]
            fa = np.full(ne, f)
            if ii.size:
                A[ii] += kern.tabulate("vertical:bonded", X[ii], cm[ii], fa[ii])
            for name in self.boundary_names:
                sel = np.flatnonzero(~inner & (kind == name))
                if sel.size == 0:
                    continue
                parts = self.part[cell[sel], lf[sel]]
                kd = boundary_kind(name)
                A[sel] += kern.tabulate(f"vertical:{kd.self_kind}", X[sel],
                                        self._self_constants(cm[sel], kd, parts), fa[sel])
                load = self._boundary_data(X[sel], cm[sel], f, kd, parts)
                if load is not None:
                    rhs[sel] -= load
                if kd.energy != "none":
                    bnd.append((f, name, sel, parts))
            if ii.size:
                j, NE = self._neighbour_block("vertical:neighbour", ii, nb_cell, tent, key, srt,
                                              X, cm, fa)
                couple.append((ii, j, NE))
            isel = np.flatnonzero(inner & (on_itf >= 0))
            if isel.size:
                itf.append(self._interface_blocks(isel, f, on_itf, nb_cell, tent, key, srt, X,
                                                  cm, fa, cell, lf))
        if not itf:
            sol = self._solve_tents(tent, A, rhs, couple)
        else:
            sol = self._solve_with_modes(tent, A, rhs, couple, itf, X, cell, cprev)
            self._advance_interfaces(itf, sol, cell)
        c = sol.reshape(ne, self.nn, 5)
        self.trace[cell] = self.Q[k] @ c
        self.elements += ne
        self._source_work(src, sol)
        for f, name, sel, parts in bnd:
            self._book_power(X[sel], sol[sel], cell[sel], f, name, parts)

    def _neighbour_block(self, form: str, ii: np.ndarray, nb_cell: np.ndarray,
                         tent: np.ndarray, key: np.ndarray, srt: np.ndarray, X: np.ndarray,
                         cm: np.ndarray, fa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tetrahedra across facets ii in the same tent and the coupling blocks N E."""
        nd, nn = self.nd, self.nn
        N = self.kern.tabulate(form, X[ii], cm[ii], fa[ii])
        nbkey = tent[ii] * self.nc + nb_cell[ii]
        j = srt[np.searchsorted(key[srt], nbkey)]
        if not np.array_equal(key[j], nbkey):
            raise RuntimeError("aSDG: a vertical facet's neighbour is not in its tent")
        E = self._extension(X[ii], X[j])
        # NE[x, b, c] = sum_a N[x, a, c] E[a, b], as one batched matmul
        Nt = N.reshape(-1, nd, nn, 5).transpose(0, 1, 3, 2)  # (e, x, c, a)
        NE = (Nt @ E[:, None]).transpose(0, 1, 3, 2).reshape(-1, nd, nd)
        return j, NE

    def _extension(self, Xi: np.ndarray, Xj: np.ndarray) -> np.ndarray:
        """Values of tetrahedron j's basis at tetrahedron i's nodes: (n, nn_i, nn_j)."""
        Ji = np.transpose(Xi[:, 1:] - Xi[:, :1], (0, 2, 1))  # (n, 3, 3) columns edges
        Jj = np.transpose(Xj[:, 1:] - Xj[:, :1], (0, 2, 1))
        phys = Xi[:, :1, :] + np.einsum("nij,aj->nai", Ji, self.X_tet)
        ref = np.linalg.solve(Jj[:, None], (phys - Xj[:, :1, :])[..., None])[..., 0]
        tab = tabulate_reference("tetrahedron", self.p, ref.reshape(-1, 3))
        return tab.reshape(Xi.shape[0], self.nn, self.nn)

    def _data_term(self, X: np.ndarray, const: np.ndarray, facet: np.ndarray,
                   g: np.ndarray | None = None) -> np.ndarray:
        """Data[exact] g: the exterior state's part of the flux at 'exact' boundary facets.

        ``g`` (n, 5): a constant exterior state per facet instead of the scene's plane wave.
        """
        D = self.kern.tabulate("vertical:data", X, const, facet)
        nq = self.X_data.shape[0]
        if g is not None:
            data = np.broadcast_to(g[:, None, :], (X.shape[0], nq, 5)).reshape(X.shape[0], -1)
            return (D @ data[:, :, None])[:, :, 0]
        if self.exterior is None:
            self.exterior = plane_wave_exterior(self.domain)
        J = np.transpose(X[:, 1:] - X[:, :1], (0, 2, 1))
        phys = X[:, :1, :] + np.einsum("nij,aj->nai", J, self.X_data)  # (n, nq, 3)
        pts = phys.reshape(-1, 3)
        ext = self.exterior(pts[:, :2].T, pts[:, 2])  # (5, n nq)
        ext = ext.T.reshape(X.shape[0], -1)
        return (D @ ext[:, :, None])[:, :, 0]

    def _self_constants(self, const: np.ndarray, kind: Any, parts: np.ndarray) -> np.ndarray:
        """The constants of a kind's self form: its parameters in the neighbour entries."""
        n = len(boundary_kind(kind.self_kind).params)
        if n == 0:
            return const
        out = const.copy()
        out[:, 3: 3 + n] = self.params[parts, :n]
        return out

    def _boundary_data(self, X: np.ndarray, const: np.ndarray, f: int, kind: Any,
                       parts: np.ndarray) -> np.ndarray | None:
        """The data part of a boundary kind's flux on facets f of X (None: no data).

        The scene's plane wave, a static exterior state (the far stress outside an absorbing
        part; None where no part has one) or a load (a traction or velocity from the parts'
        time functions, the kind's ``load``); both the NumPy and the compiled paths call it.
        """
        if kind.data is None:
            return None
        fa = np.full(X.shape[0], f)
        if kind.plane_wave:
            return self._data_term(X, const, fa)
        if kind.exterior is not None:
            if not self.has_far[parts].any():
                return None
            return self._data_term(X, const, fa, self.far[parts])
        return self._data_load(X, const, f, kind.data_form,
                               lambda pts, n: load_values(self.domain, pts, n, parts, kind))

    def _data_load(self, X: np.ndarray, const: np.ndarray, f: int, form: str,
                   values: Any) -> np.ndarray:
        """A data form (``vertical:*-data``) on facets f of X applied to given data.

        ``values(points (n, nq, 3), normals (n, 2)) -> (n, nq, 2)`` at the data nodes.
        """
        n = facet_normal(X, f)
        J = np.transpose(X[:, 1:] - X[:, :1], (0, 2, 1))
        phys = X[:, :1, :] + np.einsum("nij,aj->nai", J, self.X_data)  # (n, nq, 3)
        data = np.zeros((X.shape[0], self.X_data.shape[0], 5))
        data[:, :, :2] = values(phys, n)
        D = self.kern.tabulate(form, X, const, np.full(X.shape[0], f))
        return (D @ data.reshape(X.shape[0], -1)[:, :, None])[:, :, 0]

    def _solve_tents(self, tent: np.ndarray, A: np.ndarray, rhs: np.ndarray,
                     couple: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> np.ndarray:
        """Solve every tent's dense system (diagonal blocks A, couplings, rhs) as a stack."""
        nd = self.nd
        ne = tent.size
        start = np.searchsorted(tent, np.arange(tent.max() + 2))
        size = np.diff(start)
        pos = np.arange(ne) - start[tent]  # position of a tetrahedron in its tent
        sol = np.empty((ne, nd))
        for m in np.unique(size):
            tents = np.flatnonzero(size == m)
            rows = start[tents][:, None] + np.arange(m)[None, :]  # (nt, m)
            nt = tents.size
            where = np.full(ne, -1, dtype=np.int64)
            where[rows.ravel()] = np.repeat(np.arange(nt), m)
            S = np.zeros((nt, m, nd, m, nd))
            for j in range(m):
                S[:, j, :, j, :] = A[rows[:, j]]
            for ii, jj, NE in couple:
                sel = np.flatnonzero(where[ii] >= 0)
                S[where[ii[sel]], pos[ii[sel]], :, pos[jj[sel]], :] += NE[sel]
            b = rhs[rows].reshape(nt, m * nd)
            x = np.linalg.solve(S.reshape(nt, m * nd, m * nd), b[..., None])[..., 0]
            sol[rows.ravel()] = x.reshape(nt * m, nd)
        return sol

