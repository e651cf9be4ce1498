"""Time integration of M dq/dt = R(t, q): explicit Runge-Kutta over assembled vectors."""

from fenics_rockfrac.timestepping.massinv import BlockMass
from fenics_rockfrac.timestepping.rk import TABLEAUX, ExplicitRK

__all__ = ["TABLEAUX", "BlockMass", "ExplicitRK"]
