"""The standard FEniCS elastodynamics baseline: CG P1/P2 displacement, Newmark time stepping.

Newmark average acceleration (beta = 1/4, gamma = 1/2: unconditionally stable, conserves the
discrete energy 1/2 v.Mv + 1/2 u.Ku without load) or generalised-alpha (Chung-Hulbert, spectral
radius rho_inf), on the same scenes, loads, probes and energy diagnostics as the DG solver.
The displacement form is used, (M/(beta dt^2) + gamma/(beta dt) C + K) u_{n+1} = ..., with its
LU factorisation (MUMPS) computed once and reused every step, as the FEniCSx tutorials do.
Mass: consistent, or lumped (row sums for P1, HRZ diagonal scaling for P2).
"""

from __future__ import annotations

import math
from typing import Any

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fpetsc
from mpi4py import MPI
from petsc4py import PETSc

from fenics_rockfrac import forms as F
from fenics_rockfrac.exact import plane_wave_displacement
from fenics_rockfrac.forms import cg_newmark as CG
from fenics_rockfrac.problem import Elastodynamics
from fenics_rockfrac.scene import SceneError

__all__ = ["CGNewmark", "newmark_parameters"]


def newmark_parameters(scheme: str, rho_inf: float) -> tuple[float, float, float, float]:
    """(alpha_m, alpha_f, beta, gamma) of average acceleration or generalised-alpha."""
    if scheme == "newmark":
        return 0.0, 0.0, 0.25, 0.5
    am = (2 * rho_inf - 1) / (rho_inf + 1)
    af = rho_inf / (rho_inf + 1)
    return am, af, 0.25 * (1 - am + af) ** 2, 0.5 - am + af


class CGNewmark:
    """A scene solved with continuous Galerkin displacement and Newmark / generalised-alpha.

    Args:
        scene: A validated scene (``numerics.method = "cg-newmark"``).
        comm: Communicator.
    """

    def __init__(self, scene: dict[str, Any], comm: MPI.Comm = MPI.COMM_WORLD) -> None:
        if scene["interface"]:
            raise SceneError("numerics.method = 'cg-newmark' has no interface model; remove "
                             "[[interface]] or use method = 'dg-rk'")
        self.scene, self.comm = scene, comm
        num = scene["numerics"]
        self.degree = p = int(num["degree"])
        if p > 2:
            raise SceneError(f"numerics.degree = {p}: cg-newmark supports P1 and P2")
        geo = Elastodynamics.__new__(Elastodynamics)  # reuse the scene's mesh/material/tags
        geo.scene, geo.comm, geo.degree, geo._given_mesh = scene, comm, p, None
        Elastodynamics._build_mesh(geo)
        Elastodynamics._build_material(geo)
        Elastodynamics._tag_boundary(geo)
        geo.sources = []
        self.geo = geo
        self.msh, self.mat = geo.msh, geo.mat
        self.V = fem.functionspace(self.msh, basix.ufl.element("Lagrange", "triangle", p,
                                                               shape=(2,)))
        self.t = fem.Constant(self.msh, 0.0)
        geo.t = self.t
        self.am, self.af, self.beta, self.gamma = newmark_parameters(
            num["time_scheme"], num["rho_inf"])
        self.lumped = num["mass"] == "lumped"
        self.h_min, self.c_max = Elastodynamics._min_size(geo), geo._c_max
        self.num_cells = geo.num_cells
        self._build()

    # --- set-up -----------------------------------------------------------------------------
    def _build(self) -> None:
        msh, V, mat, geo = self.msh, self.V, self.mat, self.geo
        u, w = ufl.TrialFunction(V), ufl.TestFunction(V)
        dx = ufl.Measure("dx", msh, metadata={"quadrature_degree": 2 * self.degree + 2})
        n = ufl.FacetNormal(msh)
        Z1, Z2 = mat.Z1, mat.Z2
        x = ufl.SpatialCoordinate(msh)
        self.terms = ["cg:mass", "cg:stiffness"]
        self.M = fpetsc.assemble_matrix(fem.form(CG.mass_form(u, w, mat.rho, dx)))
        self.M.assemble()
        if self.lumped:
            self.M = self._lump(self.M)
        self.K = fpetsc.assemble_matrix(fem.form(CG.stiffness_form(u, w, mat.lam, mat.mu, dx)))
        self.K.assemble()
        damp = []
        loads = []
        self.dirichlet: list[tuple[Any, Any, Any]] = []  # (bc, function, expression)
        hi = {"quadrature_degree": 2 * self.degree + 4}
        for part, count in zip(geo.parts, geo._part_counts[:-1], strict=True):
            if count == 0:
                continue
            b = self.scene["boundary"][part.index]
            dsi = geo.ds(part.tag)
            facets = part.facets
            if part.kind == "absorbing":
                damp.append(CG.dashpot_form(u, w, Z1, Z2, n, dsi))
            elif part.kind == "traction":
                S = part.g_const * ufl.as_vector([float(c) for c in b["value"]])
                if part.gp_const is not None:
                    S = S - part.gp_const * float(b["pressure"]) * n
                loads.append(ufl.inner(S, w) * dsi)
            elif part.kind == "pressure":
                loads.append(ufl.inner(-part.g_const * float(b["pressure"]) * n, w) * dsi)
            elif part.kind == "symmetry":
                comp = 0 if b["side"] in ("left", "right") else 1
                Vc = V.sub(comp)
                dofs = fem.locate_dofs_topological(Vc, 1, facets)
                self.dirichlet.append((fem.dirichletbc(0.0, dofs, Vc), None, None))
            elif part.kind in ("velocity", "exact"):
                ud = fem.Function(V)
                if part.kind == "velocity":
                    # u = V * integral of g: the time integral is updated every step
                    part.G = _integral(part.g)
                    part.G_const = fem.Constant(msh, 0.0)
                    expr = part.G_const * ufl.as_vector([float(c) for c in b["value"]])
                else:
                    expr = self._exact_u(x, self.t)
                e = fem.Expression(expr, V.element.interpolation_points)
                dofs = fem.locate_dofs_topological(V, 1, facets)
                self.dirichlet.append((fem.dirichletbc(ud, dofs), ud, e))
            self.terms.append(f"cg:boundary:{part.name}")
        for i, src in enumerate(self.scene["source"]):
            from fenics_rockfrac.timefunctions import from_spec

            g = from_spec(src["time"])
            gc = fem.Constant(msh, g(0.0))
            geo.sources.append((g, gc))
            r2 = (x[0] - src["x"][0]) ** 2 + (x[1] - src["x"][1]) ** 2
            G = ufl.exp(-r2 / src["radius"] ** 2) / (math.pi * src["radius"] ** 2)
            f = (gc * G * ufl.as_vector([float(c) for c in src["force"]])
                 if src["kind"] == "point-force" else -gc * float(src["moment"]) * ufl.grad(G))
            loads.append(ufl.inner(f, w) * ufl.Measure("dx", msh, metadata=hi))
            self.terms.append(f"cg:source:{src['kind']}[{i}]")
        self.C = None
        if damp:
            self.C = fpetsc.assemble_matrix(fem.form(sum(damp)))
            self.C.assemble()
        self.load_form = fem.form(sum(loads)) if loads else None
        self.bcs = [d[0] for d in self.dirichlet]
        self.u, self.v, self.a = fem.Function(V), fem.Function(V), fem.Function(V)

    def _exact_u(self, x: Any, t: Any) -> Any:
        ini = self.scene["initial"]
        length = ini["wavelength"] if ini["profile"] == "sine" else ini["width"]
        return plane_wave_displacement(x, t, wave=ini["wave"], angle_deg=ini["angle"],
                                       amplitude=ini["amplitude"], kind=ini["profile"],
                                       length=length, x0=tuple(ini["x0"]), rho=self.mat.rho,
                                       lam=self.mat.lam, mu=self.mat.mu)

    def _lump(self, M: PETSc.Mat) -> PETSc.Mat:
        """Diagonal mass: row sums (P1) or HRZ scaling of the diagonal (P2), total mass kept."""
        ones = M.createVecRight()
        ones.set(1.0)
        rows = M.createVecLeft()
        M.mult(ones, rows)
        diag = M.getDiagonal()
        if self.degree == 2:
            scale = rows.sum() / diag.sum()
            diag.scale(scale)
        else:
            diag = rows
        L = M.duplicate()
        L.zeroEntries()
        L.setDiagonal(diag)
        L.assemble()
        return L

    # --- stepping ---------------------------------------------------------------------------
    def setup(self, dt: float) -> None:
        """Assemble and factorise the (constant) step matrix for step dt."""
        self.dt = dt
        b, g, am, af = self.beta, self.gamma, self.am, self.af
        c_m = (1 - am) / (b * dt * dt)
        c_c = (1 - af) * g / (b * dt)
        A = self.K.copy()
        A.scale(1 - af)
        A.axpy(c_m, self.M, structure=PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
        if self.C is not None:
            A.axpy(c_c, self.C, structure=PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
        for bc in self.bcs:  # Dirichlet rows -> identity (the rhs carries the values)
            dofs, nown = bc.dof_indices()
            A.zeroRowsLocal(dofs[:nown].astype(np.int32), 1.0)
        self.A = A
        ksp = PETSc.KSP().create(self.comm)
        ksp.setOperators(A)
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.getPC().setFactorSolverType("mumps")
        ksp.setFromOptions()
        ksp.setUp()
        self.ksp = ksp
        self._rhs = A.createVecLeft()
        self._tmp = A.createVecLeft()
        self._tmp2 = A.createVecLeft()
        self._anew = A.createVecLeft()
        # the loads at the two latest times (a step needs t + dt, generalised-alpha also t)
        self._Fc: list[tuple[float, PETSc.Vec]] = [(math.nan, A.createVecLeft()),
                                                   (math.nan, A.createVecLeft())]

    def _loads(self, t: float) -> PETSc.Vec:
        """The load vector F(t), assembled once per time into one of two kept vectors.

        Callers only read it.
        """
        for tt, vec in self._Fc:
            if tt == t:
                return vec
        _, vec = self._Fc.pop(0)
        self.geo.set_time(t)
        self.t.value = t
        vec.set(0.0)
        if self.load_form is not None:
            fpetsc.assemble_vector(vec, self.load_form)
            vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        self._Fc.append((t, vec))
        return vec

    def _update_dirichlet(self, t: float) -> None:
        self.t.value = t
        for part in self.geo.parts:
            if getattr(part, "G", None) is not None:
                part.G_const.value = part.G(t)
        for _, ud, e in self.dirichlet:
            if ud is not None:
                ud.interpolate(e)

    def initial_state(self) -> None:
        """u0, v0 from the scene (interpolated), a0 from M a0 = F0 - K u0 - C v0."""
        ini = self.scene["initial"]
        x = ufl.SpatialCoordinate(self.msh)
        V = self.V
        if ini["kind"] == "plane-wave":
            from fenics_rockfrac.exact import plane_wave

            length = ini["wavelength"] if ini["profile"] == "sine" else ini["width"]
            v0, _ = plane_wave(x, 0.0, wave=ini["wave"], angle_deg=ini["angle"],
                               amplitude=ini["amplitude"], kind=ini["profile"], length=length,
                               x0=tuple(ini["x0"]), rho=self.mat.rho, lam=self.mat.lam,
                               mu=self.mat.mu)
            pts = V.element.interpolation_points
            self.u.interpolate(fem.Expression(self._exact_u(x, 0.0), pts))
            self.v.interpolate(fem.Expression(v0, V.element.interpolation_points))
        elif ini["kind"] == "uniform":
            if any(float(c) != 0.0 for c in ini["sigma"]) or ini["regions"]:
                raise SceneError("cg-newmark: initial.kind = 'uniform' takes a velocity only")
            self.v.interpolate(lambda xx: np.tile(np.array(ini["v"], dtype=float)[:, None],
                                                  (1, xx.shape[1])))
        F0 = self._loads(0.0)
        r = F0.copy()
        self.K.mult(self.u.x.petsc_vec, self._tmp)
        r.axpy(-1.0, self._tmp)
        if self.C is not None:
            self.C.mult(self.v.x.petsc_vec, self._tmp)
            r.axpy(-1.0, self._tmp)
        ksp = PETSc.KSP().create(self.comm)
        ksp.setOperators(self.M)
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.getPC().setFactorSolverType("mumps")
        ksp.solve(r, self.a.x.petsc_vec)
        self.a.x.scatter_forward()
        ksp.destroy()

    def step(self, t: float) -> None:
        """Advance from t to t + dt."""
        dt, b, g, am, af = self.dt, self.beta, self.gamma, self.am, self.af
        u, v, a = self.u.x.petsc_vec, self.v.x.petsc_vec, self.a.x.petsc_vec
        F1 = self._loads(t + dt)
        F0 = self._loads(t) if af != 0.0 else None
        rhs = self._rhs
        # M term: (1 - am)/(b dt^2) (u + dt v) + ((1 - am)/(2b) - 1) a
        c_m = (1 - am) / (b * dt * dt)
        self._tmp.waxpy(dt, v, u)
        self._tmp.scale(c_m)
        self._tmp.axpy((1 - am) / (2 * b) - 1.0, a)
        self.M.mult(self._tmp, rhs)
        if self.C is not None:
            c_c = (1 - af) * g / (b * dt)
            self._tmp.set(0.0)
            self._tmp.axpy(c_c, u)
            self._tmp.axpy((1 - af) * g / b - 1.0, v)
            self._tmp.axpy((1 - af) * dt * (g / (2 * b) - 1.0), a)
            self.C.mult(self._tmp, self._tmp2)
            rhs.axpy(1.0, self._tmp2)
        rhs.axpy(1 - af, F1)
        if af != 0.0:
            assert F0 is not None
            rhs.axpy(af, F0)
            self.K.mult(u, self._tmp2)
            rhs.axpy(-af, self._tmp2)
            if self.C is not None:
                self.C.mult(v, self._tmp2)
                rhs.axpy(-af, self._tmp2)
        self._update_dirichlet(t + dt)
        u_new = self._tmp2
        fpetsc.set_bc(rhs, self.bcs)
        self.ksp.solve(rhs, u_new)
        # a_{n+1}, v_{n+1} from the Newmark relations
        a_new = self._anew
        u_new.copy(a_new)
        a_new.axpy(-1.0, u)
        a_new.axpy(-dt, v)
        a_new.scale(1.0 / (b * dt * dt))
        a_new.axpy(-(1.0 / (2 * b) - 1.0), a)
        v.axpy(dt * (1 - g), a)
        v.axpy(dt * g, a_new)
        u_new.copy(u)
        a_new.copy(a)
        for f in (self.u, self.v, self.a):
            f.x.scatter_forward()

    def energies(self) -> tuple[float, float]:
        """Kinetic 1/2 v.Mv and strain 1/2 u.Ku (reduced)."""
        self.M.mult(self.v.x.petsc_vec, self._tmp)
        kin = 0.5 * self._tmp.dot(self.v.x.petsc_vec)
        self.K.mult(self.u.x.petsc_vec, self._tmp)
        strain = 0.5 * self._tmp.dot(self.u.x.petsc_vec)
        return float(kin), float(strain)

    def power(self, t: float) -> tuple[float, float]:
        """Load power F(t).v and dashpot power -v.Cv at the current state (reduced)."""
        w = self._loads(t).dot(self.v.x.petsc_vec)
        r = 0.0
        if self.C is not None:
            self.C.mult(self.v.x.petsc_vec, self._tmp)
            r = -self._tmp.dot(self.v.x.petsc_vec)
        return float(w), float(r)

    def error(self, t: float, norm: str = "energy") -> float:
        """Relative error against the plane wave at time t.

        ``norm = "energy"``: of (v, sigma(u)) in the energy norm (rate p for CG P_p);
        ``"velocity"``: of v in the rho-weighted L2 norm (rate p + 1).
        """
        from fenics_rockfrac.exact import plane_wave

        ini = self.scene["initial"]
        length = ini["wavelength"] if ini["profile"] == "sine" else ini["width"]
        x = ufl.SpatialCoordinate(self.msh)
        self.t.value = t
        v_ex, s_ex = plane_wave(x, self.t, wave=ini["wave"], angle_deg=ini["angle"],
                                amplitude=ini["amplitude"], kind=ini["profile"], length=length,
                                x0=tuple(ini["x0"]), rho=self.mat.rho, lam=self.mat.lam,
                                mu=self.mat.mu)
        sig = CG.stress(self.u, self.mat.lam, self.mat.mu)
        dxq = ufl.Measure("dx", self.msh, metadata={"quadrature_degree": 2 * self.degree + 4})
        ke, se = F.energy_density(self.v - v_ex, sig - s_ex, self.mat)
        kr, sr = F.energy_density(v_ex, s_ex, self.mat)
        if norm == "velocity":
            se, sr = 0.0 * se, 0.0 * sr
        e = self.comm.allreduce(fem.assemble_scalar(fem.form((ke + se) * dxq)), op=MPI.SUM)
        r = self.comm.allreduce(fem.assemble_scalar(fem.form((kr + sr) * dxq)), op=MPI.SUM)
        return math.sqrt(e / r)

    @property
    def num_dofs(self) -> int:
        """Global displacement dofs."""
        return self.V.dofmap.index_map.size_global * self.V.dofmap.index_map_bs


def _integral(g: Any, n: int = 64) -> Any:
    """T -> int_0^t g, by composite Gauss-Legendre on [0, t] (g is smooth piecewise)."""
    xg, wg = np.polynomial.legendre.leggauss(n)

    def G(t: float) -> float:
        if t <= 0:
            return 0.0
        tt = 0.5 * t * (xg + 1)
        return float(0.5 * t * sum(w * g(s) for w, s in zip(wg, tt, strict=True)))

    return G
