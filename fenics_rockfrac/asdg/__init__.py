"""Asynchronous spacetime DG (aSDG) by tent pitching (paper section 4, issue 7).

:mod:`~fenics_rockfrac.asdg.pitch` pitches causal tents on the triangle mesh,
:mod:`~fenics_rockfrac.asdg.kernels` compiles the spacetime element forms of
:mod:`fenics_rockfrac.forms.spacetime` with FFCx, :mod:`~fenics_rockfrac.asdg.solver` solves
tent by tent and :mod:`~fenics_rockfrac.methods.asdg` runs a scene (``numerics.method =
"asdg"``).
"""

from fenics_rockfrac.asdg.pitch import Batch, TentPitcher, front_gradient

__all__ = ["Batch", "TentPitcher", "front_gradient"]
