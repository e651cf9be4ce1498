"""Explicit Runge-Kutta schemes as Butcher tableaux, stepping assembled vectors.

The scheme knows nothing of the physics: it calls ``rhs(t, y, out) -> power`` (out = M^-1 R)
and ``rates() -> (work, radiated)`` and integrates energy rates with the scheme's own weights,
so the energy balance closes to the scheme's time error.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from dolfinx import la
from scipy.linalg.blas import daxpy

__all__ = ["TABLEAUX", "EnergyIntegrals", "ExplicitRK", "Tableau"]


class EnergyIntegrals:
    """Time integrals of energy rates kept by a time scheme (``integrals[name]``).

    ``power`` is the integral of dE/dt as the scheme sees it; work and radiated come from the
    problem's rates; what is left of the identity E - E0 = work + radiated - dissipated is the
    dissipation.
    """

    integrals: dict[str, float]

    @property
    def work(self) -> float:
        """Integrated load work."""
        return self.integrals["work"]

    @property
    def radiated(self) -> float:
        """Integrated power through absorbing/exact boundaries (negative: energy left)."""
        return self.integrals["radiated"]

    @property
    def dissipated(self) -> float:
        """Energy lost: work + radiated - integral of dE/dt."""
        return self.work + self.radiated - self.integrals["power"]


@dataclass(frozen=True)
class Tableau:
    """Butcher tableau (A strictly lower triangular for an explicit scheme)."""

    name: str
    order: int
    A: np.ndarray
    b: np.ndarray
    c: np.ndarray


TABLEAUX = {
    # Shu-Osher SSP-RK3
    3: Tableau("ssprk3", 3, np.array([[0, 0, 0], [1, 0, 0], [0.25, 0.25, 0]]),
               np.array([1 / 6, 1 / 6, 2 / 3]), np.array([0, 1, 0.5])),
    # classical RK4
    4: Tableau("rk4", 4, np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]]),
               np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]), np.array([0, 0.5, 0.5, 1])),
}


class ExplicitRK(EnergyIntegrals):
    """Explicit RK stepping of dy/dt = f(t, y) with energy-rate accounting.

    Args:
        order: 3 (SSP-RK3) or 4 (classical RK4).
        new_vector: Factory of ghosted vectors shaped like the state.
        rhs: ``rhs(t, y_array, out_vector) -> power`` with out = M^-1 R(t, y).
        rates: Optional ``rates() -> {name: rate}`` at the state of the last rhs call (e.g.
            work, radiated); each is integrated with the scheme's weights into
            ``integrals[name]``, as is the power returned by ``rhs``.
        stage: Optional vector to hold the stage states (e.g. the problem's own state
            Function's vector, so that the right-hand side needs no copy).
        aux: Optional ``aux() -> array``: the rate of an auxiliary quantity at the stage state
            (e.g. the interface gap); ``aux_increment`` holds its integral over the last step.
    """

    def __init__(self, order: int, new_vector: Callable[[], la.Vector],
                 rhs: Callable[[float, np.ndarray, la.Vector], float],
                 rates: Callable[[], dict[str, float]] | None = None,
                 stage: la.Vector | None = None,
                 aux: Callable[[], np.ndarray] | None = None) -> None:
        if order not in TABLEAUX:
            raise ValueError(f"numerics.rk_order = {order}; allowed: {sorted(TABLEAUX)}")
        self.tab = TABLEAUX[order]
        self.rhs = rhs
        self.rates = rates
        self.k = [new_vector() for _ in self.tab.b]
        self.stage = stage if stage is not None else new_vector()
        self.aux = aux
        self.aux_increment: np.ndarray | None = None
        self.integrals = {"power": 0.0, "work": 0.0, "radiated": 0.0}

    def step(self, t: float, y: np.ndarray, dt: float) -> None:
        """Advance y (array of a ghosted vector, updated in place) from t to t + dt."""
        A, b, c = self.tab.A, self.tab.b, self.tab.c
        acc: dict[str, float] = dict.fromkeys(self.integrals, 0.0)
        aux_acc = None
        for i in range(len(b)):
            ys = self.stage.array
            ys[:] = y
            for j in range(i):
                if A[i, j] != 0.0:
                    daxpy(self.k[j].array, ys, a=dt * A[i, j])  # in place, no temporary
            power = self.rhs(t + c[i] * dt, ys, self.k[i])
            acc["power"] += b[i] * power
            if self.rates is not None:
                for key, val in self.rates().items():
                    acc[key] = acc.get(key, 0.0) + b[i] * val
            if self.aux is not None:
                a = self.aux()
                aux_acc = b[i] * a if aux_acc is None else aux_acc + b[i] * a
        for i in range(len(b)):
            daxpy(self.k[i].array, y, a=dt * b[i])
        for key, val in acc.items():
            self.integrals[key] = self.integrals.get(key, 0.0) + dt * val
        self.aux_increment = None if aux_acc is None else dt * aux_acc
