# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Extending the form from Python: a body force and a damping term
#
# The right-hand side of the DG system is a named sum of terms (volume, Riemann fluxes,
# boundary parts, sources). A `Term` adds one more from Python: a function that receives the
# state's velocity `v` and stress `sigma`, the test functions `w`, `tau`, the material, the
# measures and the time, and returns a UFL linear form. It also says where its energy goes:
# `"work"` (supplied from outside: counted in the work, so the energy balance and the health
# check follow it) or `"dissipation"` (taken out). Here we add gravity and mass-proportional
# (Rayleigh) damping to the built-in `plane-wave` scene and check that the energy budget still
# closes: what is left, `balance_residual`, is the Runge-Kutta time error.
#
# Run it with `python demos/demo_custom_terms.py` (or under `mpiexec -n 2`).

# +
from pathlib import Path

import numpy as np
import ufl
from fenics_rockfrac.forms.user import Extensions, FormContext, Term
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401  (imports the MPI bootstrap before dolfinx)
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene

comm = MPI.COMM_WORLD
out = Path("out") / "demo_custom_terms"
# -

# ## The terms
#
# Gravity is a body force rho g per unit volume, `rho g . w dx`; its power `rho g . v` is work
# done on the body. Mass-proportional damping with rate c is `-c rho v . w dx`; its power
# `-c rho |v|^2` is never positive: it dissipates. `ctx.mat.rho` is the density field of the
# scene (one value or one per cell).

# +
G = ufl.as_vector([0.0, -9.81e3])  # m/s^2: strong enough to show within the 0.09 ms run
C_DAMP = 2.0e3  # 1/s


def gravity(ctx: FormContext):
    return ctx.mat.rho * ufl.dot(G, ctx.w) * ctx.dx


def damping(ctx: FormContext):
    return -C_DAMP * ctx.mat.rho * ufl.dot(ctx.v, ctx.w) * ctx.dx


ext = Extensions(terms=(Term("gravity", gravity, energy="work"),
                        Term("damping", damping, energy="dissipation")))
# -

# ## The run
#
# `run_scene` takes the extensions; the summary lists the added terms in `model` and books
# the damping's energy under `energies.terms`.

# +
scene = load_scene("plane-wave", ["geometry.h=0.2", "numerics.degree=2"])
res = run_scene(scene, out, comm, progress=False, extensions=ext)
e = res["energies"]
if comm.rank == 0:
    print("terms:", [m for m in res["model"] if m.startswith("user:")])
    print(f"energy {e['total']:.6g} J = initial {e['initial']:.6g} + work {e['work']:.6g} "
          f"+ radiated {e['radiated']:.6g} - dissipated {e['dissipated']:.6g} "
          f"(damping {e['terms']['damping']:.6g}); balance residual "
          f"{e['balance_residual']:.2e} J")
# -

# The damping dissipates and gravity works. What is left of the budget is the time error of
# RK4 (the step is half the explicit limit, about 5 parts per million of the energy moved):
# halving the step divides it by about 2^4.

# +
assert e["terms"]["damping"] > 0 and e["work"] > 0
half = run_scene(load_scene("plane-wave", ["geometry.h=0.2", "numerics.degree=2",
                                           "numerics.cfl=0.25"]), None, comm, progress=False,
                 extensions=ext)["energies"]
rate = np.log2(abs(e["balance_residual"]) / abs(half["balance_residual"]))
if comm.rank == 0:
    print(f"balance residual at half the step: {half['balance_residual']:.2e} J, observed "
          f"order {rate:.2f} (RK4: 4)")
assert rate > 3.5
# -

# ## The budget over time
#
# energy.csv holds the budget at every step; the figure shows that the energy follows initial
# + work + radiated - dissipated.

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, kin, strain, work, rad, dis = res.history.T
    fig, ax = plt.subplots(figsize=(6, 3.8), constrained_layout=True)
    ax.plot(1e3 * t, kin + strain, label="energy")
    ax.plot(1e3 * t, (kin + strain)[0] + work + rad - dis, "--", label="initial + work + "
            "radiated - dissipated")
    ax.plot(1e3 * t, work, label="work (gravity)")
    ax.plot(1e3 * t, dis, label="dissipated (damping + upwind)")
    ax.set_xlabel("t (ms)")
    ax.set_ylabel("J (per m of thickness)")
    ax.legend(fontsize=8)
    fig.savefig(out / "budget.png", dpi=110)
    print(f"wrote {out / 'summary.json'}, {out / 'budget.png'}")
# -
