"""Helper for test_cracks: an error inside rank 0's serial check is raised on every rank."""

from mpi4py import MPI

import fenics_rockfrac  # noqa: F401
from fenics_rockfrac.cracks import network
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene


def broken(self, t, y, fields, carry=None):
    raise ValueError("injected failure in the serial check")


network.CrackNetwork.check = broken
sc = load_scene("compression-rectangle", ["geometry.h=0.02", "scene.t_end=5e-6",
                                          "output.png=false", "output.fields=false"])
try:
    run_scene(sc, None, MPI.COMM_WORLD, progress=False)
except ValueError as e:
    print(f"rank {MPI.COMM_WORLD.rank} raised: {e}", flush=True)
