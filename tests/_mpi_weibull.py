"""Helper for test_nucleation: vertex strengths of a gmsh rectangle on rank 0's serial mesh."""

import sys

import numpy as np
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401
from fenics_rockfrac.cracks import mirror
from fenics_rockfrac.cracks.nucleation import patch_areas, vertex_strengths
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.remesh import TriMesh
from fenics_rockfrac.scene import validate

comm = MPI.COMM_WORLD
sc = validate({"scene": {"t_end": 1.0}, "geometry": {"width": 0.08, "height": 0.16, "h": 0.01},
               "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
               "nucleation": {"enabled": True, "m": 4.0, "s0": 4e6, "s_min": 1.1e6, "A0": 0.01,
                              "seed": 7}})
got = mirror.gather_mesh(Domain.from_scene(sc, comm))
if comm.rank == 0:
    x, cells, _, _ = got
    mesh = TriMesh(x, cells)
    np.savez(sys.argv[1], ids=np.asarray(mesh.vid), A=patch_areas(mesh),
             s=vertex_strengths(mesh, sc.nucleation))
