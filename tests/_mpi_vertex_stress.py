"""Helper for test_nucleation: process-zone (disc-mean) stresses of a plane-wave state on rank
0's serial mesh, at fixed points."""

import sys

import numpy as np
from conftest import dg_problem
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401
from fenics_rockfrac.cracks import mirror
from fenics_rockfrac.cracks.zone import Locator, disc_mean
from fenics_rockfrac.remesh import TriMesh, reorient

comm = MPI.COMM_WORLD
pb = dg_problem({"scene": {"t_end": 1.0}, "geometry": {"h": 0.1},
                 "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
                 "initial": {"kind": "plane-wave", "angle": 30.0, "wavelength": 0.7},
                 "numerics": {"degree": 2}}, comm)
got = mirror.gather_mesh(pb.domain)
y = mirror.gather_cells(pb.space, pb.space.initial_state())
if comm.rank == 0:
    x, cells, _, _ = got
    mesh = TriMesh(x, cells)
    p = np.random.default_rng(0).uniform(0.1, 0.9, (200, 2))
    s, _ = disc_mean(Locator(mesh.x, mesh.cells), reorient(y, mesh.input_flipped, pb.degree),
                     pb.degree, p, 0.05)
    np.savez(sys.argv[1], s=s)
