"""The health check after every step: a run stops at once when it goes wrong.

A non-finite energy, or energy above the initial energy plus the work supplied (allowing 0.1 %
of initial energy + |work| + |radiated| for the time scheme's own balance residual, orders of
magnitude below that in a healthy run; an unstable run grows exponentially past it within a
few steps; a method whose scheme gains a known fraction of the work by itself declares it as
``energy_slack``), raises FloatingPointError naming the step, the time and the cell with the largest
state value. The run pipeline adds which checkpoint is kept (if the run has one) and the loads
the step does not resolve (:mod:`fenics_rockfrac.run.resolution`), the usual cause.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from mpi4py import MPI

from fenics_rockfrac.methods.base import DGStateMethod

if TYPE_CHECKING:
    from fenics_rockfrac.methods.base import Method

__all__ = ["check_health"]


def check_health(method: Method, energy: float, energy0: float, step: int, t: float) -> None:
    """Raise FloatingPointError for a non-finite or growing energy (see the module)."""
    work, radiated = method.work, method.radiated
    supplied = energy0 + work + radiated
    scale = energy0 + abs(work) + abs(radiated)
    bad = not math.isfinite(energy)
    slack = 1e-3 + float(method.energy_slack)
    if not bad and energy <= supplied + slack * scale + 1e-300:
        return
    what = ("non-finite state" if bad else
            f"energy {energy:.6g} above initial energy + work {supplied:.6g}")
    where = _worst_cell(method)
    at = f", largest in cell {where[0]} at ({where[1]:.4g}, {where[2]:.4g})" if where else ""
    raise FloatingPointError(f"{what} at step {step}, t = {t:.6g} s{at}")


def _worst_cell(method: Method) -> tuple[int, float, float] | None:
    """(original index, midpoint) of the cell with the largest |state| (DG-state methods)."""
    if not isinstance(method, DGStateMethod):
        return None
    space = method.space
    from dolfinx import mesh as dmesh

    d = space.domain
    nc = d.num_cells_owned
    yc = np.abs(method.y[space.W.dofmap.list[:nc]])
    worst = np.where(np.isfinite(yc), yc, np.inf).max(axis=1) if nc else np.zeros(0)
    local = (float(worst.max()), d.comm.rank) if nc else (-1.0, d.comm.rank)
    _, rank = d.comm.allreduce(local, op=MPI.MAXLOC)
    where = None
    if d.comm.rank == rank and nc:
        c = int(np.argmax(worst))
        mid = dmesh.compute_midpoints(d.msh, 2, np.array([c], dtype=np.int32))[0]
        where = (int(d.msh.topology.original_cell_index[c]), float(mid[0]), float(mid[1]))
    return d.comm.bcast(where, root=rank)
