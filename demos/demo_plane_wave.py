# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # A plane wave and its exact solution
#
# This demo runs the built-in `plane-wave` scene: a plane P wave crossing a 1 m square of
# granite-like rock (E = 65 GPa, nu = 0.27, rho = 2600 kg/m^3), discretised with discontinuous
# Galerkin elements whose facet fluxes are the exact elastodynamic Riemann solution. Every side
# takes the exact solution as its exterior state, so the only error is the DG error, and we
# can watch it fall as the mesh is refined: at degree p the energy-norm error falls like
# h^(p+1).
#
# Run it with `make demo`, or `python demos/demo_plane_wave.py`, or under MPI with
# `mpiexec -n 2 python demos/demo_plane_wave.py`.

# +
from pathlib import Path

import numpy as np
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401  (imports the MPI bootstrap before dolfinx)
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene

comm = MPI.COMM_WORLD
out = Path("out") / "demo_plane_wave"
# -

# ## The scene
#
# `rockfrac show plane-wave` prints it as TOML; here we load it and override the degree and
# the mesh size with the same `key=value` strings the command line takes.

# +
degree = 2
sizes = [0.2, 0.1, 0.05]
errors = []
for h in sizes:
    scene = load_scene("plane-wave", [f"numerics.degree={degree}", f"geometry.h={h}"])
    last = h == sizes[-1]
    summary = run_scene(scene, out if last else None, comm, progress=False)
    errors.append(summary["error_energy_rel"])
    if comm.rank == 0:
        print(f"h = {h:5.3f} m: {summary['cells']:5d} cells, {summary['steps']:4d} steps, "
              f"relative energy-norm error {errors[-1]:.3e}")
# -

# ## Observed order of convergence
#
# The energy-norm error at the final time against the exact plane wave. For p = 2 the rate
# should approach 3.

# +
e = np.array(errors)
rates = np.log2(e[:-1] / e[1:])
if comm.rank == 0:
    print("observed rates:", ", ".join(f"{r:.2f}" for r in rates))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4), constrained_layout=True)
    ax.loglog(sizes, e, "o-", label=f"DG p = {degree}")
    ax.loglog(sizes, e[0] * (np.array(sizes) / sizes[0]) ** (degree + 1), "k--",
              label=f"h^{degree + 1}")
    ax.set_xlabel("mesh size h (m)")
    ax.set_ylabel("relative energy-norm error")
    ax.legend()
    ax.set_title("plane P wave, exact Riemann fluxes")
    fig.savefig(out / "convergence.png", dpi=110)
    print(f"figures in {out}/: convergence.png, final.png; fields in {out}/fields.pvd")
assert rates[-1] > degree + 0.5
# -

# The finest run also wrote `fields.pvd` (open it in ParaView or with `pyvista.read`),
# `final.png`, `probes.csv` (velocity and stress at the centre over time) and `summary.json`
# with the energy budget.
