# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Two blocks colliding at a fully damaged interface
#
# The built-in `bar-impact` scene: two granite blocks, each L = 0.1 m long, approach at
# v0 = 1 m/s each and meet at an interface with damage D = 1 (no cohesion, frictionless).
# Roller sides make the motion 1D uniaxial strain. The interface flux is the paper's target
# value: contact (the bonded Riemann solution in the normal direction) while the bonded normal
# traction is compressive and the gap closed, separation (free faces) otherwise. The closed
# form: the contact stress is -Z v0 (Z = rho c_d), contact lasts 2 L / c_d, and the blocks then
# separate with exchanged velocities.

# +
from pathlib import Path

import numpy as np
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401  (imports the MPI bootstrap before dolfinx)
from fenics_rockfrac.material import Material
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene

comm = MPI.COMM_WORLD
out = Path("out") / "demo_bar_impact"
scene = load_scene("bar-impact")
res = run_scene(scene, out, comm, progress=False)
# -

# ## Interface history against the closed form
#
# `interfaces.csv` is in long format: a row per sampled time and interface, with the columns
# t, interface (its index), length, mean_D, min_gap, mean_gap, max_gap, mean_sBn, mean_sn,
# mean_st. This scene has one interface (index 0), sampled at every step.

# +
rows = np.loadtxt(out / "interfaces.csv", delimiter=",", skiprows=1, ndmin=2)
with open(out / "interfaces.csv") as f:
    col = {name: i for i, name in enumerate(f.readline().strip().split(","))}
rows = rows[rows[:, col["interface"]] == 0]
t = rows[:, col["t"]]
s_n = rows[:, col["mean_sBn"]]  # mean bonded normal traction on the interface
max_gap = rows[:, col["max_gap"]]
rock = Material.from_young(65e9, 0.27, 2600.0)
L, v0 = 0.1, 1.0
contact = s_n < -0.5 * rock.Z_1 * v0
t_contact = t[contact].max()
probes = res.probes
v_left = probes.series("left-face", "vx")[-1]
v_right = probes.series("right-face", "vx")[-1]
e = res["energies"]
if comm.rank == 0:
    print(f"contact stress {s_n[2] / 1e6:8.3f} MPa   closed form {-rock.Z_1 * v0 / 1e6:8.3f} MPa")
    t_exact = 2 * L / rock.c_d
    print(f"contact time   {t_contact * 1e6:8.3f} us    closed form {t_exact * 1e6:8.3f} us")
    print(f"final face velocities {v_left:+.4f}, {v_right:+.4f} m/s (exchanged: -1, +1)")
    print(f"energy {e['total']:.4f} J/m of {e['initial']:.4f}; dissipated {e['dissipated']:.4f}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(6, 5), sharex=True, constrained_layout=True)
    ax[0].plot(t * 1e6, s_n / 1e6, label="interface, bonded normal traction")
    ax[0].axhline(-rock.Z_1 * v0 / 1e6, color="k", ls=":", label="-Z v0")
    ax[0].axvline(2 * L / rock.c_d * 1e6, color="k", ls="--", label="2L/c_d")
    ax[0].set_ylabel("MPa")
    ax[0].legend(fontsize=8)
    ax[1].plot(t * 1e6, max_gap * 1e6, label="gap (max)")
    ax[1].set_ylabel("gap (um)")
    ax[1].set_xlabel("t (us)")
    fig.savefig(out / "interface.png", dpi=110)
    print(f"figures in {out}/: interface.png, final.png")
assert abs(t_contact / (2 * L / rock.c_d) - 1) < 0.02
assert abs(v_left + v0) < 0.02 and abs(v_right - v0) < 0.02
# -
