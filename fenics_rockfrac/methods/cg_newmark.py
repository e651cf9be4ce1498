"""``cg-newmark``: the standard FEniCS elastodynamics baseline, CG P1/P2 with Newmark.

Newmark average acceleration (beta = 1/4, gamma = 1/2: unconditionally stable, conserves the
discrete energy 1/2 v.Mv + 1/2 u.Ku without load) or generalised-alpha (Chung-Hulbert, spectral
radius rho_inf), on the same scenes, loads, probes and energy diagnostics as the DG solver.
The displacement form is used, (M/(beta dt^2) + gamma/(beta dt) C + K) u_{n+1} = ..., with its
LU factorisation (MUMPS) computed once and reused every step, as the FEniCSx tutorials do.
Mass: consistent, or lumped (row sums for P1, HRZ diagonal scaling for P2).

Boundary kinds are imposed as their :class:`~fenics_rockfrac.forms.boundary.BoundaryKind` says
(``cg``): natural traction loads, a dashpot (absorbing), Dirichlet conditions on the
displacement (velocity: u = V int g; exact: the plane wave's displacement) or on its normal
component (symmetry).

Energy budget, the same terms as DG: with E = 1/2 v.Mv + 1/2 u.Ku and the reaction R = M a +
C v + K u - F at the Dirichlet dofs, average acceleration gives exactly
E_{n+1} - E_n = dt/4 (v_n + v_{n+1}).(F_n + F_{n+1} + R_n + R_{n+1})
- dt/4 (v_n + v_{n+1}).C(v_n + v_{n+1}), so the load work (F, and R on velocity parts), the
radiated energy (the dashpot, and R on exact parts) are integrated with these weights and the
scheme's own energy change (``power``) is their sum for average acceleration (no
dissipation: the balance residual is round-off). Generalised-alpha has no such identity in E;
its step's work is what its own forces at the alpha-levels do over the step's displacement,
du.(F_f + R_f) (and -du.C v_f for the dashpot), and the dissipation is what is left (the
algorithmic loss, >= 0 with exact boundaries). Its first step from rest gains up to
2 gamma (1 - af)/(1 - am) - 1 of the work by itself (its velocity overshoot): the health check
is told (``energy_slack``).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fpetsc
from mpi4py import MPI
from petsc4py import PETSc

from fenics_rockfrac import compat
from fenics_rockfrac.dgspace import plane_wave_state
from fenics_rockfrac.diagnostics import StateViews
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.errors import SceneError
from fenics_rockfrac.exact import plane_wave_displacement
from fenics_rockfrac.forms import cg_newmark as CG
from fenics_rockfrac.forms.boundary import boundary_kind
from fenics_rockfrac.forms.user import Extensions
from fenics_rockfrac.methods.base import Method
from fenics_rockfrac.sources import source_force
from fenics_rockfrac.symmetry import source_images
from fenics_rockfrac.timefunctions import from_spec

__all__ = ["CGNewmark", "newmark_parameters"]


def newmark_parameters(scheme: str, rho_inf: float) -> tuple[float, float, float, float]:
    """(alpha_m, alpha_f, beta, gamma) of average acceleration or generalised-alpha."""
    if scheme == "newmark":
        return 0.0, 0.0, 0.25, 0.5
    am = (2 * rho_inf - 1) / (rho_inf + 1)
    af = rho_inf / (rho_inf + 1)
    return am, af, 0.25 * (1 - am + af) ** 2, 0.5 - am + af


class CGNewmark(Method):
    """A scene solved with continuous Galerkin displacement and Newmark / generalised-alpha.

    Args:
        domain: The domain (no interfaces; the registry refuses them).
        extensions: Not supported (None).
    """

    name: ClassVar[str] = "cg-newmark"

    def __init__(self, domain: Domain, extensions: Extensions | None = None) -> None:
        super().__init__(domain, extensions)
        scene = domain.scene
        self.comm = domain.comm
        num = scene.numerics
        self.degree = p = int(num.degree)
        self.msh, self.mat = domain.msh, domain.mat
        self.V = fem.functionspace(self.msh, basix.ufl.element("Lagrange", "triangle", p,
                                                               shape=(2,)))
        self.t = fem.Constant(self.msh, 0.0)
        self.am, self.af, self.beta, self.gamma = newmark_parameters(
            num.time_scheme, num.rho_inf)
        self.lumped = num.mass == "lumped"
        # generalised-alpha's first step from rest puts 2 gamma (1 - af) / (1 - am) times the
        # load's work into the energy (its velocity overshoot): the health check allows twice
        # the excess (0 for average acceleration; 0.037 at rho_inf = 0.8, 1 at rho_inf = 0)
        ratio = 2 * self.gamma * (1 - self.af) / (1 - self.am)
        self.energy_slack = 2 * max(0.0, ratio - 1.0)
        self.h_min, self.c_max = domain.h_min, domain.c_max
        self.num_cells = domain.num_cells
        self._sources: list[tuple[Any, Any]] = []
        self._build()
        self._views: StateViews | None = None
        self.dt: float | None = None
        self.integrals = {"work": 0.0, "radiated": 0.0}
        self._work_vectors()
        self.initial_state()
        self._budget_state = self._budget_terms(0.0)

    # --- set-up -----------------------------------------------------------------------------
    def _build(self) -> None:
        msh, V, mat = self.msh, self.V, self.mat
        u, w = ufl.TrialFunction(V), ufl.TestFunction(V)
        dx = ufl.Measure("dx", msh, metadata={"quadrature_degree": 2 * self.degree + 2})
        x = ufl.SpatialCoordinate(msh)
        self.terms = ["cg:mass", "cg:stiffness"]
        self.M = fpetsc.assemble_matrix(fem.form(CG.mass_form(u, w, mat.rho, dx)))
        self.M.assemble()
        if self.lumped:
            self.M = self._lump(self.M)
        self.K = fpetsc.assemble_matrix(fem.form(CG.stiffness_form(u, w, mat.lam, mat.mu, dx)))
        self.K.assemble()
        damp: list[Any] = []
        loads: list[Any] = []
        # (bc, function, expression, energy kind of its reaction)
        self.dirichlet: list[tuple[Any, Any, Any, Any]] = []
        hi = {"quadrature_degree": 2 * self.degree + 4}
        ds = ufl.Measure("ds", msh, subdomain_data=self.domain.facet_tags)
        self._integrals_G: list[tuple[Any, Any]] = []  # (int_0^t g, its Constant)
        for part in self.domain.active_parts():
            self._impose(part, u, w, x, ds(part.tag), damp, loads)
        for i, src in enumerate(self.scene.source):
            f = source_force(src, msh, self.degree, self._constant(from_spec(src.time)), i,
                             source_images(self.scene, src, i))
            loads.append(ufl.inner(f, w) * ufl.Measure("dx", msh, metadata=hi))
            self.terms.append(f"cg:source:{src.kind}[{i}]")
        self.C = None
        if damp:
            self.C = fpetsc.assemble_matrix(fem.form(_total(damp)))
            self.C.assemble()
        self.load_form = fem.form(_total(loads)) if loads else None
        self.bcs = [d[0] for d in self.dirichlet]
        self.u, self.v, self.a = fem.Function(V), fem.Function(V), fem.Function(V)
        # dofs whose reaction does work (velocity parts) or radiates (exact parts)
        self._reaction_dofs: dict[str, np.ndarray] = {}
        for bc, _, _, energy in self.dirichlet:
            if energy in ("work", "radiated"):
                dofs, nown = bc.dof_indices()
                prev = self._reaction_dofs.get(energy, np.zeros(0, dtype=np.int32))
                self._reaction_dofs[energy] = np.union1d(prev, dofs[:nown]).astype(np.int32)

    def _impose(self, part: Any, u: Any, w: Any, x: Any, dsi: Any, damp: list[Any],
                loads: list[Any]) -> None:
        """One boundary part as the table says (natural load, dashpot or Dirichlet)."""
        b, V, n = part.spec, self.V, ufl.FacetNormal(self.msh)
        kind = boundary_kind(part.kind)
        how = kind.cg

        def vec(c: Any) -> Any:
            return ufl.as_vector([float(a) for a in c])

        if how == "dashpot":
            damp.append(CG.dashpot_form(u, w, self.mat.Z1, self.mat.Z2, n, dsi))
        elif how == "natural" and kind.load is not None:
            g = self._constant(part.g)
            gp = self._constant(part.gp) if part.gp is not None else None
            loads.append(ufl.inner(kind.load(b, g, gp, n, vec), w) * dsi)
        elif how == "normal-dirichlet":
            Vc = V.sub(0 if b.side in ("left", "right") else 1)
            dofs = fem.locate_dofs_topological(Vc, 1, part.facets)
            self.dirichlet.append((fem.dirichletbc(0.0, dofs, Vc), None, None, None))
        elif how == "dirichlet":
            ud = fem.Function(V)
            if kind.load is not None:  # a velocity g(t) V: u = V * integral of g, every step
                Gc = fem.Constant(self.msh, 0.0)
                self._integrals_G.append((_integral(part.g), Gc))
                expr = kind.load(b, Gc, None, n, vec)
            elif kind.plane_wave:
                expr = self._exact_u(x, self.t)
            else:
                expr = ufl.as_vector([0.0, 0.0])
            e = fem.Expression(expr, V.element.interpolation_points)
            dofs = fem.locate_dofs_topological(V, 1, part.facets)
            self.dirichlet.append((fem.dirichletbc(ud, dofs), ud, e, kind.energy))
        self.terms.append(f"cg:boundary:{part.name}")

    def _constant(self, g: Any) -> Any:
        c = fem.Constant(self.msh, g(0.0))
        self._sources.append((g, c))
        return c

    def _exact_u(self, x: Any, t: Any) -> Any:
        ini = self.scene.initial
        length = ini.wavelength if ini.profile == "sine" else ini.width
        return plane_wave_displacement(x, t, wave=ini.wave, angle_deg=ini.angle,
                                       amplitude=ini.amplitude, kind=ini.profile,
                                       length=length, x0=ini.x0, rho=self.mat.rho,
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
    def _work_vectors(self) -> None:
        M = self.M
        self._rhs, self._tmp, self._tmp2, self._anew, self._r = (M.createVecLeft()
                                                                 for _ in range(5))
        # the loads at the two latest times (a step needs t + dt, generalised-alpha also t)
        self._Fc: list[tuple[float, PETSc.Vec]] = [(math.nan, M.createVecLeft()),
                                                   (math.nan, M.createVecLeft())]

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
        ksp = compat.ksp(self.comm)
        ksp.setOperators(A)
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.getPC().setFactorSolverType("mumps")
        ksp.setFromOptions()
        ksp.setUp()
        self.ksp = ksp

    def _loads(self, t: float) -> PETSc.Vec:
        """The load vector F(t), assembled once per time into one of two kept vectors.

        Callers only read it.
        """
        for tt, vec in self._Fc:
            if tt == t:
                return vec
        _, vec = self._Fc.pop(0)
        for g, gc in self._sources:
            compat.set_constant(gc, g(t))
        compat.set_constant(self.t, t)
        vec.set(0.0)
        if self.load_form is not None:
            fpetsc.assemble_vector(vec, self.load_form)  # type: ignore[call-overload, arg-type, unused-ignore]
            vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type, unused-ignore]
        self._Fc.append((t, vec))
        return vec

    def _update_dirichlet(self, t: float) -> None:
        compat.set_constant(self.t, t)
        for G, Gc in self._integrals_G:
            compat.set_constant(Gc, G(t))
        for _, ud, e, _ in self.dirichlet:
            if ud is not None:
                ud.interpolate(e)

    def initial_state(self) -> None:
        """u0, v0 from the scene (interpolated), a0 from M a0 = F0 - K u0 - C v0."""
        ini = self.scene.initial
        x = ufl.SpatialCoordinate(self.msh)
        V = self.V
        if ini.kind == "plane-wave":
            v0, _ = plane_wave_state(self.scene, x, 0.0, self.mat)
            pts = V.element.interpolation_points
            self.u.interpolate(fem.Expression(self._exact_u(x, 0.0), pts))
            self.v.interpolate(fem.Expression(v0, V.element.interpolation_points))
        elif ini.kind == "uniform":
            if any(float(c) != 0.0 for c in ini.sigma) or ini.regions:
                raise SceneError("cg-newmark: initial.kind = 'uniform' takes a velocity only")
            self.v.interpolate(lambda xx: np.tile(np.array(ini.v, dtype=float)[:, None],
                                                  (1, xx.shape[1])))
        F0 = self._loads(0.0)
        r = F0.copy()
        self.K.mult(self.u.x.petsc_vec, self._tmp)
        r.axpy(-1.0, self._tmp)
        if self.C is not None:
            self.C.mult(self.v.x.petsc_vec, self._tmp)
            r.axpy(-1.0, self._tmp)
        ksp = compat.ksp(self.comm)
        ksp.setOperators(self.M)
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.getPC().setFactorSolverType("mumps")
        ksp.solve(r, self.a.x.petsc_vec)
        self.a.x.scatter_forward()
        ksp.destroy()

    # --- the Method interface ---------------------------------------------------------------
    def target_dt(self) -> float:
        """numerics.dt, or cfl h_min / c_d.

        The cfl is the CG Courant number; average acceleration is unconditionally stable, so
        any cfl runs.
        """
        num = self.scene.numerics
        return num.dt if num.dt > 0 else num.cfl * self.h_min / self.c_max

    def step(self, t: float, dt: float) -> None:
        """Advance from t to t + dt and book the step's energy terms."""
        if self.dt is None or not math.isclose(dt, self.dt, rel_tol=1e-12):
            self.setup(dt)
        self._newmark(t)
        new = self._budget_terms(t + dt)
        old = self._budget_state
        if self.af == 0.0 and self.am == 0.0:
            local = self._average_budget(old, new)
        else:
            local = self._alpha_budget(old, new)
        w, r = self.comm.allreduce(local, op=MPI.SUM)
        self.integrals["work"] += w
        self.integrals["radiated"] += r
        if self.af == 0.0 and self.am == 0.0:  # average acceleration: dE = work + radiated
            self.integrals["power"] = self.integrals["work"] + self.integrals["radiated"]
        self._budget_state = new
        self.count_step()

    def _average_budget(self, old: dict[str, np.ndarray],
                        new: dict[str, np.ndarray]) -> np.ndarray:
        """(work, radiated) of an average-acceleration step: its exact energy identity."""
        assert self.dt is not None
        vsum = old["v"] + new["v"]
        work = vsum @ (old["F"] + new["F"] + old["Rw"] + new["Rw"])
        rad = vsum @ (old["Rr"] + new["Rr"])
        if self.C is not None:  # the dashpot: -dt/4 (v0 + v1).C(v0 + v1)
            rad -= float(vsum @ self._mult(self.C, vsum))
        return 0.25 * self.dt * np.array([work, rad], dtype=float)

    def _alpha_budget(self, old: dict[str, np.ndarray],
                      new: dict[str, np.ndarray]) -> np.ndarray:
        """(work, radiated) of a generalised-alpha step: the scheme's forces times du.

        The step solves M a_m + C v_f + K u_f = F_f + R at the alpha-levels
        (x_m = (1 - am) x1 + am x0, x_f = (1 - af) x1 + af x0; R: the reactions at the
        Dirichlet dofs), so du.F_f + du.R is the work the scheme's loads do over the step and
        -du.C v_f what its dashpot takes; the dissipation left, du.(M a_m + K u_f) - dE, is
        the scheme's own (>= 0 with exact boundaries).
        """
        am, af = self.am, self.af

        def lvl(key: str, alpha: float) -> np.ndarray:
            return (1 - alpha) * new[key] + alpha * old[key]

        du = new["u"] - old["u"]
        Ff = lvl("F", af)
        Cv = self._mult(self.C, lvl("v", af)) if self.C is not None else 0.0 * du
        work, rad = float(du @ Ff), -float(du @ Cv)
        if self._reaction_dofs:
            r = self._mult(self.M, lvl("a", am)) + self._mult(self.K, lvl("u", af)) + Cv - Ff
            for energy, dofs in self._reaction_dofs.items():
                part = float(du[dofs] @ r[dofs])
                if energy == "work":
                    work += part
                else:
                    rad += part
        return np.array([work, rad], dtype=float)

    def _mult(self, A: PETSc.Mat, x: np.ndarray) -> np.ndarray:
        """A x for owned entries x (a copy of the owned entries of the product)."""
        self._tmp2.array[:] = x
        A.mult(self._tmp2, self._tmp)
        return self._tmp.array.copy()

    def _budget_terms(self, t: float) -> dict[str, np.ndarray]:
        """Owned v, F, and the reactions at velocity (Rw) and exact (Rr) dofs at time t."""
        n = self._tmp.getLocalSize()
        F = self._loads(t)
        out = {"v": self.v.x.petsc_vec.array[:n].copy(), "F": F.array[:n].copy(),
               "u": self.u.x.petsc_vec.array[:n].copy(), "a": self.a.x.petsc_vec.array[:n].copy()}
        r = self._r
        if self._reaction_dofs:  # R = M a + C v + K u - F at the Dirichlet dofs
            self.M.mult(self.a.x.petsc_vec, r)
            self.K.multAdd(self.u.x.petsc_vec, r, r)
            if self.C is not None:
                self.C.multAdd(self.v.x.petsc_vec, r, r)
            r.axpy(-1.0, F)
        for key, energy in (("Rw", "work"), ("Rr", "radiated")):
            R = np.zeros(n)
            dofs = self._reaction_dofs.get(energy)
            if dofs is not None:
                R[dofs] = r.array[dofs]
            out[key] = R
        return out  # owned entries only: the dot products are reduced in step()

    def _newmark(self, t: float) -> None:
        """One Newmark / generalised-alpha step from t."""
        assert self.dt is not None, "setup(dt) first"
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

    def views(self) -> StateViews:
        """V (CG P_p) and the stress of u interpolated into DG P_(p-1) (exact: it is that)."""
        if self._views is None:
            T = fem.functionspace(self.msh, basix.ufl.element(
                "DG", "triangle", max(self.degree - 1, 0), shape=(2, 2)))
            sig = fem.Function(T, name="stress")
            self._sig_expr = fem.Expression(CG.stress(self.u, self.mat.lam, self.mat.mu),
                                            T.element.interpolation_points)
            self._views = StateViews.of(self.v, sig, self.u)
        self._views.sigma.interpolate(self._sig_expr)
        return self._views

    def model_terms(self) -> list[str]:
        """The assembled terms."""
        return list(self.terms)

    def summary(self) -> dict[str, Any]:
        """Degree, dofs, the time scheme."""
        num = self.scene.numerics
        return {"degree": self.degree, "dofs": self.num_dofs, "h_min": self.h_min,
                "time_scheme": num.time_scheme, "mass": num.mass}

    @property
    def num_dofs(self) -> int:
        """Global displacement dofs."""
        return self.V.dofmap.index_map.size_global * self.V.dofmap.index_map_bs


def _total(forms: list[Any]) -> Any:
    """The sum of a non-empty list of UFL forms."""
    out = forms[0]
    for f in forms[1:]:
        out = out + f
    return out


def _integral(g: Any, n: int = 64) -> Any:
    """T -> int_0^t g, by composite Gauss-Legendre on [0, t] (g is smooth piecewise)."""
    xg, wg = np.polynomial.legendre.leggauss(n)

    def G(t: float) -> float:
        if t <= 0:
            return 0.0
        tt = 0.5 * t * (xg + 1)
        return float(0.5 * t * sum(w * g(s) for w, s in zip(wg, tt, strict=True)))

    return G
