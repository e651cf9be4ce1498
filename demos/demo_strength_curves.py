# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Compressive strength and fracture angle of the effective-stress models
#
# Under uniaxial compression the crack forms on the plane where the effective stress first
# reaches the strength. With tensile strength s_bar and shear strength tau_bar = k s_bar:
#
# - l2: p_bar = 2 tau_bar at every k, on planes at 45 degrees to the load;
# - Mohr-Coulomb: p_bar = 2 s_bar k^2 (1 + sqrt(1 + 1/k^2)), at pi/4 - phi/2 (phi = atan k).
#
# The closed forms are checked here against a numerical search over plane orientations, and
# Fig. 5 of the paper (p_bar / tau_bar over k) is redrawn. `rockfrac strength` prints the same.

# +
import math
from pathlib import Path

import numpy as np
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401
from fenics_rockfrac.interface.strength import (
    compressive_strength,
    critical_plane,
    fracture_angle,
    model_parameters,
)

out = Path("out") / "demo_strength_curves"
sigma = np.array([[0.0, 0.0], [0.0, -1.0]])  # unit compression along y
rows = []
for k in (0.1, 0.3, 0.6, 1.0):
    for model in ("l2", "mc"):
        th, smax = critical_plane(sigma, model, **model_parameters(model, k))
        strength = 1.0 if model == "l2" else k  # l2: s_bar; MC matched: k s_bar
        angle = math.degrees(abs(math.pi / 2 - th))
        rows.append((k, model, strength / smax, compressive_strength(model, k), angle,
                     math.degrees(fracture_angle(model, k))))
if MPI.COMM_WORLD.rank == 0:
    print(" k    model  p_bar (search)  p_bar (closed)  angle (search)  angle (closed)")
    for k, m, ps, pc, a_s, a_c in rows:
        print(f"{k:4.1f}  {m:5s} {ps:14.6f} {pc:15.6f} {a_s:15.3f} {a_c:15.3f}")
for _, _, ps, pc, a_s, a_c in rows:
    assert abs(ps - pc) < 1e-6 * pc and abs(a_s - a_c) < 0.5
# -

# ## Fig. 5: p_bar / tau_bar against the friction coefficient

# +
ks = np.linspace(0.0, 1.0, 101)
l2 = np.full_like(ks, 2.0)
mc = 2.0 * (ks + np.sqrt(1.0 + ks**2))
if MPI.COMM_WORLD.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(5, 3.8), constrained_layout=True)
    ax.plot(ks, l2, label="l2")
    ax.plot(ks, mc, label="Mohr-Coulomb")
    ax.set_xlabel("k")
    ax.set_ylabel("p_bar / tau_bar")
    ax.legend()
    fig.savefig(out / "fig5.png", dpi=110)
    print(f"k = 0.3: l2 {compressive_strength('l2', 0.3):.4f}, MC "
          f"{compressive_strength('mc', 0.3):.4f} (times s_bar), MC angle "
          f"{math.degrees(fracture_angle('mc', 0.3)):.2f} deg; figure {out / 'fig5.png'}")
# -
