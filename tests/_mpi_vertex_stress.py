"""Helper for test_nucleation: vertex stresses of a plane-wave state, gathered to rank 0."""

import sys

import numpy as np
from conftest import dg_problem
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401
from fenics_rockfrac.cracks.nucleation import vertex_stresses
from fenics_rockfrac.scene import validate

comm = MPI.COMM_WORLD
sc = validate({"scene": {"t_end": 1.0}, "geometry": {"h": 0.1},
               "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
               "initial": {"kind": "plane-wave", "angle": 30.0, "wavelength": 0.7},
               "numerics": {"degree": 2}})
pb = dg_problem(sc, comm)
ids, s = vertex_stresses(pb.space, pb.space.initial_state())
parts = comm.gather((ids, s), root=0)
if comm.rank == 0:
    ids = np.concatenate([p[0] for p in parts])
    order = np.argsort(ids)
    np.savez(sys.argv[1], ids=ids[order], s=np.concatenate([p[1] for p in parts])[order])
