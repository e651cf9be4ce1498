"""``asdg``: asynchronous spacetime DG by tent pitching (:mod:`fenics_rockfrac.asdg`).

A step of the run pipeline advances the front from one flat time to the next (numerics.dt
apart when given, else t_end / 20); there the per-triangle traces are a DG state of the
domain's DG space, from which energies, probes, fields and errors come exactly as for the
other methods. ``numerics.cfl`` is the pitcher's fraction (< 1) of the causal front slope. The
energy that the boundary fluxes account for is the work and the radiated energy; what is left
is the upwind dissipation.
"""

from __future__ import annotations

import time
from typing import Any, ClassVar

import numpy as np

from fenics_rockfrac.dgspace import DGSpace
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.forms.user import Extensions
from fenics_rockfrac.methods.base import DGStateMethod

__all__ = ["ASDG"]


class ASDG(DGStateMethod):
    """aSDG on a (serial) domain.

    Args:
        domain: The domain.
        extensions: Not supported (None).
    """

    name: ClassVar[str] = "asdg"

    def __init__(self, domain: Domain, extensions: Extensions | None = None) -> None:
        super().__init__(domain, extensions)
        from fenics_rockfrac.asdg.solver import ASDGSolver

        num = domain.scene.numerics
        self.space = DGSpace(domain, int(num.degree), num.kernel)
        try:
            self.solver = ASDGSolver(self.space, safety=float(num.cfl))
        except ValueError as e:
            raise SetupError(str(e)) from None
        self.y = self.solver.state()
        self.solve_s = 0.0
        self.gap_history: list[tuple[float, ...]] = []  # t, min, mean, max gap, mean D
        self._record_gap(0.0)

    def target_dt(self) -> float:
        """The interval between flat fronts: numerics.dt, else t_end / 20."""
        num, t_end = self.scene.numerics, self.scene.scene.t_end
        return num.dt if num.dt > 0 else t_end / 20

    def step(self, t: float, dt: float) -> None:
        """Pitch and solve tents until the whole front is at t + dt."""
        s0 = time.perf_counter()
        t_end = self.scene.scene.t_end
        target = t_end if abs(t + dt - t_end) <= 1e-12 * t_end else t + dt
        self.solver.advance(target)
        self.solve_s += time.perf_counter() - s0
        self.y = self.solver.state()
        self.integrals["work"] = self.solver.work
        self.integrals["radiated"] = self.solver.radiated
        self._record_gap(target)
        self.count_step()

    def _record_gap(self, t: float) -> None:
        if self.scene.interface:
            g = self.solver.gap
            self.gap_history.append((t, float(g.min()), float(g.mean()), float(g.max()),
                                     float(self.solver.D.mean())))

    def model_terms(self) -> list[str]:
        """The spacetime forms the tents use."""
        kinds = {part.kind for part in self.domain.active_parts()}
        return ["spacetime:volume", "spacetime:front", "spacetime:vertical:bonded",
                *sorted(f"spacetime:vertical:{k}" for k in kinds)]

    def summary(self) -> dict[str, Any]:
        """Tents, spacetime elements, cost per element, interface gaps."""
        s = self.solver
        n_el = s.elements
        out: dict[str, Any] = {
            "degree": self.space.degree, "dofs": self.space.num_dofs, "h_min": self.domain.h_min,
            "tents": s.pitcher.tents, "spacetime_elements": n_el,
            "safety": float(self.scene.numerics.cfl), "solve_s": self.solve_s,
            "us_per_element": 1e6 * self.solve_s / n_el if n_el else None}
        if self.gap_history:
            g = self.gap_history[-1]
            out["interfaces"] = {"min_gap": g[1], "mean_gap": g[2], "max_gap": g[3],
                                 "mean_D": g[4], "mode_iterations": s.mode_iterations,
                                 "tents_unconverged_modes": s.mode_unconverged}
        return out

    def interface_table(self) -> tuple[list[str], np.ndarray] | None:
        """interfaces.csv of aSDG: the gap range and mean D at every flat front."""
        if not self.gap_history:
            return None
        return ["t", "min_gap", "mean_gap", "max_gap", "mean_D"], np.array(self.gap_history)
