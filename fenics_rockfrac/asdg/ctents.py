"""Compiled tents: a chunk of independent tents tabulated, assembled and solved in one C call.

The C kernel (``_tents.c``, compiled per degree through cffi and cached like the bulk kernel)
reproduces :meth:`NumpyTents.solve <fenics_rockfrac.asdg.numpy_tents.NumpyTents.solve>`, the
NumPy reference, tent by tent:

* element matrices: on an affine spacetime tetrahedron with constant material every form of
  :mod:`fenics_rockfrac.forms.spacetime` has a constant coefficient, so a facet form is
  K0 (x) Mh_f (K0: the 5x5 matrix of the same UFL form on DG P0, compiled by FFCx and called
  from C; Mh_f: the mean of phi_a phi_b over reference facet f), and the volume form is
  |det J| sum_d (sum_k Jinv[d, k] A_k) (x) S_d (A_k from the volume form with P0 test and P1
  trial functions on the reference tetrahedron, S_d = int phi_a dphi_b/dX_d). FFCx's
  degree-p kernels compute the same products by quadrature at 5-20x the cost;
* neighbour couplings K0n (x) (Mh_f E), E the neighbour's basis at this tetrahedron's facet
  nodes, evaluated in C from a monomial representation of the basix basis;
* the tent's system solved by block elimination around its ring (interior vertex) or chain
  (boundary vertex): O(m ND^3) instead of O((m ND)^3) for the dense system. The couplings
  only involve the NF = 5 (p + 1)(p + 2)/2 dofs of the shared facet, so the eliminated
  right-hand sides are ND x (1 + NF) (chain) or ND x (1 + 2 NF) (ring: plus the fill column
  to the last block), and the Schur updates NF x NF. Each diagonal block is factored (blocked
  LU with partial pivoting, GEMM updates on a 4x16 register tile) together with its
  right-hand sides; ``tent_solver = "lapack"`` uses scipy's LAPACK/BLAS (dgetrf, dgetrs,
  dgemm through their PyCapsules) instead, ``"dense"`` the dense system (both slower at
  these sizes, see benchmarks/asdg.py --part kernel). The blocks are equilibrated (velocity
  dofs by 1/sqrt(rho), stress dofs by sqrt(lambda + 2 mu)): in SI units the tent matrices
  have condition numbers ~1e15, ~1e1 after scaling;
* the new traces on the top facets.

What stays in Python, per chunk and vectorised: the tetrahedra of the chunk, boundary data
terms (exterior state, prescribed loads: user functions; the solver's one boundary dispatch,
:meth:`BoundaryDispatch.data <fenics_rockfrac.asdg.dispatch.BoundaryDispatch.data>`, as on
the NumPy path), source loads (only for chunks that
reach source cells, :mod:`~fenics_rockfrac.asdg.sources`), the boundary energy, and the
interface mode iteration (the C call takes the modes; tents whose modes changed are solved
again).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import basix
import numpy as np

from fenics_rockfrac.asdg.kernels import reference_points, tabulate_reference
from fenics_rockfrac.asdg.pitch import Batch, TentPitcher
from fenics_rockfrac.asdg.systems import batch_tets
from fenics_rockfrac.compat import quadrature
from fenics_rockfrac.forms.boundary import BoundaryKind, boundary_kind
from fenics_rockfrac.kernels._cbulk import _FLAGS, _cpu_id, compile_cached

if TYPE_CHECKING:
    from fenics_rockfrac.asdg.contact import InterfaceStore
    from fenics_rockfrac.asdg.dispatch import BoundaryDispatch
    from fenics_rockfrac.asdg.energy import BoundaryEnergy
    from fenics_rockfrac.asdg.probes import TentProbes
    from fenics_rockfrac.asdg.sources import Sources
    from fenics_rockfrac.asdg.tentmesh import TentMesh

__all__ = ["FORMS", "SOLVERS", "CompiledTents", "TentReference", "coefficient_forms",
           "coefficient_matrices", "lapack_pointers", "load_module"]

_SRC = Path(__file__).with_name("_tents.c")
# the C form table (enum in _tents.c), in order
FORMS = ("volume", "front", "vertical:bonded", "vertical:free", "vertical:absorbing",
         "vertical:symmetry", "vertical:clamped", "vertical:neighbour", "interface:slip",
         "interface:slip-neighbour")
# tent solvers: structured with hand-written kernels, structured with LAPACK/BLAS, dense
SOLVERS = {"structured": 0, "lapack": 1, "dense": 2}
# the declarations, written once in _tents.h: the C source includes it, cffi's cdef reads it
_CDEF = _SRC.with_name("_tents.h").read_text()
_modules: dict[int, Any] = {}
# the bulk kernel's flags, with FMA contraction (off by default under -std=c99): the dense
# kernels are GEMM-bound, and their round-off need not match another machine's bit for bit
_TENT_FLAGS = [*_FLAGS, "-ffp-contract=fast"]


def has_c_code(kind: BoundaryKind) -> bool:
    """Whether the C kernel can run a boundary kind: its self form is one of :data:`FORMS`.

    The built-in kinds' self forms are (free, absorbing, symmetry, clamped); a registered kind
    with a self form of its own (or parameters) takes the NumPy path of the solver.
    """
    self_kind = boundary_kind(kind.self_kind)
    return f"vertical:{self_kind.name}" in FORMS and not self_kind.params


def load_module(degree: int) -> Any:
    """The tent kernel of a degree, compiled on first use into the cache."""
    if degree in _modules:
        return _modules[degree]
    nn = (degree + 1) * (degree + 2) * (degree + 3) // 6
    nb = (degree + 1) * (degree + 2) // 2
    src = f"#define NN {nn}\n#define NB {nb}\n#define NM {nn}\n" + _SRC.read_text()
    # -march=native: the binary is tied to this processor, so its identity is in the cache key
    tag = hashlib.sha256((src + _CDEF + sys.version + _cpu_id() + " ".join(_TENT_FLAGS))
                         .encode()).hexdigest()[:16]
    mod = compile_cached(f"_rockfrac_tents_p{degree}_{tag}", _CDEF, src, _TENT_FLAGS,
                         [str(_SRC.parent)])
    _modules[degree] = mod
    return mod


def coefficient_forms() -> dict[str, Any]:
    """The forms of :data:`FORMS` on DG P0 (facets) and P0 x P1 (volume): the 5x5 coefficients.

    Built from the term functions of :mod:`fenics_rockfrac.forms.spacetime`, so the compiled
    tents and the degree-p forms share one definition of the physics.
    """
    import basix.ufl
    import ufl

    from fenics_rockfrac.forms import spacetime as st

    sp = st.SpacetimeSpaces(0)
    U, W = ufl.TrialFunction(sp.V), ufl.TestFunction(sp.V)
    N = ufl.FacetNormal(sp.domain)
    mat, mat_m = sp.material("+"), sp.material("-")
    # integrands are constant on a facet (P0, constant normal): one point is exact
    ds = ufl.Measure("ds", sp.domain, metadata={"quadrature_degree": 0})
    dx = ufl.Measure("dx", sp.domain, metadata={"quadrature_degree": 0})
    V1 = ufl.FunctionSpace(sp.domain, basix.ufl.element("DG", "tetrahedron", 1,
                                                        shape=(st.NCOMP,)))
    out = {"volume": st.volume_term(ufl.TrialFunction(V1), W, mat) * dx,
           "front": st.front_term(U, W, mat, N) * ds}
    for kind in ("bonded", *st.BOUNDARY_KINDS):
        out[f"vertical:{kind}"] = st.vertical_self_term(U, W, mat, mat_m, N, kind) * ds
    out["vertical:neighbour"] = st.vertical_neighbour_term(U, W, mat, mat_m, N) * ds
    own, other = st.slip_terms(U, U, W, mat, mat_m, N, sp.c[6], sp.c[7])
    out["interface:slip"], out["interface:slip-neighbour"] = own * ds, other * ds
    return out


@functools.cache
def _coefficient_kernels() -> tuple[tuple[int, ...], list[Any]]:
    from dolfinx.jit import ffcx_jit
    from mpi4py import MPI

    forms = coefficient_forms()
    fns, keep = [], []
    for name in FORMS:
        compiled, module, _ = ffcx_jit(MPI.COMM_SELF, forms[name],
                                       form_compiler_options={"scalar_type": np.float64})
        fns.append(int(module.ffi.cast("uintptr_t",
                                       compiled.form_integrals[0].tabulate_tensor_float64)))
        keep.append((compiled, module))
    return tuple(fns), keep


def coefficient_matrices(name: str, coords: np.ndarray, consts: np.ndarray,
                         facet: np.ndarray | None = None) -> np.ndarray:
    """The P0 kernel of form ``name`` (:func:`coefficient_forms`) on n tetrahedra.

    Args:
        name: One of :data:`FORMS`.
        coords: (n, 4, 3) vertex coordinates.
        consts: (n, 8) constants, as for :class:`~fenics_rockfrac.asdg.kernels.ElementKernels`.
        facet: (n,) local facet (facet forms).

    Returns:
        (n, 5, 5), or (n, 5, 20) for "volume" (P1 trial functions, node-major).
    """
    from fenics_rockfrac.asdg.kernels import _loop_module

    loop = _loop_module()
    ffi = loop.ffi
    fns, _ = _coefficient_kernels()
    n = coords.shape[0]
    cols = 20 if name == "volume" else 5
    out = np.empty((n, 5, cols))
    c = np.ascontiguousarray(coords, dtype=float)
    k = np.ascontiguousarray(consts, dtype=float)
    f = None if facet is None else np.ascontiguousarray(facet, dtype=np.int32)
    loop.lib.tabulate_many(fns[FORMS.index(name)], n, 5 * cols, ffi.from_buffer("double *", out),
                           ffi.from_buffer("double *", c), ffi.from_buffer("double *", k),
                           k.shape[1], ffi.NULL if f is None else ffi.from_buffer("int *", f))
    return out


@functools.cache
def lapack_pointers() -> dict[str, int]:
    """Addresses of dgetrf, dgetrs (scipy.linalg.cython_lapack) and dgemm (cython_blas)."""
    from scipy.linalg import cython_blas, cython_lapack

    get = ctypes.pythonapi.PyCapsule_GetPointer
    get.restype, get.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    name = ctypes.pythonapi.PyCapsule_GetName
    name.restype, name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    out = {}
    for mod, fn in ((cython_lapack, "dgetrf"), (cython_lapack, "dgetrs"), (cython_blas, "dgemm")):
        cap = mod.__pyx_capi__[fn]
        out[fn] = int(get(cap, name(cap)))
    return out


class TentReference:
    """Reference-only data of the compiled tents for degree p (arrays as the C kernel reads).

    Attributes:
        S: (3, nn, nn) int_ref phi_a dphi_b/dX_d.
        Mh: (4, nn, nn) mean of phi_a phi_b over reference facet f (opposite vertex f).
        fnodes: (4, nb) the nodes on facet f, ascending.
        Xt: (nn, 3) the nodes.
        coef, mexp: phi_b = sum_m coef[b, m] prod_i X_i^mexp[m, i].
    """

    def __init__(self, p: int) -> None:
        Xt = reference_points("tetrahedron", p)
        nn = Xt.shape[0]
        q, w = quadrature(basix.CellType.tetrahedron, 2 * p)
        el = basix.ufl.element("DG", "tetrahedron", p).basix_element
        tab = el.tabulate(1, q)[:, :, :, 0]  # (4, nq, nn): value, d/dX, d/dY, d/dZ
        self.S = np.einsum("q,qa,dqb->dab", w, tab[0], tab[1:])
        verts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        xi, wf = quadrature(basix.CellType.triangle, 2 * p)
        lam = np.column_stack([1 - Xt.sum(axis=1), Xt])  # barycentric coordinates of the nodes
        Mh, fnodes = [], []
        for f in range(4):
            V = verts[[i for i in range(4) if i != f]]
            Xf = V[0] + xi[:, :1] * (V[1] - V[0]) + xi[:, 1:] * (V[2] - V[0])
            ph = tabulate_reference("tetrahedron", p, Xf)
            Mh.append(np.einsum("q,qa,qb->ab", wf, ph, ph) / wf.sum())
            fnodes.append(np.flatnonzero(np.abs(lam[:, f]) < 1e-12))
        self.Mh = np.array(Mh)
        self.fnodes = np.array(fnodes, dtype=np.int32)
        if self.fnodes.shape[1] != (p + 1) * (p + 2) // 2:
            raise RuntimeError("compiled tents: unexpected facet node count")
        self.Xt = Xt
        self.mexp = np.array([(i, j, k) for i in range(p + 1) for j in range(p + 1 - i)
                              for k in range(p + 1 - i - j)], dtype=np.int32)
        V = np.prod(Xt[:, None, :] ** self.mexp[None, :, :], axis=2)  # (nodes, monomials)
        self.coef = np.linalg.inv(V).T  # phi_b(X_a) = delta_ab
        if self.mexp.shape[0] != nn:
            raise RuntimeError("compiled tents: monomial count differs from the basis size")


class CompiledTents:
    """The compiled tent path: chunks of tents solved by the C kernel.

    Args:
        mesh: The solver's shared state.
        dispatch: The boundary dispatch (data terms, as on the NumPy path).
        pitcher: The tent pitcher (patches of the pitched vertices, the front's times).
        interfaces: The interface store (mode iteration, point fields).
        sources: The sources (loads of chunks over source cells).
        energy: The boundary energy.

    Attributes:
        tent_solver: "structured", "lapack" or "dense" (see :data:`SOLVERS`): the tent solve.
        probes: Where the solved tetrahedra's probe samples go (None: no probes).
    """

    def __init__(self, mesh: TentMesh, dispatch: BoundaryDispatch, pitcher: TentPitcher,
                 interfaces: InterfaceStore, sources: Sources, energy: BoundaryEnergy) -> None:
        self.mesh, self.dispatch, self.pitcher = mesh, dispatch, pitcher
        self.interfaces, self.sources, self.energy = interfaces, sources, energy
        self.tent_solver = "structured"
        self.probes: TentProbes | None = None  # the solver's probe samples (read only)
        self._ctx: dict[str, Any] | None = None

    def _compiled(self) -> dict[str, Any]:
        """The C context (built on first use) and the arrays it points into."""
        if self._ctx is not None:
            c = self._ctx
            c["ctx"].solver = SOLVERS[self.tent_solver]
            return c
        mesh = self.mesh
        mod = load_module(mesh.p)
        ffi = mod.ffi
        ref = TentReference(mesh.p)
        fform = np.full((mesh.nc, 3), FORMS.index("vertical:bonded"), dtype=np.int32)
        bnd = mesh.across < 0
        # per boundary kind: its self form, and a code where Python has work per chunk (data
        # terms, boundary energy): the solver's one boundary dispatch
        bcode = np.zeros((mesh.nc, 3), dtype=np.int8)
        names = []
        for name in mesh.boundary_names:
            kind = boundary_kind(name)
            on = bnd & (mesh.kind == name)
            fform[on] = FORMS.index(f"vertical:{kind.self_kind}")
            if kind.data is not None or kind.energy != "none":
                names.append(name)
                bcode[on] = len(names)
        fform[mesh.iface >= 0] = -1
        kfric = np.zeros((mesh.nc, 3))
        k_itf = self.interfaces.iface_par["k"]
        if k_itf.size:
            on = mesh.iface >= 0
            kfric[on] = k_itf[mesh.iface[on]]
        keep = {
            "x": np.ascontiguousarray(mesh.x, dtype=float),
            "cells": np.ascontiguousarray(mesh.cells, dtype=np.int64),
            "across": np.ascontiguousarray(mesh.across, dtype=np.int64),
            "fform": fform, "material": np.ascontiguousarray(mesh.material, dtype=float),
            "kfric": kfric, "S": np.ascontiguousarray(ref.S), "Mh": np.ascontiguousarray(ref.Mh),
            "fnodes": np.ascontiguousarray(ref.fnodes), "P": np.ascontiguousarray(mesh.P),
            "Q": np.ascontiguousarray(mesh.Q), "Xt": np.ascontiguousarray(ref.Xt),
            "coef": np.ascontiguousarray(ref.coef), "mexp": np.ascontiguousarray(ref.mexp)}
        ctx = ffi.new("tent_ctx *")
        for key, arr in keep.items():
            ctype = {np.dtype(np.int64): "int64_t *", np.dtype(np.int32): "int32_t *"}.get(
                arr.dtype, "double *")
            setattr(ctx, key, ffi.from_buffer(ctype, arr))
        fns, _ = _coefficient_kernels()
        for i, fn in enumerate(fns):
            ctx.fn[i] = fn
        lp = lapack_pointers()
        ctx.dgetrf, ctx.dgetrs, ctx.dgemm = lp["dgetrf"], lp["dgetrs"], lp["dgemm"]
        ctx.solver = SOLVERS[self.tent_solver]
        c = {"mod": mod, "ctx": ctx, "keep": keep, "bcode": bcode, "bnames": tuple(names),
             "timers": np.zeros(3)}
        self._ctx = c
        return c

    @property
    def kernel_seconds(self) -> dict[str, float]:
        """Seconds spent in the C call: tabulation, assembly, solve (and trace update)."""
        t = self._compiled()["timers"]
        return {"tabulation": float(t[0]), "assembly": float(t[1]), "solve": float(t[2])}

    def tet_arrays(self, batch: Batch) -> dict[str, np.ndarray]:
        """The tetrahedra of a batch (:func:`~fenics_rockfrac.asdg.systems.batch_tets`)."""
        return batch_tets(self.mesh.x, self.mesh.cells, self.pitcher, batch)

    def run_chunk(self, T: dict[str, np.ndarray], trace: np.ndarray, extra: np.ndarray | None,
                  modes: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """One C call over the tents of T: (solutions (ne, nd), new traces (ne, nb, 5)).

        ``trace``: the traces on the front, (nc, nb, 5).
        """
        c = self._compiled()
        mod, ctx = c["mod"], c["ctx"]
        ffi = mod.ffi
        ne = T["cell"].size
        sol = np.empty((ne, self.mesh.nd))
        tr = np.empty((ne, self.mesh.nb, 5))
        cell = np.ascontiguousarray(T["cell"], dtype=np.int64)
        kloc = np.ascontiguousarray(T["k"], dtype=np.int32)
        coords = np.ascontiguousarray(T["coords"], dtype=float)
        trace = np.ascontiguousarray(trace, dtype=float)

        def buf(a: np.ndarray | None, ctype: str = "double *") -> Any:
            return ffi.NULL if a is None else ffi.from_buffer(ctype, a)

        status = mod.lib.tent_chunk(
            ctx, T["ptr"].size - 1, buf(T["ptr"], "int64_t *"), buf(cell, "int64_t *"),
            buf(kloc, "int32_t *"), buf(coords), buf(trace),
            buf(None if extra is None else np.ascontiguousarray(extra)),
            buf(None if modes is None else np.ascontiguousarray(modes)), buf(sol), buf(tr),
            buf(c["timers"]))
        if status == -1:
            raise RuntimeError("aSDG: a vertical facet's neighbour is not in its tent")
        if status == -2:
            raise FloatingPointError("aSDG: singular tent system")
        if status:
            raise MemoryError("aSDG: compiled tents could not allocate their workspace")
        return sol, tr

    def boundary_loads(self, T: dict[str, np.ndarray]
                        ) -> tuple[np.ndarray | None, dict[str, Any], list[dict[str, Any]]]:
        """Boundary data loads (extra rhs), boundary facets per kind, interface facets."""
        extra = None
        mesh = self.mesh
        cell, k, X = T["cell"], T["k"], T["coords"]
        ne = cell.size
        comp = self._compiled()
        bcode = comp["bcode"]
        # boundary tetrahedra per kind over both vertical facets: one energy evaluation per
        # kind and chunk (the numpy calls' overhead, not their size, is what costs)
        groups: dict[str, list[tuple[int, np.ndarray, np.ndarray]]] = {}
        itf: list[dict[str, Any]] = []
        for f, lf in ((1, (k + 1) % 3), (2, (k + 2) % 3)):
            code = bcode[cell, lf]
            special = np.flatnonzero(code)
            if special.size:
                const = np.zeros((special.size, 8))
                const[:, :3] = const[:, 3:6] = mesh.material[cell[special]]
                for code_1, name in enumerate(comp["bnames"]):
                    sub = np.flatnonzero(code[special] == code_1 + 1)
                    if sub.size == 0:
                        continue
                    sel = special[sub]
                    parts = mesh.part[cell[sel], lf[sel]]
                    load = self.dispatch.data(X[sel], const[sub], f, boundary_kind(name), parts)
                    if load is not None:
                        if extra is None:
                            extra = np.zeros((ne, mesh.nd))
                        extra[sel] -= load
                    groups.setdefault(name, []).append((f, sel, parts))
            on_itf = mesh.iface[cell, lf]
            isel = np.flatnonzero(on_itf >= 0)
            if isel.size:
                itf.append(self.interface_facets(isel, f, on_itf, T, lf))
        return extra, groups, itf

    def solve(self, batch: Batch, trace: np.ndarray) -> int:
        """:meth:`NumpyTents.solve` through the compiled kernel (same results to round-off).

        Updates ``trace`` (nc, nb, 5) in place; returns the number of tetrahedra solved.
        """
        T = self.tet_arrays(batch)
        cell, k, X = T["cell"], T["k"], T["coords"]
        ne = cell.size
        extra, groups, itf = self.boundary_loads(T)
        src = self.sources.load(X, cell, k)  # None unless the chunk reaches source cells
        if src is not None:
            if extra is None:
                extra = np.zeros((ne, self.mesh.nd))
            extra[src[0]] += src[1]
        if not itf:
            sol, tr = self.run_chunk(T, trace, extra, None)
        else:
            sol, tr, modes = self.solve_modes(T, trace, extra, itf)
            self.interfaces.advance(itf, modes, X, sol, cell)
        trace[cell] = tr
        if self.probes is not None:
            self.probes.sample(cell, k, X, sol)
        self.sources.book_work(src, sol)
        for name, g in groups.items():
            if boundary_kind(name).energy == "none":
                continue
            fs = np.concatenate([np.full(sel.size, f) for f, sel, _ in g])
            sel = np.concatenate([sel for _, sel, _ in g])
            parts = np.concatenate([pa for _, _, pa in g])
            self.energy.book(X[sel], sol[sel], cell[sel], fs, name, parts)
        return int(ne)

    def interface_facets(self, isel: np.ndarray, f: int, on_itf: np.ndarray,
                          T: dict[str, np.ndarray], lf: np.ndarray) -> dict[str, Any]:
        """Interface facets isel (side f) of a chunk: neighbours and mode-evaluation geometry."""
        cell, tent = T["cell"], T["tent"]
        mesh, store = self.mesh, self.interfaces
        nb_cell = mesh.across[cell[isel], lf[isel]]
        key = tent * mesh.nc + cell
        srt = np.argsort(key)
        nbkey = tent[isel] * mesh.nc + nb_cell
        j = srt[np.searchsorted(key[srt], nbkey)]
        if not np.array_equal(key[j], nbkey):
            raise RuntimeError("aSDG: a vertical facet's neighbour is not in its tent")
        out: dict[str, Any] = {"ii": isel, "itf": on_itf[isel], "f": f, "j": j,
                               "edge": store.iface_edge[cell[isel], lf[isel]]}
        out["P"] = store.pressure_load(T["coords"][isel], cell[isel], f, on_itf[isel])
        store.geometry(out, T["coords"])
        return out

    def solve_modes(self, T: dict[str, np.ndarray], trace: np.ndarray, extra: np.ndarray | None,
                    blocks: list[dict[str, Any]]
                    ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """The mode iteration of :meth:`InterfaceStore.solve_with_modes`, tents in C.

        Returns the solutions, the new traces and the modes they were solved with.

        Each iteration solves again only the tents whose modes changed: the others would
        repeat their solution exactly.
        """
        from fenics_rockfrac.asdg.contact import MAX_MODE_ITERATIONS

        cell, k, tent = T["cell"], T["k"], T["tent"]
        mesh, store = self.mesh, self.interfaces
        ne = cell.size
        need = np.unique(np.concatenate([np.concatenate([b["ii"], b["j"]]) for b in blocks]))
        cprev = np.zeros((ne, mesh.nn, 5))
        cprev[need] = mesh.P[k[need]] @ trace[cell[need]]
        modes = store.modes(blocks, cprev, cell)  # first guess: the inflow (earlier) state
        M = np.zeros((ne, 2, 4))
        sol = np.empty((ne, mesh.nd))
        tr = np.empty((ne, mesh.nb, 5))
        todo = np.arange(T["ptr"].size - 1)  # tents to (re)solve
        used = modes
        for _ in range(MAX_MODE_ITERATIONS):
            store.mode_iterations += 1
            for b, m in zip(blocks, modes, strict=True):
                M[b["ii"], b["f"] - 1] = m
            ext = store.with_pressure(extra, blocks, modes, ne)
            if todo.size == T["ptr"].size - 1:
                sol, tr = self.run_chunk(T, trace, ext, M)
            else:
                S = _sub_tents(T, todo)
                rows = S["rows"]
                s2, t2 = self.run_chunk(S, trace, None if ext is None else ext[rows], M[rows])
                sol[rows], tr[rows] = s2, t2
            used = modes
            new = store.modes(blocks, sol, cell)
            changed = [np.any(a != c, axis=1) for a, c in zip(new, modes, strict=True)]
            if not any(ch.any() for ch in changed):
                return sol, tr, used
            todo = np.unique(np.concatenate([tent[b["ii"][ch]] for b, ch in
                                             zip(blocks, changed, strict=True)]))
            modes = new
        store.mode_unconverged += 1
        return sol, tr, used


def _sub_tents(T: dict[str, np.ndarray], tents: np.ndarray) -> dict[str, np.ndarray]:
    """The tetrahedra of some tents of T (ascending), as a chunk of their own."""
    ptr = T["ptr"]
    cnt = ptr[tents + 1] - ptr[tents]
    sub_ptr = np.zeros(tents.size + 1, dtype=np.int64)
    np.cumsum(cnt, out=sub_ptr[1:])
    rows = np.arange(sub_ptr[-1]) + np.repeat(ptr[tents] - sub_ptr[:-1], cnt)
    return {"cell": T["cell"][rows], "k": T["k"][rows], "coords": T["coords"][rows],
            "tent": T["tent"][rows], "ptr": sub_ptr, "rows": rows}
