# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # A rectangle under dynamic compression: the A0 sweep of paper Fig. 7
#
# The built-in `compression-rectangle` scene (paper section 5.2): a 0.08 m x 0.16 m block,
# compressive traction ramped to 2.5 MPa over 10 us on top and bottom. Cracks nucleate where
# the effective stress on the most critical plane reaches the vertex's Weibull strength
# (m = 4, s0 = 4 MPa, s_min = 1.1 MPa) and grow along that plane, the mesh being modified so
# that element edges follow them. We sweep the Weibull reference area A0 = 1, 0.1, 0.01,
# 0.001 m^2 for the l2 and Mohr-Coulomb effective stresses, as in Fig. 7, and assemble the
# eight crack networks (coloured by damage D) in one panel.
#
# Expected (paper): more nucleations as A0 falls (lower strengths), crack angles near 45 deg
# (l2) and 36.65 deg (MC) from the vertical loading axis. One seed is one sample; for the
# trends with their scatter use `rockfrac ensemble compression-rectangle --seeds N --sweep
# nucleation.A0=1,0.1,0.01,0.001`.
#
# `python demo_compression_rectangle.py --quick` runs a coarser mesh to 25 us (half a minute);
# without it, the scene's default size to 150 us (several minutes). Serial here: the sweep runs
# its eight scenes one after another on one rank (a run on several ranks gives the same
# network, tests/test_cracks.py).

# +
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401  (imports the MPI bootstrap before dolfinx)
from fenics_rockfrac.cracks.stats import draw_network, mesh_triangulation
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import load_scene, validate

quick = "--quick" in sys.argv
out = Path("out") / "demo_compression_rectangle"
A0s = [1.0, 0.1, 0.01, 0.001]
models = ["l2", "mc"]
results = {}
for model in models:
    for A0 in A0s:
        sc = load_scene("compression-rectangle").to_dict()
        sc["nucleation"].update({"model": model, "A0": A0})
        sc["output"].update({"fields": False, "png": False})
        if quick:
            sc["geometry"]["h"] = 0.01
            sc["scene"]["t_end"] = 2.5e-5
        res = run_scene(validate(sc), out / f"{model}-A0={A0:g}", MPI.COMM_SELF, progress=False)
        results[model, A0] = res
        a = res["crack_angle_deg"]["median_abs"]
        print(f"{model:3s} A0 = {A0:6g}: {res['nucleations']:3d} nucleations, "
              f"{res['crack_segments']:4d} segments, median |angle| "
              f"{'-' if a is None else f'{a:.2f}'} deg (predicted "
              f"{res['predicted_angle_deg']:.2f}), D = 1 on "
              f"{100 * res['fully_damaged_fraction']:.0f} % of the length")
# -

# ## The Figure-7-like panel

# +
fig, axes = plt.subplots(2, 4, figsize=(11, 6.6), constrained_layout=True)
for i, model in enumerate(models):
    for j, A0 in enumerate(A0s):
        res = results[model, A0]
        ax = axes[i, j]
        lc = draw_network(ax, mesh_triangulation(res.method.space), res.crack_table, "D")
        ax.set_title(f"{model}, A0 = {A0:g} m$^2$\n{res['nucleations']} nucleations",
                     fontsize=9)
fig.colorbar(lc, ax=axes, label="damage D", shrink=0.6)
fig.savefig(out / "fig7.png", dpi=130)
print(f"wrote {out / 'fig7.png'}")
# -

# ## What the sweep shows
#
# The number of nucleations grows as A0 falls, for both models, and the crack angles sit at
# the closed-form ones.

# +
for model in models:
    counts = [results[model, A0]["nucleations"] for A0 in A0s]
    assert counts[-1] > counts[0], (model, counts)
    med = results[model, A0s[-1]]["crack_angle_deg"]["median_abs"]
    want = results[model, A0s[-1]]["predicted_angle_deg"]
    assert abs(med - want) < 5.0, (model, med, want)
    print(f"{model}: nucleations {counts} for A0 = {A0s}; median |angle| {med:.2f} deg vs "
          f"{want:.2f}")
# -
