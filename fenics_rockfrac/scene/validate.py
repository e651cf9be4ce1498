"""Validation: TOML tables into the dataclasses of :mod:`~fenics_rockfrac.scene.schema`.

Every key is read by its field's declaration (type, bounds, choices); then the checks that
involve several keys run (sides of the geometry, intervals along a side, interfaces inside the
domain, the material's moduli, time tables), and last the method registry refuses every
combination the chosen method does not support. The first problem found raises
:class:`~fenics_rockfrac.errors.SceneError` with one line naming the key, the value and what
is allowed; nothing is built before that.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from fenics_rockfrac.errors import SceneError
from fenics_rockfrac.scene.schema import Params, Scene

__all__ = ["printable", "read_table", "validate"]

INT_MIN, INT_MAX = -(2**63), 2**63 - 1  # TOML's integers (tomllib reads larger ones)
# The shortest length a gmsh (OpenCASCADE) geometry is made of: OpenCASCADE merges points
# closer than 1e-7 m (Precision::Confusion), so a shorter side, gap or piece is degenerate.
MIN_LENGTH = 1e-6
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_.\-]*\Z")
TYPENAMES = {"num": "a number", "int": "an integer", "bool": "true/false", "str": "a string",
             "choice": "a string", "vec": "a list", "numbers": "a list", "points": "a list"}


def printable(k: Any) -> str:
    """A key as typed, or its repr when it holds characters that would break the line."""
    k = str(k)
    return k if k.isprintable() else repr(k)


def _isnum(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _bounds_ok(x: float, meta: Mapping[str, Any]) -> bool:
    return not ((meta.get("gt") is not None and not x > meta["gt"])
                or (meta.get("ge") is not None and not x >= meta["ge"])
                or (meta.get("lt") is not None and not x < meta["lt"])
                or (meta.get("le") is not None and not x <= meta["le"]))


def _read_scalar(key: str, value: Any, meta: Mapping[str, Any]) -> Any:
    kind = meta["kind"]
    ok = {"num": _isnum, "int": lambda v: isinstance(v, int) and not isinstance(v, bool),
          "bool": lambda v: isinstance(v, bool),
          "str": lambda v: isinstance(v, str), "choice": lambda v: isinstance(v, str)}[kind]
    if not ok(value):
        raise SceneError(f"{key} = {value!r}: expected {TYPENAMES[kind]}")
    if kind == "choice" and value not in meta["choices"]:
        raise SceneError(f"{key} = {value!r}: allowed one of "
                         + ", ".join(repr(c) for c in meta["choices"]))
    if kind in ("num", "int") and not _bounds_ok(value, meta):
        raise SceneError(f"{key} = {value!r}: allowed {meta.get('allowed') or 'see the docs'}")
    if kind == "int" and not INT_MIN <= value <= INT_MAX:
        raise SceneError(f"{key} = {value!r}: outside the 64-bit integers of TOML "
                         f"({INT_MIN}..{INT_MAX}); allowed {meta.get('allowed') or 'see the docs'}")
    if kind == "str" and meta.get("identifier") and not IDENTIFIER.match(value):
        raise SceneError(f"{key} = {value!r}: allowed an identifier (letters, digits, '_', '-',"
                         " '.', starting with a letter)")
    return float(value) if kind == "num" else value


def _read_list(key: str, value: Any, meta: Mapping[str, Any]) -> tuple[Any, ...]:
    kind = meta["kind"]
    if not isinstance(value, list | tuple):
        raise SceneError(f"{key} = {value!r}: expected a list")
    if kind == "vec":
        if len(value) != meta["n"] or not all(_isnum(c) for c in value):
            raise SceneError(f"{key} = {list(value)!r}: expected {meta['allowed']}")
        return tuple(float(c) for c in value)
    if kind == "numbers":
        if not all(_isnum(c) for c in value):
            raise SceneError(f"{key} = {list(value)!r}: expected a list of numbers")
        return tuple(float(c) for c in value)
    if not all(isinstance(p, list | tuple) and len(p) == 2 and all(_isnum(c) for c in p)
               for p in value):
        raise SceneError(f"{key} = {list(value)!r}: expected {meta['allowed']}")
    return tuple((float(p[0]), float(p[1])) for p in value)


def _read_params(key: str, data: Any) -> Params:
    """A ``params`` table: names to finite numbers (which names and bounds: checked later)."""
    if not isinstance(data, Mapping):
        raise SceneError(f"{key} = {data!r}: expected a table of numbers ({{name = value}})")
    for k, v in data.items():
        if not _isnum(v):
            raise SceneError(f"{key}.{printable(k)} = {v!r}: expected a number")
    return Params((str(k), float(v)) for k, v in data.items())


def _check_kind(key: str, b: Any, sc: Scene) -> None:
    """What the boundary kind declares: its keys, its parameters, its initial state."""
    from fenics_rockfrac.forms.boundary import boundary_kind

    kind = boundary_kind(b.kind)
    if any(b.far_stress) and "far_stress" not in kind.fields:
        takes = [k.name for k in _scene_kinds() if "far_stress" in k.fields]
        which = (f"an {takes[0]!r} part takes" if len(takes) == 1 else
                 " or ".join(repr(t) for t in takes) + " parts take")
        raise SceneError(f"{key}.far_stress = {list(b.far_stress)!r}: only {which} a far "
                         f"stress (this one is {b.kind!r})")
    if kind.plane_wave and sc.initial.kind != "plane-wave":
        raise SceneError(f"{key}.kind = {b.kind!r} needs initial.kind = 'plane-wave'"
                         f" (got {sc.initial.kind!r})")
    declared = {p.name: p for p in kind.params}
    for name, value in b.params.items():
        if name not in declared:
            raise SceneError(f"unknown key {key}.params.{printable(name)}; {b.kind!r} takes "
                             + (", ".join(declared) if declared else "no params"))
        if not declared[name].ok(value):
            raise SceneError(f"{key}.params.{name} = {value!r}: allowed "
                             f"{declared[name].allowed()}")
    for p in kind.params:
        if p.default is None and p.name not in b.params:
            raise SceneError(f"missing key {key}.params.{p.name} (a number, {p.allowed()}) "
                             f"of kind {b.kind!r}")


def _scene_kinds() -> list[Any]:
    from fenics_rockfrac.forms.boundary import BOUNDARY_KINDS

    return [k for k in BOUNDARY_KINDS.values() if k.scene]


def read_table(prefix: str, data: Any, cls: type) -> Any:
    """One table (a Mapping) read into dataclass ``cls``; defaults filled in."""
    if not isinstance(data, Mapping):
        raise SceneError(f"{prefix} = {data!r}: expected a table")
    fields = dataclasses.fields(cls)
    names = [f.name for f in fields if f.metadata["kind"] != "extra"]
    spill = next((f.name for f in fields if f.metadata["kind"] == "extra"), None)
    unknown = [k for k in data if k not in names]
    if unknown and spill is None:
        raise SceneError(f"unknown key {prefix + '.' if prefix else ''}{printable(unknown[0])}; "
                         f"allowed: {', '.join(names)}")
    out: dict[str, Any] = {}
    for f in fields:
        key = f"{prefix}.{f.name}" if prefix else f.name
        meta = f.metadata
        kind = meta["kind"]
        if kind == "extra":  # the keys no field declares, checked by the caller
            out[f.name] = tuple((k, data[k]) for k in unknown)
        elif kind == "table":
            out[f.name] = read_table(key, data.get(f.name, {}), meta["cls"])
        elif kind == "tables":
            items = data.get(f.name, [])
            if not isinstance(items, list | tuple):
                raise SceneError(f"{key}: expected a list of tables ([[{key}]])")
            out[f.name] = tuple(read_table(f"{key}[{i}]", it, meta["cls"])
                                for i, it in enumerate(items))
        elif kind == "params":
            out[f.name] = _read_params(key, data.get(f.name, {}))
        elif data.get(f.name) is not None:  # None: absent (validation is idempotent)
            v = data[f.name]
            out[f.name] = (_read_list(key, v, meta) if kind in ("vec", "numbers", "points")
                           else _read_scalar(key, v, meta))
        elif f.default is dataclasses.MISSING:
            allowed = meta.get("allowed", "")
            raise SceneError(f"missing key {key} ({TYPENAMES[kind]}"
                             + (f", {allowed}" if allowed else "") + ")")
    return cls(**out)


def validate(data: Mapping[str, Any] | Scene) -> Scene:
    """Validate a raw scene (nested dicts as read from TOML) and fill in defaults.

    Raises:
        SceneError: naming the first offending key.
    """
    # the method registry (above the scene layer) provides numerics.method's choices
    from fenics_rockfrac.capabilities import refuse_unsupported

    if isinstance(data, Scene):
        data = data.to_dict()
    sc: Scene = read_table("", data, Scene)
    sc = _method_options(sc)
    box = _domain_box(sc)
    _check_geometry(sc, box)
    _check_material(sc)
    _check_boundaries(sc, box)
    _check_sources(sc, box)
    _check_interfaces(sc, box)
    # what the method cannot do at all is named before the details of what it was asked
    refuse_unsupported(sc)
    _check_nucleation(sc)
    _check_initial(sc)
    _check_probes(sc, box)
    if sc.numerics.lts and sc.numerics.kernel == "ufl":
        raise SceneError("numerics.lts = true: the clusters run the bulk kernel; use "
                         "numerics.kernel = 'c' or 'numpy'")
    return sc


def _method_options(sc: Scene) -> Scene:
    """The keys of ``[numerics]`` no built-in declares: the chosen method's own options.

    Each is read by the chosen method's declaration (:attr:`MethodEntry.options
    <fenics_rockfrac.capabilities.MethodEntry.options>`); a key of another registered
    method's options, or of none, is refused with one line.
    """
    from fenics_rockfrac.capabilities import METHODS

    num = sc.numerics
    if not num.extra:
        return sc
    name = num.method
    own = METHODS[name].options
    mine = {f.name: f for f in dataclasses.fields(own)} if own is not None else {}
    builtin = {f.name for f in dataclasses.fields(num)}
    mine = {k: f for k, f in mine.items() if k not in builtin}
    out = []
    for k, v in num.extra:
        key = f"numerics.{printable(k)}"
        f = mine.get(k)
        if f is None:
            owner = next((n for n, e in METHODS.items() if e.options is not None
                          and k in {g.name for g in dataclasses.fields(e.options)}), None)
            if owner is not None:
                raise SceneError(f"{key}: an option of numerics.method = {owner!r}, not of "
                                 f"{name!r}" + (f" (its own: {', '.join(mine)})" if mine
                                                else ""))
            names = [g.name for g in dataclasses.fields(num) if g.metadata["kind"] != "extra"]
            names += [m for m in mine if m not in names]
            raise SceneError(f"unknown key {key}; allowed: {', '.join(names)}")
        meta = f.metadata
        value = (_read_list(key, v, meta) if meta["kind"] in ("vec", "numbers", "points")
                 else _read_scalar(key, v, meta))
        out.append((k, value))
    return dataclasses.replace(sc, numerics=dataclasses.replace(num, extra=tuple(out)))


def _domain_box(sc: Scene) -> tuple[float, float, float, float]:
    """(x0, y0, W, H) of the domain's bounding box (a wellbore without outer radius: huge)."""
    g = sc.geometry
    x0, y0 = g.origin
    if g.kind == "wellbore":
        R = g.outer_radius
        if g.radius < MIN_LENGTH:
            raise SceneError(f"geometry.radius = {g.radius:g}: allowed >= {MIN_LENGTH:g} m (a "
                             f"smaller bore is degenerate: {_OCC})")
        if R and R <= g.radius:
            raise SceneError(f"geometry.outer_radius = {R}: must exceed geometry.radius = "
                             f"{g.radius} (or 0: from t_end)")
        if R and R - g.radius < MIN_LENGTH:
            raise SceneError(f"geometry.outer_radius = {R!r}: allowed >= geometry.radius + "
                             f"{MIN_LENGTH:g} m = {g.radius + MIN_LENGTH!r} (a thinner ring is "
                             f"degenerate: {_OCC}; or 0: from t_end)")
        R = R or 1e300  # validated in full once the wave speed is known
        return x0 - R, y0 - R, 2 * R, 2 * R
    return x0, y0, g.width, g.height


_OCC = f"OpenCASCADE, which builds the geometry, merges points closer than {MIN_LENGTH / 10:g} m"


def _check_geometry(sc: Scene, box: tuple[float, float, float, float]) -> None:
    g = sc.geometry
    x0, y0, W, H = box
    if g.kind == "rectangle":
        for side in ("width", "height"):
            if getattr(g, side) < MIN_LENGTH:
                raise SceneError(f"geometry.{side} = {getattr(g, side):g}: allowed >= "
                                 f"{MIN_LENGTH:g} m (a thinner rectangle is degenerate: {_OCC})")
    elif g.h_bore > g.h:
        raise SceneError(f"geometry.h_bore = {g.h_bore:g}: allowed <= geometry.h = {g.h:g} (the "
                         "cells grow from h_bore at the bore to h at the outer radius; 0: h)")
    for name, lo, hi in (("splits_x", x0, x0 + W), ("splits_y", y0, y0 + H)):
        for c in getattr(g, name):
            if not lo < c < hi:
                raise SceneError(f"geometry.{name} entry {c!r}: must lie strictly inside "
                                 f"({lo}, {hi})")
    if g.kind == "rectangle" and g.h > max(W, H):
        raise SceneError(f"geometry.h = {g.h}: must not exceed the domain size {max(W, H)}")
    if g.grading > 1 and (g.kind != "rectangle" or g.mesh != "unstructured"):
        raise SceneError(f"geometry.grading = {g.grading:g}: needs kind = 'rectangle' and mesh "
                         "= 'unstructured'")
    gp = g.grading_point
    if gp is not None and not (x0 <= gp[0] <= x0 + W and y0 <= gp[1] <= y0 + H):
        raise SceneError(f"geometry.grading_point = {list(gp)!r}: must lie in the rectangle "
                         f"[{x0}, {x0 + W}] x [{y0}, {y0 + H}]")


def _check_box(key: str, b: tuple[float, ...]) -> None:
    if not (b[0] < b[2] and b[1] < b[3]):
        raise SceneError(f"{key}.box = {list(b)!r}: expected [x0, y0, x1, y1], x0<x1, y0<y1")


def _material_check(key: str, m: Any) -> None:
    from fenics_rockfrac.material import MaterialError, material_from_spec

    young = m.E is not None or m.nu is not None
    lame = m.lam is not None or m.mu is not None
    if young == lame:
        raise SceneError(f"{key}: give either E and nu, or lam and mu (with rho)")
    if young and (m.E is None or m.nu is None):
        raise SceneError(f"{key}: E and nu must both be given")
    if lame and (m.lam is None or m.mu is None):
        raise SceneError(f"{key}: lam and mu must both be given")
    try:
        material_from_spec(m)
    except MaterialError as e:
        raise SceneError(str(e).replace("material", key, 1)) from None


def _check_material(sc: Scene) -> None:
    _material_check("material", sc.material)
    for i, r in enumerate(sc.material.regions):
        key = f"material.regions[{i}]"
        _check_box(key, r.box)
        _material_check(key, r)


def _check_time(key: str, t: Any) -> None:
    if t.kind == "ricker" and t.f0 <= 0:
        raise SceneError(f"{key}.f0 = {t.f0}: a ricker time function needs f0 > 0 (Hz)")
    if t.kind == "table":
        tt, vv = t.t, t.value
        if not (tt is not None and vv is not None and len(tt) == len(vv) >= 2):
            raise SceneError(f"{key}: a table needs lists t and value of equal length >= 2")
        if any(b <= a for a, b in zip(tt, tt[1:], strict=False)):
            raise SceneError(f"{key}.t: times must increase strictly")


def _check_boundaries(sc: Scene, box: tuple[float, float, float, float]) -> None:
    g = sc.geometry
    x0, y0, W, H = box
    sides = ("bore", "outer") if g.kind == "wellbore" else ("left", "right", "bottom", "top")
    side_len = {"left": H, "right": H, "bottom": W, "top": W}
    side_lo = {"left": y0, "right": y0, "bottom": x0, "top": x0}
    for i, b in enumerate(sc.boundary):
        key = f"boundary[{i}]"
        if b.side not in sides:
            raise SceneError(f"{key}.side = {b.side!r}: a {g.kind} has sides "
                             + ", ".join(sides))
        _check_time(key + ".time", b.time)
        if b.pressure_time.kind != "same":
            _check_time(key + ".pressure_time", b.pressure_time)
        iv = b.interval
        if iv is not None:
            if g.kind == "wellbore":
                raise SceneError(f"{key}.interval: not available on a wellbore's sides")
            lo, L = side_lo[b.side], side_len[b.side]
            if not lo <= iv[0] < iv[1] <= lo + L:
                raise SceneError(f"{key}.interval = {list(iv)!r}: expected [a, b] with "
                                 f"{lo} <= a < b <= {lo + L} along side {b.side}")
            if g.mesh == "structured":
                _on_grid_lines(key, b.side, iv, lo, L, g.h)
        _check_kind(key, b, sc)


def _check_sources(sc: Scene, box: tuple[float, float, float, float]) -> None:
    """Sources inside the domain, with a radius the adaptive source quadrature can reach."""
    g = sc.geometry
    _, _, W, H = box
    for i, s in enumerate(sc.source):
        key = f"source[{i}]"
        _check_time(f"{key}.time", s.time)
        inside, where = _inside(sc, box, s.x)
        scale = g.radius if g.kind == "wellbore" else max(W, H)
        if not inside:
            raise SceneError(f"{key}.x = {list(s.x)!r}: must lie in the domain ({where})")
        if s.radius < 1e-9 * scale:
            raise SceneError(f"{key}.radius = {s.radius:g}: allowed >= 1e-9 of the domain "
                             f"size ({1e-9 * scale:g} m)")
        _check_mirrors(sc, i, s)


def _check_mirrors(sc: Scene, i: int, s: Any) -> None:
    """Images within reach; a point force centred on a symmetry side must lie along it."""
    from fenics_rockfrac.symmetry import source_images

    key = f"source[{i}]"
    for side, on in source_images(sc, s, i).sides:
        axis = 0 if side in ("left", "right") else 1
        if on and s.kind == "point-force" and s.force[axis] != 0.0:
            raise SceneError(f"{key}.force = {list(s.force)!r}: a point force centred on the "
                             f"symmetry side {side} must lie along it (its mirror cancels the "
                             f"component normal to the side); set force[{axis}] = 0")


def _on_grid_lines(key: str, side: str, iv: tuple[float, float], lo: float, L: float,
                   h: float) -> None:
    """A patch of a structured mesh must end on grid lines (facets are whole or not at all)."""
    n = max(1, math.ceil(L / h - 1e-9))  # the divisions of meshes/rectangle.py
    for c in iv:
        k = (c - lo) / L * n
        if abs(k - round(k)) > 1e-9:
            raise SceneError(f"{key}.interval = {list(iv)!r}: the end {c:g} is not on a grid "
                             f"line of the structured mesh (spacing {L / n:g} m along side "
                             f"{side}); put both ends on grid lines or use geometry.mesh = "
                             "'unstructured'")


def _check_model(key: str, model: str, k: float, beta: float = 0.0) -> None:
    from fenics_rockfrac.interface.strength import effective_stress_names, find_effective_stress

    if find_effective_stress(model) is None:
        raise SceneError(f"{key}.model = {model!r}: allowed one of "
                         + ", ".join(repr(m) for m in effective_stress_names()))
    if model == "l2" and k == 0 and beta == 0:
        raise SceneError(f"{key}: model 'l2' with k = 0 needs beta > 0")


def _check_interfaces(sc: Scene, box: tuple[float, float, float, float]) -> None:
    x0, y0, W, H = box
    placed: list[tuple[int, int, tuple[float, float, float, float]]] = []
    # of the placed pieces: bounding box and length (rows as placed)
    boxes = np.zeros((sum(1 if itf.segment is not None else max(len(itf.polyline or ()) - 1, 0)
                          for itf in sc.interface), 5))
    for i, itf in enumerate(sc.interface):
        key = f"interface[{i}]"
        if (itf.segment is None) == (itf.polyline is None):
            raise SceneError(f"{key}: give either segment = [x0, y0, x1, y1] or polyline = "
                             "[[x, y], ...]")
        if itf.segment is not None:
            pts = [itf.segment[:2], itf.segment[2:]]
            what = f"{key}.segment = {list(itf.segment)!r}"
        else:
            pts = list(itf.polyline or ())
            if len(pts) < 2:
                raise SceneError(f"{key}.polyline = {[list(p) for p in pts]!r}: expected >= 2 "
                                 "points [x, y]")
            what = f"{key}.polyline = {[list(p) for p in pts]!r}"
        eps = 1e-12
        for p in pts if sc.geometry.kind == "rectangle" else ():
            if not (x0 - eps <= p[0] <= x0 + W + eps and y0 - eps <= p[1] <= y0 + H + eps):
                raise SceneError(f"{what}: the point {list(p)!r} lies outside the domain "
                                 f"[{x0}, {x0 + W}] x [{y0}, {y0 + H}]")
        pieces = [(a[0], a[1], b[0], b[1]) for a, b in zip(pts, pts[1:], strict=False)]
        for k, q in enumerate(pieces):
            length = math.hypot(q[2] - q[0], q[3] - q[1])
            if length < MIN_LENGTH:
                where = f"piece {k} " if len(pieces) > 1 else ""
                raise SceneError(f"{what}: {where}of length {length:g} m; allowed pieces >= "
                                 f"{MIN_LENGTH:g} m ({_OCC})")
        if sc.geometry.kind == "rectangle":
            side = _along_side(pts, box)
            if side:
                raise SceneError(f"{what}: a piece along the domain boundary (side {side}) is "
                                 "not an interior interface; use a [[boundary]] part there")
        else:
            _in_annulus(sc, what, pieces)
        for k, q in enumerate(pieces):
            for j, m, r in _near(placed, boxes, q):
                shared = _overlap(q, r)
                if shared is not None and shared[4] > 0:
                    other, fix = (f"interface[{j}]", "interfaces may cross or meet but not "
                                  "share a piece (a facet carries one interface: join them into "
                                  "one)") if j != i else (f"its own piece {m}", "a polyline may "
                                                          "not run back over itself")
                    piece = f"piece {k} " if len(pieces) > 1 else ""
                    raise SceneError(f"{what}: {piece}overlaps {other} along [{shared[0]:g}, "
                                     f"{shared[1]:g}]-[{shared[2]:g}, {shared[3]:g}] "
                                     f"({shared[4]:.3g} m); {fix}")
            boxes[len(placed)] = (min(q[0], q[2]), min(q[1], q[3]), max(q[0], q[2]),
                                  max(q[1], q[3]), math.hypot(q[2] - q[0], q[3] - q[1]))
            placed.append((i, k, q))
        _check_model(key, itf.model, itf.k, itf.beta)
        _check_time(key + ".time", itf.time)
        _check_fault(key, itf)
    ruptures = [i for i, itf in enumerate(sc.interface) if itf.rupture]
    if len(ruptures) > 1:
        raise SceneError(f"interface[{ruptures[1]}].rupture = true: only one interface writes "
                         f"rupture.csv (interface[{ruptures[0]}] does already)")


def _check_fault(key: str, itf: Any) -> None:
    """An interface's friction law, prestress patches and rupture stations."""
    _check_friction(key + ".friction", itf.friction)
    for j, patch in enumerate(itf.patches):
        if not patch.interval[0] < patch.interval[1]:
            raise SceneError(f"{key}.patches[{j}].interval = {list(patch.interval)!r}: "
                             "expected [s0, s1] with s0 < s1 (m along the fault)")
    if itf.stations and not itf.rupture:
        raise SceneError(f"{key}.stations = {list(itf.stations)!r}: stations are written "
                         f"with the rupture outputs; set {key}.rupture = true")


def _check_friction(key: str, fr: Any) -> None:
    """A friction table: a known kind, and the keys its law needs, in range."""
    from fenics_rockfrac.interface.friction import FRICTION_LAWS, friction_law_names

    if fr.kind not in FRICTION_LAWS:
        raise SceneError(f"{key}.kind = {fr.kind!r}: allowed one of "
                         + ", ".join(repr(n) for n in friction_law_names()))
    needs = FRICTION_LAWS[fr.kind][1]
    if fr.kind == "constant":
        return
    if "k_s" in needs and not fr.k_s > 0:
        raise SceneError(f"{key}.k_s = {fr.k_s!r}: a {fr.kind!r} law needs the static "
                         "coefficient k_s > 0")
    if "k_d" in needs and fr.k_d > fr.k_s:
        raise SceneError(f"{key}.k_d = {fr.k_d!r}: allowed 0 <= k_d <= k_s = {fr.k_s!r} "
                         "(friction weakens)")
    for name, what in (("d_c", "slip-weakening distance (m)"), ("v", "front speed (m/s)"),
                       ("radius", "patch half-length (m)")):
        if name in needs and not getattr(fr, name) > 0:
            raise SceneError(f"{key}.{name} = {getattr(fr, name)!r}: a {fr.kind!r} law needs "
                             f"the {what} > 0")


def _near(placed: list[Any], boxes: np.ndarray,
          q: tuple[float, float, float, float]) -> list[Any]:
    """The placed pieces whose bounding boxes come within the overlap tolerance of q's.

    Only those can share a stretch with q (:func:`_overlap`'s tolerance is 1e-8 of the longer
    piece; the boxes are widened by 1e-6 of the longest), in the order they were placed: a
    crack run's hundreds of pieces are checked in linear, not quadratic, Python time.
    """
    if not placed:
        return []
    B = boxes[: len(placed)]
    lo_x, lo_y, hi_x, hi_y = min(q[0], q[2]), min(q[1], q[3]), max(q[0], q[2]), max(q[1], q[3])
    tol = 1e-6 * max(float(B[:, 4].max()), math.hypot(q[2] - q[0], q[3] - q[1]))
    hit = ((B[:, 0] <= hi_x + tol) & (B[:, 2] >= lo_x - tol)
           & (B[:, 1] <= hi_y + tol) & (B[:, 3] >= lo_y - tol))
    return [placed[j] for j in np.flatnonzero(hit)]


def _overlap(a: tuple[float, float, float, float],
             b: tuple[float, float, float, float]) -> tuple[float, ...] | None:
    """Where two straight pieces share a stretch: (x0, y0, x1, y1, length), else None.

    Collinear pieces that only meet at an end give length 0.
    """
    dx, dy = a[2] - a[0], a[3] - a[1]
    L = math.hypot(dx, dy)
    tx, ty = dx / L, dy / L
    tol = 1e-8 * max(L, math.hypot(b[2] - b[0], b[3] - b[1]))  # as the facet search's

    def along(x: float, y: float) -> tuple[float, float]:
        rx, ry = x - a[0], y - a[1]
        return rx * tx + ry * ty, abs(rx * ty - ry * tx)

    s0, d0 = along(b[0], b[1])
    s1, d1 = along(b[2], b[3])
    if d0 > tol or d1 > tol:
        return None
    lo, hi = max(0.0, min(s0, s1)), min(L, max(s0, s1))
    if hi < lo - tol:
        return None
    length = max(0.0, hi - lo) if hi - lo > tol else 0.0
    return (a[0] + lo * tx, a[1] + lo * ty, a[0] + hi * tx, a[1] + hi * ty, length)


def _in_annulus(sc: Scene, what: str, pieces: list[tuple[float, float, float, float]]) -> None:
    """A wellbore's interface pieces lie in the ring: outside the bore, inside the outer radius."""
    from fenics_rockfrac.material import material_from_spec

    g = sc.geometry
    cx, cy = g.origin
    ms = sc.material
    R = g.outer_radius
    if not R:  # as fenics_rockfrac.domain.outer_radius: as far as the fastest wave gets
        c = max(material_from_spec(m, ms.plane).c_d for m in [ms, *ms.regions])
        R = g.radius + c * sc.scene.t_end + 2 * g.h
    tol = 1e-12 * R
    for q in pieces:
        for x, y in ((q[0], q[1]), (q[2], q[3])):
            r = math.hypot(x - cx, y - cy)
            if r > R + tol:
                src = (f"geometry.outer_radius = {g.outer_radius:g}" if g.outer_radius else
                       f"geometry.outer_radius = 0: r_b + c_d t_end + 2 h = {R:.4g} m")
                raise SceneError(f"{what}: the point [{x:g}, {y:g}] lies outside the domain, "
                                 f"at r = {r:.4g} m beyond the outer radius ({src})")
        dx, dy = q[2] - q[0], q[3] - q[1]
        s = min(1.0, max(0.0, ((cx - q[0]) * dx + (cy - q[1]) * dy) / (dx * dx + dy * dy)))
        px, py = q[0] + s * dx, q[1] + s * dy
        # the mesh's bore is a polygon of chords about h_bore long: a crack ending on its
        # wall lies up to a chord's sagitta (L^2 / 8 r_b, L <= 2 h_bore) inside the circle
        hb = g.h_bore or g.h
        if math.hypot(px - cx, py - cy) < g.radius * (1 - 1e-9) - hb * hb / (2 * g.radius):
            raise SceneError(f"{what}: partly outside the domain: it passes through the bore "
                             f"(at [{px:.4g}, {py:.4g}], within geometry.radius = {g.radius:g} of "
                             "its centre)")


def _along_side(pts: list[Any], box: tuple[float, float, float, float]) -> str:
    """The side of the box a piece of the polyline lies along ('' if none)."""
    x0, y0, W, H = box
    eps = 1e-12 * max(W, H)
    lines = (("left", 0, x0), ("right", 0, x0 + W), ("bottom", 1, y0), ("top", 1, y0 + H))
    for a, b in zip(pts, pts[1:], strict=False):
        for name, k, c in lines:
            if abs(a[k] - c) <= eps and abs(b[k] - c) <= eps:
                return name
    return ""


def _check_nucleation(sc: Scene) -> None:
    n = sc.nucleation
    if not n.enabled:
        return
    _check_model("nucleation", n.model, n.k)
    _check_friction("nucleation.friction", n.friction)
    from fenics_rockfrac.cracks.zone import MAX_FLAWS, zone_length
    from fenics_rockfrac.material import material_from_spec

    ms, g = sc.material, sc.geometry
    zone = zone_length(n, material_from_spec(ms, ms.plane).c_R)
    body = ""
    if g.kind == "wellbore":
        c = max(material_from_spec(m, ms.plane).c_d for m in [ms, *ms.regions])
        R = g.outer_radius or g.radius + c * sc.scene.t_end + 2 * g.h
        W = H = 2 * R
        if not g.outer_radius:
            body = (f" (geometry.outer_radius = 0: r_b + c_d t_end + 2 h = {R:.3g} m, c_d = "
                    f"{c:.3g} m/s)")
    else:
        W, H = g.width, g.height
    flaws = (W / zone + 1) * (H / zone + 1)
    if flaws > MAX_FLAWS:
        what = (f"nucleation.zone = {n.zone:g} m" if n.zone else
                f"nucleation.zone = 0 (c_R tau = {zone:.3g} m, nucleation.tau = {n.tau:g} s)")
        raise SceneError(f"{what}: the body{body} would hold {flaws:.3g} flaws (one per "
                         f"zone^2, at most {MAX_FLAWS:.0e}); set a larger nucleation.zone")


def _check_initial(sc: Scene) -> None:
    ini = sc.initial
    for i, r in enumerate(ini.regions):
        key = f"initial.regions[{i}]"
        if ini.kind != "uniform":
            raise SceneError(f"{key}: regions need initial.kind = 'uniform'")
        _check_box(key, r.box)


def _inside(sc: Scene, box: tuple[float, float, float, float], x: Any) -> tuple[bool, str]:
    """Whether a point lies in the domain (edges included), and the domain in words."""
    g = sc.geometry
    x0, y0, W, H = box
    if g.kind == "wellbore":
        r = math.hypot(x[0] - g.origin[0], x[1] - g.origin[1])
        ok = r >= g.radius and (not g.outer_radius or r <= g.outer_radius)
        return ok, "outside the bore and inside geometry.outer_radius"
    ok = x0 <= x[0] <= x0 + W and y0 <= x[1] <= y0 + H
    return ok, f"in [{x0}, {x0 + W}] x [{y0}, {y0 + H}]"


def _check_probes(sc: Scene, box: tuple[float, float, float, float]) -> None:
    seen: set[str] = set()
    for i, p in enumerate(sc.probes):
        ok, where = _inside(sc, box, p.x)
        if not ok:
            raise SceneError(f"probes[{i}].x = {list(p.x)!r}: must lie in the domain ({where})")
        if p.name in seen:
            raise SceneError(f"probes[{i}].name = {p.name!r}: a probe of that name exists "
                             "already; names are unique")
        seen.add(p.name)
