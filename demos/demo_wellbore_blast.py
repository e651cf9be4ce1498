# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # A blast in a wellbore: l2 against Mohr-Coulomb (paper Figs. 12-15)
#
# The built-in `wellbore-blast` scene (paper section 5.3): a bore of diameter 0.30 m in rock
# under hydrostatic in-situ compression 2.425 MPa, the run starting in that equilibrium. The
# wall pressure ramps to 27.5 MPa in 750 ns. The outer boundary absorbs against the in-situ
# state and sits only as far out as the P wave gets by t_end. Cracks nucleate (Weibull m = 4,
# s0 = 4 MPa, s_min = 0.5 MPa, A0 = 0.1 m^2) and grow along the critical planes. Angles are
# measured from the radial direction.
#
# Expected (paper): a zone of nearly uniform full damage, contact and slip next to the bore;
# cracks running beyond it with little damage; MC cracks slightly steeper and more spread.
#
# `python demo_wellbore_blast.py --quick` uses a coarse mesh to 30 us (under a minute);
# without it the scene's default to 57.5 us (a few minutes per model). Serial only.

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
out = Path("out") / "demo_wellbore_blast"
results = {}
for model in ("l2", "mc"):
    sc = load_scene("wellbore-blast").to_dict()
    sc["nucleation"]["model"] = model
    sc["output"].update({"fields": False, "png": not quick})
    if quick:
        sc["geometry"].update({"h": 0.04, "h_bore": 0.012})
        sc["scene"]["t_end"] = 3e-5
        sc["numerics"]["cfl"] = 0.5  # the coarse cells' step would take the 750 ns ramp in 3
        sc["probes"] = [p for p in sc["probes"] if p["x"][0] < 0.2 + 1e-9]
    res = run_scene(validate(sc), out / model, MPI.COMM_SELF, progress=False)
    results[model] = res
    ang = res["crack_angle_deg"]
    print(f"{model}: {res['nucleations']} nucleations, {res['crack_segments']} segments, "
          f"crack length {res['crack_length']:.3f} m, D = 1 on "
          f"{100 * res['fully_damaged_fraction']:.0f} %, sliding on "
          f"{100 * res['sliding_fraction']:.0f} %, |angle from radial| median "
          f"{ang['median_abs']:.1f} deg, std {ang['std']:.1f} deg")
# -

# ## The two networks side by side, coloured by D and by the slip weight a_SL

# +
fig, axes = plt.subplots(2, 2, figsize=(9.5, 9), constrained_layout=True)
for j, model in enumerate(("l2", "mc")):
    for i, key in enumerate(("D", "a_SL")):
        res = results[model]
        lc = draw_network(axes[i, j], mesh_triangulation(res.method.space), res.crack_table, key)
        axes[i, j].set_title(f"{model}: {key}", fontsize=10)
        fig.colorbar(lc, ax=axes[i, j], shrink=0.7)
fig.savefig(out / "l2_vs_mc.png", dpi=130)
print(f"wrote {out / 'l2_vs_mc.png'}")
# -

# ## Checks
#
# Both models crack around the bore, the energy balance closes with the remeshing losses
# counted, and the mesh keeps its quality floor, or the run reports the checks after which it
# could not (`limits_hit["quality"]`: a crack meeting another, or the boundary, at a shallow
# angle leaves a cell whose three vertices are all held by cracks).

# +
for model, res in results.items():
    e = res["energies"]
    assert res["nucleations"] > 0, model
    assert abs(e["balance_residual"]) < 1e-3 * (e["initial"] + e["work"]), model
    quality = res["limits_hit"].get("quality", 0)
    assert res["min_angle_deg"] >= res["min_angle_floor_deg"] or quality > 0, model
    print(f"{model}: balance residual {e['balance_residual']:.3g} J of "
          f"{e['initial'] + e['work']:.4g} J supplied; smallest angle "
          f"{res['min_angle_deg']:.2f} deg (floor {res['min_angle_floor_deg']:g}; "
          f"{quality} checks left a cell below it); limits hit {res['limits_hit']}")
# -
