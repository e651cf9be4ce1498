"""Scenes: the TOML format, loading, ``--set`` overrides, validation and the built-ins.

A scene is a TOML file (or a built-in name, see ``rockfrac scenes``). Validation happens
before any mesh is built and raises :class:`~fenics_rockfrac.errors.SceneError` with a
one-line message naming the key, the value and what is allowed, including every combination
the chosen method does not support (:mod:`fenics_rockfrac.methods.registry`). The validated
scene is a frozen :class:`Scene` of dataclasses (:mod:`~fenics_rockfrac.scene.schema`, one
declaration per key) with every default filled in; ``rockfrac show NAME`` prints a built-in
as TOML and ``rockfrac schema`` the JSON Schema of the format.

Frozen dataclasses rather than pydantic models: the format needs only types, bounds and
choices per key plus a handful of cross-key checks, which fit in field metadata and a few
functions without a dependency, and the errors stay in the project's one-line form.

Keys (units SI):

- ``[scene]`` name (an identifier: letters, digits, '_', '-', '.'), description, t_end (s, > 0)
- ``[geometry]`` kind = "rectangle"; width, height, origin = [x0, y0]; h (target cell size);
  mesh = "unstructured" (gmsh) | "structured"; diagonal ("right", "left", "crossed") for
  structured meshes; splits_x, splits_y: lines embedded in the mesh (material boundaries);
  grading (unstructured rectangles, 1..1e4: the largest over the smallest cell size; h /
  grading at grading_point = [x, y], default the centre, growing linearly to h over 0.3
  max(width, height); 1 = uniform);
  or kind = "wellbore": a disc with a bore, centre origin, radius (bore), outer_radius (0: as
  far as the fastest wave gets by t_end, plus 2 h), h (size outside), h_bore (size at the bore,
  at most h); lengths (sides, radii, the ring's width, interface pieces) of at least 1e-6 m
- ``[material]`` E, nu, rho or lam, mu, rho; plane = "strain" | "stress";
  ``[[material.regions]]`` box = [x0, y0, x1, y1] with their own E, nu, rho (or lam, mu, rho)
- ``[[boundary]]`` side = left|right|bottom|top (rectangle) or bore|outer (wellbore), interval
  = [a, b] along the side (optional, rectangles),
  kind = free|traction|pressure|velocity|absorbing|symmetry|exact, value = [x, y]
  (traction or velocity), pressure (Pa, positive pushes inward), time = {kind = constant|ramp|
  smooth|ricker|table, ...} (ramp: t_ramp; smooth: C1 ramp over t_ramp from t0; ricker: f0,
  t0; table: t, value). A traction part may also carry a pressure, scaled by pressure_time
  (default: the same time function). An absorbing part may carry far_stress = [sxx, syy,
  sxy], the stress of the undisturbed rock outside (in-situ state). Sides not listed are free
  surfaces; where parts overlap the later one wins.
- ``[[source]]`` kind = point-force|explosive, x = [x, y], radius, force = [fx, fy] (N/m) or
  moment (N, isotropic moment M0), time = {...}. Where a side cuts the Gaussian: a symmetry
  side mirrors it, so a source centred on one is the half model of a source on the plane
  (half of it is applied, a point force must lie along the side); a free, absorbing or
  loaded side does not, and the cut is scaled back to the asked force or moment
  (:mod:`fenics_rockfrac.symmetry`)
- ``[initial]`` kind = rest|uniform|plane-wave; uniform: v = [vx, vy],
  sigma = [sxx, syy, sxy]; plane-wave: wave = P|S, angle (deg, direction of travel),
  amplitude (m/s, particle velocity), profile = sine|gaussian, wavelength (sine) or width
  (gaussian), x0 = [x, y] (a point on the initial front/centre); uniform states may take
  ``[[initial.regions]]`` box = [x0, y0, x1, y1] with their own v and sigma
- ``[numerics]`` degree (1..4), rk_order (3 | 4), cfl (0 < cfl <= 1, of the stability limit), dt
  (optional: a fixed step, refused above the limit), kernel = "c" (compiled bulk operator and
  mass, default) | "numpy" (their reference) | "ufl" (every term assembled by DOLFINx);
  method = "dg-rk" (default) | "dg-slab" (spacetime DG slabs of time degree q, implicit,
  solver = direct | iterative) | "cg-newmark" (CG P1/P2 displacement, time_scheme = newmark |
  generalized-alpha with rho_inf, mass = consistent | lumped); cfl may exceed 1 for the
  implicit methods (it stays a multiple of the explicit DG limit) | "asdg" (asynchronous
  spacetime DG by tent pitching, serial; cfl < 1 is the fraction of the causal front slope,
  dt > 0 the interval of the flat-front output times); lts = true (dg-rk, kernel c or numpy):
  clustered local time stepping, each cell group stepping near its own limit; lts_rate (2..8,
  default 2): the ratio of neighbouring clusters' steps; lts_clusters (0..30, 0 = as many as
  the grading needs): the most clusters at the start (fenics_rockfrac.timestepping.lts)
- ``[[interface]]`` a pre-existing interface (MODEL.md §4-§6): segment = [x0, y0, x1, y1] or
  polyline = [[x, y], ...] (meshed conformingly, rectangles and wellbores; inside the domain,
  not through the bore; interfaces may cross or meet, not overlap), D (initial damage), eta
  (initial contact fraction), k (friction),
  model (effective stress: l2 | mc | mc-cutoff | a registered name), strength (s_bar, Pa), c0
  (s_lo / s_bar), tau (s), a, beta (l2; 0 = 1/k), t_cut (mc-cutoff; 0 = strength / k),
  t_contact (contact relaxation time, s), pressure (crack-face pressure on the separated part,
  Pa) with time = {...}
- ``[nucleation]`` enabled, every (steps between checks), Weibull m, s0, s_min, A0, seed,
  model (effective stress), k, c0, tau, a (the damage law of nucleated cracks), min_angle
  (mesh-quality floor of the edge alignment, deg), max_per_check, max_speed (crack-tip speed
  limit, m/s; 0 = Rayleigh speed), angle_from (vertical | horizontal | radial: the reference
  of the reported crack angles) and center (of the radial reference)
- ``[[probes]]`` name (an identifier, unique), x = [x, y]
- ``[output]`` fields (fields.pvd + fields/*.vtu for ParaView or pyvista), every (steps between
  field outputs, 0 = end only),
  png, probe_every (steps), interface_interval (simulated seconds between the samples of
  interfaces.csv; 0 = every probe_every steps), checkpoint_every (steps) and
  checkpoint_seconds (wall time): a checkpoint.npz to continue with
  ``rockfrac run --resume DIR`` (methods with checkpoints)
"""

from fenics_rockfrac.errors import SceneError
from fenics_rockfrac.scene.schema import (
    Boundary,
    Geometry,
    Initial,
    Interface,
    MaterialSpec,
    Nucleation,
    Numerics,
    Output,
    Probe,
    Scene,
    Source,
    TimeFunction,
)
from fenics_rockfrac.scene.toml import (
    builtin_dir,
    builtin_names,
    builtin_text,
    load_scene,
    parse_set,
    scene_hash,
    scene_to_toml,
    scene_with,
)
from fenics_rockfrac.scene.validate import validate

__all__ = [
    "Boundary",
    "Geometry",
    "Initial",
    "Interface",
    "MaterialSpec",
    "Nucleation",
    "Numerics",
    "Output",
    "Probe",
    "Scene",
    "SceneError",
    "Source",
    "TimeFunction",
    "builtin_dir",
    "builtin_names",
    "builtin_text",
    "load_scene",
    "parse_set",
    "scene_hash",
    "scene_to_toml",
    "scene_with",
    "validate",
]
