"""``dg-slab``: spacetime DG in time slabs (dG(q), implicit) of the same DG form as dg-rk.

The slab operator is built from the semi-discrete system (its Jacobian by ``ufl.derivative``,
its load as the form at zero state) and factorised once per step size
(:class:`~fenics_rockfrac.timestepping.slab.DGSlab`). Unconditionally stable: ``numerics.cfl``
may exceed 1 (it stays a multiple of the explicit DG limit). Linear scenes only: the registry
refuses interfaces and nucleation for it.
"""

from __future__ import annotations

from typing import Any, ClassVar

from fenics_rockfrac.dgspace import DGSpace
from fenics_rockfrac.dgsystem import DGSystem, stability_limit
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.forms.user import Extensions
from fenics_rockfrac.methods.base import DGStateMethod
from fenics_rockfrac.timestepping.slab import DGSlab

__all__ = ["DGSlabMethod"]


class DGSlabMethod(DGStateMethod):
    """DG-slab on a domain.

    Args:
        domain: The domain (no interfaces).
        extensions: User terms (linear in the state).
    """

    name: ClassVar[str] = "dg-slab"

    def __init__(self, domain: Domain, extensions: Extensions | None = None) -> None:
        super().__init__(domain, extensions)
        num = domain.scene.numerics
        self.degree = int(num.degree)
        self.space = DGSpace(domain, self.degree, num.kernel)
        self.system = DGSystem(self.space, extensions)
        self.slab = DGSlab(self.system, int(num.q), num.solver)
        self.integrals = self.slab.integrals
        self.y = self.space.initial_state()

    @property
    def dt_limit(self) -> float:
        """The explicit DG limit the cfl is a multiple of."""
        return stability_limit(self.domain.h_min, self.domain.c_max, self.degree,
                               int(self.scene.numerics.rk_order))

    def target_dt(self) -> float:
        """numerics.dt, else cfl x the explicit limit."""
        num = self.scene.numerics
        return num.dt if num.dt > 0 else num.cfl * self.dt_limit

    def step(self, t: float, dt: float) -> None:
        """One slab."""
        self.slab.integrals = self.integrals
        self.slab.step(t, self.y, dt)
        self.count_step()

    def model_terms(self) -> list[str]:
        """The assembled terms."""
        return self.system.model_terms()

    def summary(self) -> dict[str, Any]:
        """Degree, time degree, dofs."""
        num = self.scene.numerics
        return {"dt_limit": self.dt_limit, "degree": self.degree, "q": int(num.q),
                "dofs": self.space.num_dofs, "h_min": self.domain.h_min}
