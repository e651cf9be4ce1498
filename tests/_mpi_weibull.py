"""Helper for test_nucleation: vertex strengths of a gmsh rectangle, gathered to rank 0."""

import sys

import numpy as np
from fenics_rockfrac.meshes import rectangle_mesh
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401
from fenics_rockfrac.cracks.nucleation import vertex_strengths

comm = MPI.COMM_WORLD
msh = rectangle_mesh(comm, [0.0, 0.0], 0.08, 0.16, 0.01)
ids, A, s = vertex_strengths(msh, 4.0, 4e6, 1.1e6, 0.01, seed=7)
parts = comm.gather((ids, A, s), root=0)
if comm.rank == 0:
    ids = np.concatenate([p[0] for p in parts])
    order = np.argsort(ids)
    np.savez(sys.argv[1], ids=ids[order], A=np.concatenate([p[1] for p in parts])[order],
             s=np.concatenate([p[2] for p in parts])[order])
