"""The JSON Schema of the scene format, written from the same field declarations.

``rockfrac schema > rockfrac-scene.schema.json`` gives editors with TOML schema support (e.g.
Taplo / Even Better TOML: ``#:schema ./rockfrac-scene.schema.json`` on a scene's first line)
completion and checks of keys, types, choices and bounds as a scene is typed. Checks that
involve several keys (an interval inside its side, E with nu) are in
:func:`~fenics_rockfrac.scene.validate` only.

``numerics.method`` lists the registered methods; ``[numerics]`` holds the keys of every
registered method's options (each described with the method it belongs to, valid only with
it) and ``x-methods``: for each method its summary and its own keys.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from fenics_rockfrac.scene.schema import REQUIRED, Scene

__all__ = ["json_schema"]

_NUMBER = {"type": "number"}


def _scalar(meta: dict[str, Any]) -> dict[str, Any]:
    kind = meta["kind"]
    out: dict[str, Any]
    if kind in ("num", "int"):
        out = {"type": "number" if kind == "num" else "integer"}
        for k, js in (("gt", "exclusiveMinimum"), ("ge", "minimum"), ("lt", "exclusiveMaximum"),
                      ("le", "maximum")):
            if meta.get(k) is not None:
                out[js] = meta[k]
    elif kind == "bool":
        out = {"type": "boolean"}
    elif kind == "choice":
        out = {"type": "string", "enum": list(meta["choices"])}
    elif kind == "str":
        out = {"type": "string"}
        if meta.get("identifier"):
            out["pattern"] = r"^[A-Za-z][A-Za-z0-9_.\-]*$"
    elif kind == "vec":
        out = {"type": "array", "items": _NUMBER, "minItems": meta["n"], "maxItems": meta["n"]}
    elif kind == "numbers":
        out = {"type": "array", "items": _NUMBER}
    else:  # points
        out = {"type": "array", "items": {"type": "array", "items": _NUMBER, "minItems": 2,
                                          "maxItems": 2}}
    return out


def _method_options(props: dict[str, Any]) -> dict[str, Any]:
    """Registered methods' own keys into ``props``; the ``x-methods`` table."""
    from fenics_rockfrac.capabilities import METHODS

    table: dict[str, Any] = {}
    for name, entry in METHODS.items():
        keys = []
        for f in dataclasses.fields(entry.options) if entry.options is not None else ():
            keys.append(f.name)
            if f.name in props:  # a built-in's: a field of Numerics
                continue
            meta = dict(f.metadata)
            prop = _scalar(meta)
            if f.default is not None and f.default is not dataclasses.MISSING:
                prop["default"] = list(f.default) if isinstance(f.default, tuple) else f.default
            desc = "; ".join(s for s in (meta.get("doc"), meta.get("allowed")) if s)
            prop["description"] = f"numerics.method = {name!r} only" + (f": {desc}" if desc
                                                                        else "")
            props[f.name] = prop
        table[name] = {"summary": entry.summary, "options": keys}
    return table


def _object(cls: type) -> dict[str, Any]:
    props: dict[str, Any] = {}
    required = []
    methods = False
    for f in dataclasses.fields(cls):
        meta = dict(f.metadata)
        kind = meta["kind"]
        if kind == "extra":
            methods = True
            continue
        if kind == "table":
            prop = _object(meta["cls"])
        elif kind == "tables":
            prop = {"type": "array", "items": _object(meta["cls"])}
        elif kind == "params":
            prop = {"type": "object", "additionalProperties": _NUMBER}
        else:
            prop = _scalar(meta)
            default = f.default
            if default is dataclasses.MISSING or default is REQUIRED:
                required.append(f.name)
            elif default is not None:
                prop["default"] = list(default) if isinstance(default, tuple) else default
        desc = "; ".join(s for s in (meta.get("doc"), meta.get("allowed")) if s)
        if desc:
            prop["description"] = desc
        props[f.name] = prop
    out: dict[str, Any] = {"type": "object", "properties": props, "additionalProperties": False}
    if methods:
        out["x-methods"] = _method_options(props)
    if cls.__doc__:
        out["title"] = cls.__doc__.strip().splitlines()[0]
    if required:
        out["required"] = required
    return out


def json_schema() -> dict[str, Any]:
    """The scene format as a JSON Schema (draft 2020-12)."""
    import fenics_rockfrac.capabilities  # noqa: F401  (numerics.method's choices: the registry)

    out = _object(Scene)
    out["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    out["$id"] = "https://fenics-rockfrac/scene.schema.json"
    out["title"] = "fenics_rockfrac scene"
    out["required"] = ["scene", "material"]
    return out
