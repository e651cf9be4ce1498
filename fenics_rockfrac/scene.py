"""Scenes: the TOML schema, loading, ``--set`` overrides, validation and the built-ins.

A scene is a TOML file (or a built-in name, see ``rockfrac scenes``). Validation happens
before any mesh is built and raises :class:`SceneError` with a one-line message naming the
key, the value and what is allowed. The validated scene is a plain nested dict with every
default filled in; ``rockfrac show NAME`` prints a built-in as TOML.

Keys (units SI):

- ``[scene]`` name, description, t_end (s, > 0)
- ``[geometry]`` kind = "rectangle"; width, height, origin = [x0, y0]; h (target cell size);
  mesh = "unstructured" (gmsh) | "structured"; diagonal ("right", "left", "crossed") for
  structured meshes; splits_x, splits_y: lines embedded in the mesh (material boundaries);
  or kind = "wellbore": a disc with a bore, centre origin, radius (bore), outer_radius (0: as
  far as the fastest wave gets by t_end, plus 2 h), h (size outside), h_bore (size at the bore)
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
  moment (N, isotropic moment M0), time = {...}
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
  dt > 0 the interval of the flat-front output times)
- ``[[interface]]`` a pre-existing interface (MODEL.md §4-§6): segment = [x0, y0, x1, y1] or
  polyline = [[x, y], ...] (meshed conformingly), D (initial damage), eta (initial contact
  fraction), k (friction),
  model (effective stress: l2 | mc | mc-cutoff | a registered name), strength (s_bar, Pa), c0
  (s_lo / s_bar), tau (s), a, beta (l2; 0 = 1/k), t_cut (mc-cutoff; 0 = strength / k),
  t_contact (contact relaxation time, s), pressure (crack-face pressure on the separated part,
  Pa) with time = {...}
- ``[nucleation]`` enabled, every (steps between checks), Weibull m, s0, s_min, A0, seed,
  model (effective stress), k, c0, tau, a (the damage law of nucleated cracks), min_angle
  (mesh-quality floor of the edge alignment, deg), max_per_check, max_speed (crack-tip speed
  limit, m/s; 0 = Rayleigh speed), angle_from (vertical | horizontal | radial: the reference
  of the reported crack angles) and center (of the radial reference); serial only for now
- ``[[probes]]`` name, x = [x, y]
- ``[output]`` fields (VTX for ParaView), every (steps between field outputs, 0 = end only),
  png, probe_every (steps), checkpoint_every (steps) and checkpoint_seconds (wall time): a
  checkpoint.npz to continue with ``rockfrac run --resume DIR`` (dg-rk and dg-slab)
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Callable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["SceneError", "builtin_names", "load_scene", "parse_set", "scene_to_toml", "validate"]


class SceneError(ValueError):
    """A scene is invalid; the message names the key and what is allowed."""


# --- schema ---------------------------------------------------------------------------------
# A field is (type, default, check, help); default REQUIRED means the key must be given.

REQUIRED = object()
Num = (int, float)


def _pos(x: float) -> bool:
    return x > 0


def _nonneg(x: float) -> bool:
    return x >= 0


def _printable(k: Any) -> str:
    """A key as typed, or its repr when it holds characters that would break the line."""
    k = str(k)
    return k if k.isprintable() else repr(k)


def _vec2(x: Any) -> bool:
    return isinstance(x, list) and len(x) == 2 and all(_isnum(c) for c in x)


def _isnum(x: Any) -> bool:
    return isinstance(x, Num) and not isinstance(x, bool) and math.isfinite(x)


def _asdg_check(sc: dict[str, Any]) -> None:
    """What the aSDG solver supports so far (fenics_rockfrac.asdg)."""
    from fenics_rockfrac.asdg import SUPPORTED_BOUNDARIES

    cfl = sc["numerics"]["cfl"]
    if not cfl < 1:
        raise SceneError(f"numerics.cfl = {cfl:g}: for method 'asdg' it is the fraction of the "
                         "causal front slope; use 0 < cfl < 1")
    if sc["source"]:
        raise SceneError("numerics.method = 'asdg' does not support [[source]] yet")
    for i, itf in enumerate(sc["interface"]):
        if itf["pressure"] != 0:
            raise SceneError(f"interface[{i}].pressure: method 'asdg' does not support "
                             "crack-face pressure yet")
    if sc["nucleation"]["enabled"]:
        raise SceneError("numerics.method = 'asdg' does not support nucleation yet")
    for i, b in enumerate(sc["boundary"]):
        if b["kind"] not in SUPPORTED_BOUNDARIES:
            raise SceneError(f"boundary[{i}].kind = {b['kind']!r}: method 'asdg' supports "
                             + ", ".join(repr(k) for k in SUPPORTED_BOUNDARIES))


def _choice(*allowed: str) -> tuple[Callable[[Any], bool], str]:
    return (lambda x: x in allowed), "one of " + ", ".join(repr(a) for a in allowed)


F = tuple[Any, Any, Callable[[Any], bool] | None, str]


def _f(typ: Any, default: Any = REQUIRED, check: Any = None, allowed: str = "") -> F:
    if isinstance(check, tuple):
        check, allowed = check
    return (typ, default, check, allowed)


TIME = {
    "kind": _f(str, "constant", _choice("constant", "ramp", "smooth", "ricker", "table")),
    "t_ramp": _f(Num, 0.0, _nonneg, ">= 0 (s)"),
    "f0": _f(Num, 0.0, _nonneg, ">= 0 (Hz)"),
    "t0": _f(Num, 0.0),
    "t": _f(list, None),
    "value": _f(list, None),
}

SCHEMA: dict[str, Any] = {
    "scene": {
        "name": _f(str, "unnamed"),
        "description": _f(str, ""),
        "t_end": _f(Num, REQUIRED, _pos, "> 0 (s)"),
    },
    "geometry": {
        "kind": _f(str, "rectangle", _choice("rectangle", "wellbore")),
        "radius": _f(Num, 0.15, _pos, "> 0 (m; wellbore: the bore radius)"),
        "outer_radius": _f(Num, 0.0, _nonneg, ">= 0 (m; wellbore; 0: as far as the waves "
                           "get by t_end)"),
        "h_bore": _f(Num, 0.0, _nonneg, ">= 0 (m; wellbore: size at the bore, 0: h)"),
        "width": _f(Num, 1.0, _pos, "> 0 (m)"),
        "height": _f(Num, 1.0, _pos, "> 0 (m)"),
        "origin": _f(list, [0.0, 0.0], _vec2, "[x0, y0]"),
        "h": _f(Num, 0.1, _pos, "> 0 (m)"),
        "mesh": _f(str, "unstructured", _choice("unstructured", "structured")),
        "diagonal": _f(str, "right", _choice("right", "left", "crossed")),
        "splits_x": _f(list, []),
        "splits_y": _f(list, []),
    },
    "material": {
        "E": _f(Num, None),
        "nu": _f(Num, None),
        "rho": _f(Num, REQUIRED),
        "lam": _f(Num, None),
        "mu": _f(Num, None),
        "plane": _f(str, "strain", _choice("strain", "stress")),
        "regions": [
            {
                "box": _f(list, REQUIRED),
                "E": _f(Num, None),
                "nu": _f(Num, None),
                "rho": _f(Num, REQUIRED),
                "lam": _f(Num, None),
                "mu": _f(Num, None),
            }
        ],
    },
    "boundary": [
        {
            "side": _f(str, REQUIRED, _choice("left", "right", "bottom", "top", "bore",
                                              "outer")),
            "interval": _f(list, None),
            "kind": _f(
                str,
                REQUIRED,
                _choice("free", "traction", "pressure", "velocity", "absorbing", "symmetry",
                        "exact"),
            ),
            "value": _f(list, [0.0, 0.0], _vec2, "[x, y]"),
            "far_stress": _f(list, [0.0, 0.0, 0.0]),
            "pressure": _f(Num, 0.0),
            "time": TIME,
            "pressure_time": {**TIME, "kind": _f(str, "same", _choice(
                "same", "constant", "ramp", "smooth", "ricker", "table"))},
        }
    ],
    "source": [
        {
            "kind": _f(str, REQUIRED, _choice("point-force", "explosive")),
            "x": _f(list, REQUIRED, _vec2, "[x, y]"),
            "radius": _f(Num, REQUIRED, _pos, "> 0 (m)"),
            "force": _f(list, [0.0, 0.0], _vec2, "[fx, fy]"),
            "moment": _f(Num, 0.0),
            "time": TIME,
        }
    ],
    "initial": {
        "kind": _f(str, "rest", _choice("rest", "uniform", "plane-wave")),
        "v": _f(list, [0.0, 0.0], _vec2, "[vx, vy]"),
        "sigma": _f(list, [0.0, 0.0, 0.0]),
        "wave": _f(str, "P", _choice("P", "S")),
        "angle": _f(Num, 0.0),
        "amplitude": _f(Num, 1.0),
        "profile": _f(str, "sine", _choice("sine", "gaussian")),
        "wavelength": _f(Num, 1.0, _pos, "> 0 (m)"),
        "width": _f(Num, 0.1, _pos, "> 0 (m)"),
        "x0": _f(list, [0.0, 0.0], _vec2, "[x, y]"),
        "regions": [
            {
                "box": _f(list, REQUIRED),
                "v": _f(list, [0.0, 0.0], _vec2, "[vx, vy]"),
                "sigma": _f(list, [0.0, 0.0, 0.0]),
            }
        ],
    },
    "numerics": {
        "degree": _f(int, 2, lambda p: 1 <= p <= 4, "an integer 1..4"),
        "rk_order": _f(int, 4, lambda k: k in (3, 4), "3 or 4"),
        "cfl": _f(Num, 0.5, lambda c: 0 < c <= 1000, "0 < cfl (fraction of the explicit limit;"
                  " <= 1 for dg-rk)"),
        "dt": _f(Num, 0.0, _nonneg, ">= 0 (s; 0 = from cfl)"),
        "kernel": _f(str, "c", _choice("c", "numpy", "ufl")),
        "method": _f(str, "dg-rk", _choice("dg-rk", "dg-slab", "cg-newmark", "asdg")),
        "q": _f(int, 1, lambda q: 0 <= q <= 3, "an integer 0..3"),
        "solver": _f(str, "direct", _choice("direct", "iterative")),
        "time_scheme": _f(str, "newmark", _choice("newmark", "generalized-alpha")),
        "rho_inf": _f(Num, 0.8, lambda r: 0 <= r <= 1, "0 <= rho_inf <= 1"),
        "mass": _f(str, "consistent", _choice("consistent", "lumped")),
    },
    "interface": [
        {
            "name": _f(str, ""),
            "segment": _f(list, None),
            "polyline": _f(list, None),
            "D": _f(Num, 0.0, lambda x: 0 <= x <= 1, "0 <= D <= 1"),
            "eta": _f(Num, 1.0, lambda x: 0 <= x <= 1, "0 <= eta <= 1"),
            "k": _f(Num, 0.3, lambda x: 0 <= x <= 10, "0 <= k <= 10"),
            "model": _f(str, "mc"),
            "strength": _f(Num, 1.0e6, _pos, "> 0 (Pa)"),
            "c0": _f(Num, 0.5, lambda x: 0 <= x < 1, "0 <= c0 < 1"),
            "tau": _f(Num, 1.0e-6, _pos, "> 0 (s)"),
            "a": _f(Num, 10.0, _pos, "> 0"),
            "beta": _f(Num, 0.0, _nonneg, ">= 0 (0: 1/k, matched to MC)"),
            "t_cut": _f(Num, 0.0, _nonneg, ">= 0 (Pa; 0: strength / k)"),
            "t_contact": _f(Num, 0.0, _nonneg, ">= 0 (s)"),
            "pressure": _f(Num, 0.0),
            "time": TIME,
        }
    ],
    "nucleation": {
        "enabled": _f(bool, False),
        "every": _f(int, 10, _pos, ">= 1 steps"),
        "m": _f(Num, 4.0, _pos, "> 0"),
        "s0": _f(Num, 4.0e6, _pos, "> 0 (Pa)"),
        "s_min": _f(Num, 1.1e6, _nonneg, ">= 0 (Pa)"),
        "A0": _f(Num, 0.1, _pos, "> 0 (m^2)"),
        "seed": _f(int, 0, _nonneg, ">= 0"),
        "model": _f(str, "mc"),
        "k": _f(Num, 0.3, lambda x: 0 <= x <= 10, "0 <= k <= 10"),
        "c0": _f(Num, 0.5, lambda x: 0 <= x < 1, "0 <= c0 < 1"),
        "tau": _f(Num, 1.0e-6, _pos, "> 0 (s)"),
        "a": _f(Num, 10.0, _pos, "> 0"),
        "min_angle": _f(Num, 15.0, lambda x: 0 < x < 60, "0 < min_angle < 60 (deg)"),
        "max_per_check": _f(int, 5, _pos, ">= 1"),
        "max_speed": _f(Num, 0.0, _nonneg, ">= 0 (m/s; 0: the Rayleigh speed)"),
        "angle_from": _f(str, "vertical", _choice("vertical", "horizontal", "radial")),
        "center": _f(list, None, _vec2, "[x, y]"),
    },
    "probes": [{"name": _f(str, REQUIRED), "x": _f(list, REQUIRED, _vec2, "[x, y]")}],
    "output": {
        "fields": _f(bool, True),
        "every": _f(int, 0, _nonneg, ">= 0 steps"),
        "png": _f(bool, True),
        "probe_every": _f(int, 1, _pos, ">= 1 steps"),
        "checkpoint_every": _f(int, 0, _nonneg, ">= 0 steps (0: off)"),
        "checkpoint_seconds": _f(Num, 0.0, _nonneg, ">= 0 s of wall time (0: off)"),
    },
}

LIST_SECTIONS = ("boundary", "source", "probes", "interface")


def _typename(t: Any) -> str:
    if t is Num:
        return "a number"
    return {str: "a string", int: "an integer", bool: "true/false", list: "a list"}.get(t, str(t))


def _check_field(key: str, value: Any, spec: F) -> Any:
    typ, _, check, allowed = spec
    if typ is Num:
        ok = _isnum(value)
    elif typ is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif typ is float:
        ok = _isnum(value)
    else:
        ok = isinstance(value, typ)
    if not ok:
        raise SceneError(f"{key} = {value!r}: expected {_typename(typ)}")
    if check is not None and not check(value):
        raise SceneError(f"{key} = {value!r}: allowed {allowed or 'values listed in the docs'}")
    return float(value) if typ is Num else value


def _validate_table(prefix: str, data: Any, schema: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(data, Mapping):
        raise SceneError(f"{prefix} = {data!r}: expected a table")
    unknown = [k for k in data if k not in schema]
    if unknown:
        k = unknown[0]
        raise SceneError(
            f"unknown key {prefix + '.' if prefix else ''}{_printable(k)}; allowed: "
            f"{', '.join(schema)}"
        )
    out: dict[str, Any] = {}
    for k, spec in schema.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(spec, dict):
            out[k] = _validate_table(key, data.get(k, {}), spec)
        elif isinstance(spec, list):
            items = data.get(k, [])
            if not isinstance(items, list):
                raise SceneError(f"{key}: expected a list of tables ([[{key}]])")
            out[k] = [_validate_table(f"{key}[{i}]", it, spec[0]) for i, it in enumerate(items)]
        elif k in data and data[k] is not None:  # None: absent (validation is idempotent)
            out[k] = _check_field(key, data[k], spec)
        elif spec[1] is REQUIRED:
            raise SceneError(f"missing key {key} ({_typename(spec[0])}"
                             + (f", {spec[3]}" if spec[3] else "") + ")")
        else:
            out[k] = copy.deepcopy(spec[1])
    return out


def _material_check(key: str, m: Mapping[str, Any]) -> None:
    from fenics_rockfrac.material import Material, MaterialError

    young = m.get("E") is not None or m.get("nu") is not None
    lame = m.get("lam") is not None or m.get("mu") is not None
    if young == lame:
        raise SceneError(f"{key}: give either E and nu, or lam and mu (with rho)")
    try:
        if young:
            if m.get("E") is None or m.get("nu") is None:
                raise SceneError(f"{key}: E and nu must both be given")
            Material.from_young(m["E"], m["nu"], m["rho"])
        else:
            if m.get("lam") is None or m.get("mu") is None:
                raise SceneError(f"{key}: lam and mu must both be given")
            Material.from_lame(m["lam"], m["mu"], m["rho"])
    except MaterialError as e:
        msg = str(e).replace("material", key, 1)
        raise SceneError(msg) from None


def _time_check(key: str, t: Mapping[str, Any]) -> None:
    if t["kind"] == "ricker" and t["f0"] <= 0:
        raise SceneError(f"{key}.f0 = {t['f0']}: a ricker time function needs f0 > 0 (Hz)")
    if t["kind"] == "table":
        tt, vv = t["t"], t["value"]
        if not (isinstance(tt, list) and isinstance(vv, list) and len(tt) == len(vv) >= 2):
            raise SceneError(f"{key}: a table needs lists t and value of equal length >= 2")
        if not all(_isnum(x) for x in tt + vv):
            raise SceneError(f"{key}: table entries must be numbers")
        if any(b <= a for a, b in zip(tt, tt[1:], strict=False)):
            raise SceneError(f"{key}.t: times must increase strictly")


def validate(data: Mapping[str, Any]) -> dict[str, Any]:
    """Validate a raw scene dict and fill in defaults.

    Raises:
        SceneError: naming the first offending key.
    """
    sc = _validate_table("", data, SCHEMA)
    g = sc["geometry"]
    x0, y0 = g["origin"]
    W, H = g["width"], g["height"]
    sides = ("left", "right", "bottom", "top")
    if g["kind"] == "wellbore":
        R = g["outer_radius"]
        if R and R <= g["radius"]:
            raise SceneError(f"geometry.outer_radius = {R}: must exceed geometry.radius = "
                             f"{g['radius']} (or 0: from t_end)")
        R = R or 1e300  # validated in full once the wave speed is known
        x0, y0, W, H = x0 - R, y0 - R, 2 * R, 2 * R
        sides = ("bore", "outer")
    for i, b in enumerate(sc["boundary"]):
        if b["side"] not in sides:
            raise SceneError(f"boundary[{i}].side = {b['side']!r}: a {g['kind']} has sides "
                             + ", ".join(sides))
        if g["kind"] == "wellbore" and b["interval"] is not None:
            raise SceneError(f"boundary[{i}].interval: not available on a wellbore's sides")
        fs = b["far_stress"]
        if not (isinstance(fs, list) and len(fs) == 3 and all(_isnum(c) for c in fs)):
            raise SceneError(f"boundary[{i}].far_stress = {fs!r}: expected [sxx, syy, sxy] (Pa)")
    for name, lo, hi in (("splits_x", x0, x0 + W), ("splits_y", y0, y0 + H)):
        for c in g[name]:
            if not _isnum(c) or not lo < c < hi:
                raise SceneError(f"geometry.{name} entry {c!r}: must lie strictly inside "
                                 f"({lo}, {hi})")
    if g["kind"] == "rectangle" and g["h"] > max(W, H):
        raise SceneError(f"geometry.h = {g['h']}: must not exceed the domain size {max(W, H)}")
    _material_check("material", sc["material"])
    o = sc["output"]
    if sc["numerics"]["method"] == "cg-newmark" and (o["checkpoint_every"]
                                                     or o["checkpoint_seconds"]):
        key = "checkpoint_every" if o["checkpoint_every"] else "checkpoint_seconds"
        raise SceneError(f"output.{key}: checkpoints cover methods dg-rk and dg-slab, not "
                         "cg-newmark")
    for i, r in enumerate(sc["material"]["regions"]):
        key = f"material.regions[{i}]"
        if not (len(r["box"]) == 4 and all(_isnum(c) for c in r["box"])
                and r["box"][0] < r["box"][2] and r["box"][1] < r["box"][3]):
            raise SceneError(f"{key}.box = {r['box']!r}: expected [x0, y0, x1, y1], x0<x1, y0<y1")
        _material_check(key, r)
    side_len = {"left": H, "right": H, "bottom": W, "top": W}
    side_lo = {"left": y0, "right": y0, "bottom": x0, "top": x0}
    has_exact = sc["initial"]["kind"] == "plane-wave"
    for i, b in enumerate(sc["boundary"]):
        key = f"boundary[{i}]"
        _time_check(key + ".time", b["time"])
        if b["pressure_time"]["kind"] != "same":
            _time_check(key + ".pressure_time", b["pressure_time"])
        iv = b["interval"]
        if iv is not None:
            lo, L = side_lo[b["side"]], side_len[b["side"]]
            if not (len(iv) == 2 and all(_isnum(c) for c in iv) and lo <= iv[0] < iv[1] <= lo + L):
                raise SceneError(f"{key}.interval = {iv!r}: expected [a, b] with "
                                 f"{lo} <= a < b <= {lo + L} along side {b['side']}")
        if b["kind"] == "exact" and not has_exact:
            raise SceneError(f"{key}.kind = 'exact' needs initial.kind = 'plane-wave'"
                             f" (got {sc['initial']['kind']!r})")
    for i, s in enumerate(sc["source"]):
        _time_check(f"source[{i}].time", s["time"])
    if sc["numerics"]["method"] == "asdg":
        _asdg_check(sc)
    from fenics_rockfrac.interface.strength import EFFECTIVE_STRESSES

    for i, itf in enumerate(sc["interface"]):
        key = f"interface[{i}]"
        if (itf["segment"] is None) == (itf["polyline"] is None):
            raise SceneError(f"{key}: give either segment = [x0, y0, x1, y1] or polyline = "
                             "[[x, y], ...]")
        if itf["segment"] is not None:
            seg = itf["segment"]
            if not (len(seg) == 4 and all(_isnum(c) for c in seg)):
                raise SceneError(f"{key}.segment = {seg!r}: expected [x0, y0, x1, y1]")
            pts = [seg[:2], seg[2:]]
            what = f"{key}.segment = {seg!r}"
        else:
            pts = itf["polyline"]
            if not (len(pts) >= 2 and all(_vec2(p) for p in pts)):
                raise SceneError(f"{key}.polyline = {pts!r}: expected >= 2 points [x, y]")
            what = f"{key}.polyline = {pts!r}"
        inside = all(x0 - 1e-12 <= p[0] <= x0 + W + 1e-12 and y0 - 1e-12 <= p[1] <= y0 + H + 1e-12
                     for p in pts)
        lengths = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:],
                                                                            strict=False)]
        if not inside or min(lengths) <= 0:
            raise SceneError(f"{what}: pieces of positive length inside the rectangle, please")
        if itf["model"] not in EFFECTIVE_STRESSES:
            raise SceneError(f"{key}.model = {itf['model']!r}: allowed one of "
                             + ", ".join(repr(m) for m in EFFECTIVE_STRESSES))
        if itf["model"] == "l2" and itf["k"] == 0 and itf["beta"] == 0:
            raise SceneError(f"{key}: model 'l2' with k = 0 needs beta > 0")
        _time_check(key + ".time", itf["time"])
    ini = sc["initial"]
    for i, r in enumerate(ini["regions"]):
        key = f"initial.regions[{i}]"
        if ini["kind"] != "uniform":
            raise SceneError(f"{key}: regions need initial.kind = 'uniform'")
        if not (len(r["box"]) == 4 and all(_isnum(c) for c in r["box"])
                and r["box"][0] < r["box"][2] and r["box"][1] < r["box"][3]):
            raise SceneError(f"{key}.box = {r['box']!r}: expected [x0, y0, x1, y1], x0<x1, y0<y1")
        if not (len(r["sigma"]) == 3 and all(_isnum(c) for c in r["sigma"])):
            raise SceneError(f"{key}.sigma = {r['sigma']!r}: expected [sxx, syy, sxy]")
    if ini["kind"] == "uniform" and not (len(ini["sigma"]) == 3
                                         and all(_isnum(c) for c in ini["sigma"])):
        raise SceneError(f"initial.sigma = {ini['sigma']!r}: expected [sxx, syy, sxy]")
    return sc


# --- loading --------------------------------------------------------------------------------


def builtin_names() -> list[str]:
    """Names of the built-in scenes."""
    files = resources.files("fenics_rockfrac") / "scenes"
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def builtin_text(name: str) -> str:
    """The TOML text of a built-in scene."""
    path = resources.files("fenics_rockfrac") / "scenes" / f"{name}.toml"
    if not path.is_file():
        raise SceneError(f"unknown scene {name!r}; built-ins: {', '.join(builtin_names())}")
    return path.read_text()


def parse_set(items: list[str]) -> list[tuple[list[str], Any]]:
    """Parse ``--set key=value`` items; values are TOML literals (strings may be bare)."""
    out = []
    for item in items:
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected key=value, e.g. numerics.degree=3")
        key, raw = item.split("=", 1)
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        out.append((key.strip().split("."), value))
    return out


def _apply_set(data: dict[str, Any], path: list[str], value: Any) -> None:
    node: Any = data
    for i, part in enumerate(path[:-1]):
        nxt = path[i + 1]
        if isinstance(node, list):
            if part.isdigit() and int(part) == len(node):  # the next entry: a new table
                node.append({})
            try:
                node = node[int(part)]
            except (ValueError, IndexError):
                raise SceneError(f"--set {'.'.join(path)}: no entry {part}") from None
            continue
        if part not in node:
            node[part] = [] if part in LIST_SECTIONS and nxt.isdigit() else {}
        node = node[part]
    last = path[-1]
    if isinstance(node, list):
        try:
            node[int(last)] = value
        except (ValueError, IndexError):
            raise SceneError(f"--set {'.'.join(path)}: no entry {last}") from None
    else:
        node[last] = value


def load_scene(source: str | Path, overrides: list[str] | None = None) -> dict[str, Any]:
    """Load a built-in name or a TOML file, apply ``--set`` overrides and validate."""
    text: str
    src = str(source)
    if src.endswith(".toml") or Path(src).exists():
        p = Path(src)
        if not p.is_file():
            raise SceneError(f"scene file {src!r} not found")
        text = p.read_text()
    else:
        text = builtin_text(src)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"scene {src!r} is not valid TOML: {e}") from None
    for path, value in parse_set(overrides or []):
        _apply_set(data, path, value)
    return validate(data)


def scene_to_toml(data: Mapping[str, Any]) -> str:
    """Serialise a (validated or raw) scene dict as TOML."""
    lines: list[str] = []

    def val(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {val(x)}" for k, x in v.items() if x is not None) + " }"
        return repr(v)

    def table(name: str, d: Mapping[str, Any], array: bool = False) -> None:
        lines.append(f"[[{name}]]" if array else f"[{name}]")
        subs = []
        for k, v in d.items():
            if v is None:
                continue
            if isinstance(v, list) and v and isinstance(v[0], dict):
                subs.append((k, v))
            else:
                lines.append(f"{k} = {val(v)}")
        lines.append("")
        for k, items in subs:
            for it in items:
                table(f"{name}.{k}", it, array=True)

    for k, v in data.items():
        if isinstance(v, list):
            for it in v:
                table(k, it, array=True)
        elif isinstance(v, dict):
            table(k, v)
    return "\n".join(lines)
