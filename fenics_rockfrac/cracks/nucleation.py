"""The choice between the two conjugate critical planes of a nucleation (MODEL.md §7).

Under uniaxial compression the two planes at +-theta from the load are equally critical; a
nucleated crack takes one of them, picked reproducibly by the seed and the flaw's key (its
lattice square, :class:`~fenics_rockfrac.cracks.zone.Flaws`), so the choice depends on neither
the mesh nor the partition. The strengths and stresses the test compares are in
:mod:`~fenics_rockfrac.cracks.zone`.
"""

from __future__ import annotations

import numpy as np

from fenics_rockfrac.interface.strength import critical_planes
from fenics_rockfrac.interface.weibull import uniform_hash

__all__ = ["choose_plane", "critical_planes"]


def choose_plane(theta: np.ndarray, conj: np.ndarray, seed: int,
                 ids: np.ndarray) -> np.ndarray:
    """Pick one of the two conjugate critical planes per flaw, reproducibly by the seed."""
    u = uniform_hash(seed, ids, stream=1)
    return np.where(u < 0.5, theta, conj)
