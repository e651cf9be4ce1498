"""The DG state space of a domain: mixed (v, sigma) in discontinuous P_p, its mass, energies.

Shared by every method that carries a DG state (DG-RK, DG-slab, the flat fronts of aSDG) and
by the crack machinery, which reads stresses at vertices and transfers the state when the mesh
changes. The stress mass is weighted by the compliance, so 1/2 q^T M q is the physical energy
(kinetic + strain). With ``kernel = "ufl"`` the mass blocks come from the assembled UFL mass
form (:class:`~fenics_rockfrac.kernels.massinv.BlockMass`); otherwise from the reference
mass scaled per cell (:class:`~fenics_rockfrac.kernels.mass.ReferenceMass`, C or NumPy).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem, la
from mpi4py import MPI

from fenics_rockfrac import forms as F
from fenics_rockfrac.compat import assemble_into
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.exact import plane_wave
from fenics_rockfrac.kernels.mass import ReferenceMass
from fenics_rockfrac.kernels.massinv import BlockMass
from fenics_rockfrac.kernels.reference import ReferenceOperators

if TYPE_CHECKING:
    from fenics_rockfrac.scene.schema import Scene

__all__ = ["DGSpace", "cell_jacobian_dets", "plane_wave_state"]


def cell_jacobian_dets(domain: Domain) -> np.ndarray:
    """|det J| (twice the area) of every local cell."""
    x = domain.msh.geometry.x
    g = domain.msh.geometry.dofmaps[0][: domain.num_cells_local]
    a, b, c = x[g[:, 0], :2], x[g[:, 1], :2], x[g[:, 2], :2]
    return np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])


def plane_wave_state(scene: Scene, x: Any, t: Any, mat: Any) -> tuple[Any, Any]:
    """The scene's plane wave (v, sigma) at points x and time t (UFL or NumPy)."""
    ini = scene.initial
    length = ini.wavelength if ini.profile == "sine" else ini.width
    return plane_wave(x, t, wave=ini.wave, angle_deg=ini.angle, amplitude=ini.amplitude,
                      kind=ini.profile, length=length, x0=ini.x0, rho=mat.rho,
                      lam=mat.lam, mu=mat.mu)


def compiled_or_numpy(kernel: str, degree: int, rank: int = 0) -> str:
    """``kernel``, or ``"numpy"`` with a one-line warning (rank 0) where "c" cannot compile."""
    if kernel != "c":
        return kernel
    from fenics_rockfrac.kernels._cbulk import KernelBuildError, load_module

    try:
        load_module(degree)
    except KernelBuildError as e:
        import warnings

        if rank == 0:
            warnings.warn(f"{e}; using numerics.kernel = 'numpy' (the same results, slower; "
                          "'ufl' also needs no compiler); install a C compiler or set CC for "
                          "the compiled kernels", RuntimeWarning, stacklevel=3)
        return "numpy"
    return kernel


class DGSpace:
    """The mixed DG space of a domain and its block-diagonal, energy-weighted mass.

    Args:
        domain: The domain.
        degree: Polynomial degree p.
        kernel: ``"c"`` / ``"numpy"`` (reference mass) or ``"ufl"`` (assembled blocks).
    """

    def __init__(self, domain: Domain, degree: int, kernel: str = "c") -> None:
        self.domain, self.degree = domain, degree
        self.kernel = compiled_or_numpy(kernel, degree, domain.comm.rank)
        self.comm = domain.comm
        Ve = basix.ufl.element("DG", "triangle", degree, shape=(2,))
        Se = basix.ufl.element("DG", "triangle", degree, shape=(2, 2), symmetry=True)
        self.W = fem.functionspace(domain.msh, basix.ufl.mixed_element([Ve, Se]))
        self.q = fem.Function(self.W, name="state")
        self.ref = ReferenceOperators(degree)
        self.nb = self.ref.nb
        self.dofs = np.ascontiguousarray(self.W.dofmap.list[: domain.num_cells_local])
        self._momentum_forms: list[fem.Form] | None = None
        self.refresh()

    @property
    def msh(self) -> Any:
        """The mesh."""
        return self.domain.msh

    def refresh(self) -> None:
        """Rebuild what depends on the cell geometry (after vertices moved)."""
        self.domain.refresh()
        d = self.domain
        self.mass: ReferenceMass | BlockMass
        if self.kernel == "ufl":
            self.mass = BlockMass(self.W, self.mass_form())
        else:
            self.mass = ReferenceMass(self.ref, self.dofs, d.num_cells_owned,
                                      cell_jacobian_dets(d), d.cell_rho, d.cell_lam,
                                      d.cell_mu, self.comm, backend=self.kernel)

    def mass_form(self) -> fem.Form:
        """The compiled bilinear DG mass form."""
        dv, dsig = ufl.TrialFunctions(self.W)
        w, tau = ufl.TestFunctions(self.W)
        dx = ufl.Measure("dx", self.msh, metadata={"quadrature_degree": 2 * self.degree})
        return fem.form(F.mass_term(dv, dsig, w, tau, self.domain.mat, dx))

    def new_vector(self) -> la.Vector:
        """A zero ghosted vector shaped like the state."""
        return la.vector(self.W.dofmap.index_map, self.W.dofmap.index_map_bs)

    @property
    def num_dofs(self) -> int:
        """Global number of degrees of freedom."""
        return self.W.dofmap.index_map.size_global * self.W.dofmap.index_map_bs

    def energies(self, y: np.ndarray) -> tuple[float, float]:
        """Kinetic and strain energy of state y (reduced over ranks)."""
        return self.mass.energies(y, self.comm)

    def momentum(self, y: np.ndarray) -> np.ndarray:
        """Int rho v over owned cells (reduced)."""
        self.q.x.array[:] = y
        if self._momentum_forms is None:  # compiled once (the geometry is read at assembly)
            v, _ = ufl.split(self.q)
            self._momentum_forms = [fem.form(self.domain.mat.rho * v[k]
                                             * ufl.dx(domain=self.msh)) for k in range(2)]
        return np.array([self.comm.allreduce(fem.assemble_scalar(f), op=MPI.SUM)
                         for f in self._momentum_forms])

    def project(self, v0: Any, s0: Any) -> np.ndarray:
        """The energy-inner-product projection of UFL fields (v0, sigma0) onto the space."""
        w, tau = ufl.TestFunctions(self.W)
        dxq = ufl.Measure("dx", self.msh, metadata={"quadrature_degree": 2 * self.degree + 4})
        form = F.mass_term(v0, s0, w, tau, self.domain.mat, dxq)
        b = self.new_vector()
        if form.empty():  # a zero state: UFL drops every term
            return b.array.copy()
        rhs = fem.form(form)
        assemble_into(b.array, rhs)
        b.scatter_reverse(la.InsertMode.add)
        y = self.new_vector()
        self.mass.solve(b.array, y)
        return y.array.copy()

    def initial_state(self) -> np.ndarray:
        """The scene's initial state, projected (energy inner product) onto the space."""
        ini = self.domain.scene.initial
        x = ufl.SpatialCoordinate(self.msh)
        if ini.kind == "plane-wave":
            return self.project(*plane_wave_state(self.domain.scene, x, 0.0, self.domain.mat))
        values = [ini.v, ini.sigma] + [c for r in ini.regions for c in (r.v, r.sigma)]
        if ini.kind == "rest" or not any(any(c) for c in values):
            return self.new_vector().array.copy()  # (a zero form cannot be assembled)

        def state(r: Any) -> tuple[Any, Any]:
            sxx, syy, sxy = r.sigma
            return ufl.as_vector(list(r.v)), ufl.as_matrix([[sxx, sxy], [sxy, syy]])

        v0, s0 = state(ini)
        for r in ini.regions:  # later regions override earlier ones
            bx = r.box
            inside = ufl.conditional(
                ufl.And(ufl.And(ufl.ge(x[0], bx[0]), ufl.le(x[0], bx[2])),
                        ufl.And(ufl.ge(x[1], bx[1]), ufl.le(x[1], bx[3]))), 1.0, 0.0)
            vr, sr = state(r)
            v0 = v0 + inside * (vr - v0)
            s0 = s0 + inside * (sr - s0)
        return self.project(v0, s0)
