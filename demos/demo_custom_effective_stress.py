# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # A user-defined effective stress, plugged in without changing the library
#
# An effective stress is any function `s_eff(s1, tau, **params)` of the bonded normal traction
# s1 (tension positive) and the shear magnitude tau, written with the op namespace so that it
# evaluates on NumPy arrays (the damage update) and on UFL (forms) alike. Here: Griffith's
# parabolic envelope tau^2 = 4 T (T - s1), a curved envelope whose tensile strength T = s_bar
# is not tied to a friction coefficient (the paper's §6 asks for such envelopes). Written as an
# effective stress that equals s_bar on the envelope:
#
#     s_eff = (tau^2 + 4 s_bar s1) / (4 s_bar)
#
# Tensile strength s_bar, shear strength 2 s_bar, and the classical Griffith uniaxial
# compressive strength 8 s_bar, which the plane search below recovers.

# +
import math

import numpy as np
from mpi4py import MPI

import fenics_rockfrac  # noqa: F401
from fenics_rockfrac.interface.strength import critical_plane, register_effective_stress
from fenics_rockfrac.ops import ops_for
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate


def griffith(s1, tau, s_bar=1.0e6):
    """Griffith's parabolic envelope as an effective stress (equals s_bar on the envelope)."""
    ops_for(s1, tau)  # plain arithmetic: works for floats, NumPy arrays and UFL alike
    return (tau * tau + 4.0 * s_bar * s1) / (4.0 * s_bar)


register_effective_stress("griffith", griffith)
# -

# ## Its compressive strength and fracture angle, by the same plane search as the built-ins

# +
s_bar = 1.0e6
sigma = np.array([[0.0, 0.0], [0.0, -1.0]])  # unit uniaxial compression along y
# s_eff is not homogeneous in the load: find p_bar by bisection on the load level
lo, hi = 0.0, 100 * s_bar
for _ in range(200):
    mid = 0.5 * (lo + hi)
    _, s = critical_plane(mid * sigma, "griffith", s_bar=s_bar)
    lo, hi = (mid, hi) if s < s_bar else (lo, mid)
p_bar = 0.5 * (lo + hi)
th, _ = critical_plane(p_bar * sigma, "griffith", s_bar=s_bar)
angle = math.degrees(abs(math.pi / 2 - th))
if MPI.COMM_WORLD.rank == 0:
    print(f"Griffith envelope: p_bar = {p_bar / s_bar:.6f} s_bar (classical: 8), crack at "
          f"{angle:.2f} deg from the load (classical: 30)")
assert abs(p_bar / s_bar - 8.0) < 1e-6 and abs(angle - 30.0) < 0.5
# -

# ## The same name drives damage in a run
#
# A bar pulled at one end beyond the envelope's tensile strength, with a bonded interface in
# the middle whose `model = "griffith"`: the interface damages and opens.

# +
scene = validate({
    "scene": {"name": "custom-envelope", "t_end": 1.0e-4},
    "geometry": {"width": 0.2, "height": 0.02, "h": 0.005, "mesh": "structured"},
    "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
    "interface": [{"segment": [0.1, 0.0, 0.1, 0.02], "model": "griffith", "k": 0.3,
                   "strength": s_bar, "c0": 0.5, "tau": 2e-6}],
    "boundary": [{"side": "bottom", "kind": "symmetry"}, {"side": "top", "kind": "symmetry"},
                 {"side": "left", "kind": "velocity"},
                 {"side": "right", "kind": "traction", "value": [3.0 * s_bar, 0.0],
                  "time": {"kind": "smooth", "t_ramp": 2e-5}}],
    "numerics": {"degree": 1},
    "output": {"fields": False, "png": False},
})
res = run_scene(scene, None, MPI.COMM_WORLD, progress=False)
stats = res["interfaces"][0]
if MPI.COMM_WORLD.rank == 0:
    print(f"interface after the pull: mean D = {stats['mean_D']:.3f}, separated fraction "
          f"{stats['fraction_separated']:.3f}; model terms: {res['model']}")
assert stats["mean_D"] > 0.999 and stats["fraction_separated"] > 0.999
# -
