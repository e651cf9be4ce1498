"""The speed-accuracy study's front problem measures what it claims."""

from mpi4py import MPI

from fenics_rockfrac.study import METHODS, run_front


def test_front_error_falls_with_h_for_dg_and_cg():
    methods = dict(METHODS)
    for label in ("DG-RK p=2", "CG-Newmark P2"):
        coarse = run_front(methods[label], 0.01, MPI.COMM_WORLD)
        fine = run_front(methods[label], 0.005, MPI.COMM_WORLD)
        assert fine["error"] < 0.7 * coarse["error"], label
        assert 0.0 <= fine["overshoot"] < 0.05  # the front is resolved, not ringing
