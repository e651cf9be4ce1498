"""Time integration of M dq/dt = R(t, q): explicit Runge-Kutta over assembled vectors.

``rk``: global-step RK (SSP-RK3, RK4); ``lts``, ``clusters``, ``lts_stage``: clustered local
time stepping (each cell group at its own limit, coupled conservatively through a flux
register); ``slab``: implicit spacetime DG slabs. (The block inverse of the UFL mass is
:mod:`fenics_rockfrac.kernels.massinv`.)
"""

from fenics_rockfrac.timestepping.rk import TABLEAUX, ExplicitRK

__all__ = ["TABLEAUX", "ExplicitRK"]
