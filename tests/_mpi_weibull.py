"""Helper for test_nucleation: the flaws of a gmsh rectangle on rank 0's serial mesh."""

import sys

import numpy as np
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401
from fenics_rockfrac.cracks import mirror
from fenics_rockfrac.cracks.zone import Flaws, Locator
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.remesh import TriMesh
from fenics_rockfrac.scene import validate

comm = MPI.COMM_WORLD
sc = validate({"scene": {"t_end": 1.0}, "geometry": {"width": 0.08, "height": 0.16, "h": 0.01},
               "material": {"E": 1.0, "nu": 0.25, "rho": 1.0},
               "nucleation": {"enabled": True, "m": 4.0, "s0": 4e6, "s_min": 1.1e6, "A0": 0.01,
                              "seed": 7, "zone": 0.004}})
got = mirror.gather_mesh(Domain.from_scene(sc, comm))
if comm.rank == 0:
    x, cells, _, _ = got
    mesh = TriMesh(x, cells)
    be, _ = mesh.boundary_edges()
    fl = Flaws.in_body(Locator(mesh.x, mesh.cells), (mesh.x[be[:, 0]], mesh.x[be[:, 1]]),
                       0.004, sc.nucleation)
    np.savez(sys.argv[1], key=fl.key, x=fl.x, s=fl.sigma_bar)
