"""Asynchronous spacetime DG (aSDG) by tent pitching (paper section 4, issue 7)."""

from fenics_rockfrac.asdg.pitch import Batch, TentPitcher, front_gradient

__all__ = ["Batch", "TentPitcher", "front_gradient"]
