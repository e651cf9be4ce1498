"""The scene reference as Markdown, written from the schema's field declarations.

The one description of the scene format a reader gets: every section of
:class:`~fenics_rockfrac.scene.schema.Scene` with every key's type, default, allowed values
(bounds, choices, units) and meaning, read from the field metadata of
:mod:`~fenics_rockfrac.scene.schema`, the same declarations that validation and the JSON
Schema read. The documentation build writes it to a page (``docs/conf.py``); nothing in it is
typed by hand, so it cannot fall behind the format.
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any

from fenics_rockfrac.scene.schema import REQUIRED, Scene

__all__ = ["scene_reference", "sections"]

_TYPES = {
    "num": "number",
    "int": "integer",
    "choice": "string",
    "str": "string",
    "bool": "boolean",
    "numbers": "list of numbers",
    "points": "list of [x, y]",
    "table": "table",
    "tables": "array of tables",
    "params": "inline table",
}


def sections() -> list[tuple[str, type]]:
    """Every table of the format as (TOML path, dataclass), in the order of the schema.

    A dataclass used under several keys (the time functions of boundaries, sources and
    interfaces) is listed once, under the first path that reaches it.
    """
    out: list[tuple[str, type]] = []
    seen: set[type] = set()

    def walk(cls: type, prefix: str) -> None:
        for f in dataclasses.fields(cls):
            meta = f.metadata
            if meta.get("kind") not in ("table", "tables"):
                continue
            sub = meta["cls"]
            path = f"{prefix}.{f.name}" if prefix else f.name
            if sub not in seen:
                seen.add(sub)
                out.append((path, sub))
                walk(sub, path)

    walk(Scene, "")
    return out


def _header(path: str, cls: type) -> str:
    """The TOML header of a section: ``[path]`` or ``[[path]]`` for arrays of tables."""
    parent, _, name = path.rpartition(".")
    owner = Scene if not parent else dict((p, c) for p, c in sections())[parent]
    kind = next(f.metadata["kind"] for f in dataclasses.fields(owner) if f.name == name)
    return f"[[{path}]]" if kind == "tables" else f"[{path}]"


def _anchor(path: str) -> str:
    return "scene-" + path.replace(".", "-").replace("_", "-")


def _value(v: Any) -> str:
    """A default as it would be written in TOML."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def _bounds(meta: Any) -> str:
    """The bounds of a number as one expression, e.g. ``0 <= x < 1``."""
    lo = (f"{meta['gt']:g} <" if meta.get("gt") is not None
          else f"{meta['ge']:g} <=" if meta.get("ge") is not None else "")
    hi = (f"< {meta['lt']:g}" if meta.get("lt") is not None
          else f"<= {meta['le']:g}" if meta.get("le") is not None else "")
    if not lo and not hi:
        return ""
    return " ".join(s for s in (lo, "x", hi) if s)


def _allowed(meta: Any) -> str:
    kind = meta["kind"]
    if kind == "choice":
        return " | ".join(f'`"{c}"`' for c in meta["choices"])
    if kind == "vec":
        return f"{meta['n']} numbers {meta.get('allowed', '')}".strip()
    if meta.get("allowed"):  # the text validation errors show, bounds and unit included
        return str(meta["allowed"])
    if kind in ("num", "int") and _bounds(meta):
        return f"`{_bounds(meta)}`"
    if kind == "str" and meta.get("identifier"):
        return "an identifier: letters, digits, '_', '-', '.', starting with a letter"
    return ""


def _cell(s: str) -> str:
    """Text fit for one cell of a Markdown table: one line, pipes escaped."""
    return s.replace("\n", " ").replace("|", "\\|")


def _row(f: dataclasses.Field[Any], paths: dict[type, str]) -> str:
    meta = f.metadata
    kind = meta["kind"]
    if kind in ("table", "tables"):
        sub = meta["cls"]
        target = paths[sub]
        typ = _TYPES[kind]
        default = "its own defaults" if kind == "table" else "none"
        allowed = f"[`{_header(target, sub)}`](#{_anchor(target)})"
    else:
        typ = _TYPES.get(kind, "list of numbers")
        if kind == "vec":
            typ = f"{meta['n']} numbers"
        d = f.default
        if d is dataclasses.MISSING and f.default_factory is not dataclasses.MISSING:
            d = f.default_factory()
        default = ("required" if d is REQUIRED or d is dataclasses.MISSING
                   else "unset" if d is None else "none" if d == {} else f"`{_value(d)}`")
        allowed = _allowed(meta)
    doc = meta.get("doc", "")
    return f"| `{f.name}` | {typ} | {default} | {_cell(allowed)} | {_cell(doc)} |"


def _kind_params() -> list[str]:
    """The parameters each registered boundary kind declares (``params`` of ``[[boundary]]``)."""
    from fenics_rockfrac.forms.boundary import BOUNDARY_KINDS

    out = ["", "A kind registered from Python "
           "(`fenics_rockfrac.forms.boundary.register_boundary_kind`) may declare parameters,"
           " given as `params = {name = number}` and checked against its declaration."]
    rows = [(k.name, p) for k in BOUNDARY_KINDS.values() if k.scene for p in k.params]
    if not rows:
        return [*out[:-1], out[-1] + " The built-in kinds take none."]
    out += ["", "| kind | parameter | unit | meaning |", "|---|---|---|---|"]
    out += [f"| `{kind}` | `{p.name}` | {_cell(p.unit)} | {_cell(p.doc)} |" for kind, p in rows]
    return out


def _section(path: str, cls: type, paths: dict[type, str]) -> list[str]:
    users = [p for p, c in _all_paths() if c is cls]
    title = _header(path, cls)
    if len(users) > 1:
        title = ", ".join(f"`{_header(p, cls)}`" for p in users)
    else:
        title = f"`{title}`"
    doc = inspect.cleandoc(cls.__doc__ or "").replace("``", "`")
    if doc.startswith("`["):  # "``[geometry]``: a rectangle ..." -> "A rectangle ..."
        doc = doc.split("`", 2)[2].lstrip(":. \n")
        doc = doc[:1].upper() + doc[1:]
    lines = [f"({_anchor(path)})=", f"## {title}", ""]
    if doc:
        lines += [doc, ""]
    lines += ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    fields = dataclasses.fields(cls)
    lines += [_row(f, paths) for f in fields if f.metadata.get("kind") != "extra"]
    if any(f.metadata.get("kind") == "params" for f in fields):
        lines += _kind_params()
    if any(f.metadata.get("kind") == "extra" for f in fields):
        # not a key of its own: where the options of methods registered from Python go
        lines += ["", "A method registered from Python (`fenics_rockfrac.methods.register_method`)"
                  " adds its own keys to this table, checked when it is the chosen method;"
                  " `rockfrac methods` lists every method with its keys."]
    return lines + [""]


def _all_paths() -> list[tuple[str, type]]:
    """Every path to a table, including repeated uses of one dataclass."""
    out: list[tuple[str, type]] = []

    def walk(cls: type, prefix: str) -> None:
        for f in dataclasses.fields(cls):
            if f.metadata.get("kind") in ("table", "tables"):
                path = f"{prefix}.{f.name}" if prefix else f.name
                out.append((path, f.metadata["cls"]))
                walk(f.metadata["cls"], path)

    walk(Scene, "")
    return out


def scene_reference() -> str:
    """The scene format as MyST Markdown: one section per table, one row per key.

    Returns:
        The page's text: a title, how to read the tables, then for every table of
        :func:`sections` its description (the dataclass's docstring) and a table of its keys
        with type, default, allowed values (bounds, choices and units) and meaning.
    """
    import fenics_rockfrac.capabilities  # noqa: F401  (numerics.method's choices: the registry)

    secs = sections()
    paths = {cls: path for path, cls in secs}
    lines = [
        "# Scene reference",
        "",
        "Generated from `fenics_rockfrac/scene/schema.py` by",
        "`fenics_rockfrac.scene.reference.scene_reference()`; do not edit by hand. Units are SI",
        "(m, s, Pa, kg/m^3) and are given with the allowed values or the meaning. A key that is",
        "left out takes its default; a *required* key must be given where its table is. A bad",
        "value stops the run before any mesh is built with one line naming the key, the value",
        "and what is allowed; checks that involve several keys are in",
        "`fenics_rockfrac.scene.validate`. `rockfrac schema` prints the same fields as a JSON",
        "Schema for editors; `rockfrac show NAME` prints a built-in scene as TOML.",
        "",
    ]
    for path, cls in secs:
        lines += _section(path, cls, paths)
    return "\n".join(lines)
