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

__all__ = ["TABLEAUX", "ExplicitRK", "Tableau"]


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


class ExplicitRK:
    """Explicit RK stepping of dy/dt = f(t, y) with energy-rate accounting.

    Args:
        order: 3 (SSP-RK3) or 4 (classical RK4).
        new_vector: Factory of ghosted vectors shaped like the state.
        rhs: ``rhs(t, y_array, out_vector) -> power`` with out = M^-1 R(t, y).
        rates: Optional ``rates() -> (work_rate, radiated_rate)`` at the state of the last
            rhs call.
        stage: Optional vector to hold the stage states (e.g. the problem's own state
            Function's vector, so that the right-hand side needs no copy).
    """

    def __init__(self, order: int, new_vector: Callable[[], la.Vector],
                 rhs: Callable[[float, np.ndarray, la.Vector], float],
                 rates: Callable[[], tuple[float, float]] | None = None,
                 stage: la.Vector | None = None) -> None:
        if order not in TABLEAUX:
            raise ValueError(f"numerics.rk_order = {order}; allowed: {sorted(TABLEAUX)}")
        self.tab = TABLEAUX[order]
        self.rhs = rhs
        self.rates = rates
        self.k = [new_vector() for _ in self.tab.b]
        self.stage = stage if stage is not None else new_vector()
        self.work = 0.0
        self.radiated = 0.0
        self.dissipated = 0.0

    def step(self, t: float, y: np.ndarray, dt: float) -> None:
        """Advance y (array of a ghosted vector, updated in place) from t to t + dt."""
        A, b, c = self.tab.A, self.tab.b, self.tab.c
        w_acc = r_acc = p_acc = 0.0
        for i in range(len(b)):
            ys = self.stage.array
            ys[:] = y
            for j in range(i):
                if A[i, j] != 0.0:
                    daxpy(self.k[j].array, ys, a=dt * A[i, j])  # in place, no temporary
            power = self.rhs(t + c[i] * dt, ys, self.k[i])
            w, r = self.rates() if self.rates is not None else (0.0, 0.0)
            w_acc += b[i] * w
            r_acc += b[i] * r
            p_acc += b[i] * power
        for i in range(len(b)):
            daxpy(self.k[i].array, y, a=dt * b[i])
        self.work += dt * w_acc
        self.radiated += dt * r_acc
        # power = work + radiated - dissipation (semi-discrete identity)
        self.dissipated += dt * (w_acc + r_acc - p_acc)
