"""Scenes as TOML: the built-ins, loading with ``--set`` overrides, writing, a content hash."""

from __future__ import annotations

import hashlib
import json
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from fenics_rockfrac.errors import SceneError
from fenics_rockfrac.scene.schema import Scene
from fenics_rockfrac.scene.validate import printable, validate

__all__ = ["apply_set", "builtin_dir", "builtin_names", "builtin_text", "load_scene",
           "parse_set", "scene_hash", "scene_to_toml", "scene_with"]

LIST_SECTIONS = ("boundary", "source", "probes", "interface", "regions")


def builtin_dir() -> Path:
    """The folder of the built-in scenes (inside the installed package)."""
    return Path(str(resources.files("fenics_rockfrac") / "scene" / "builtin"))


def builtin_names() -> list[str]:
    """Names of the built-in scenes."""
    return sorted(p.stem for p in builtin_dir().glob("*.toml"))


def builtin_text(name: str) -> str:
    """The TOML text of a built-in scene."""
    if name not in builtin_names():
        raise SceneError(f"unknown scene {printable(name)!r}; built-ins: "
                         f"{', '.join(builtin_names())}")
    return (builtin_dir() / f"{name}.toml").read_text()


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
        path = key.strip().split(".")
        if not all(path):
            raise SceneError(f"--set {item!r}: empty part in the key {key.strip()!r}")
        out.append((path, value))
    return out


def apply_set(data: dict[str, Any], path: list[str], value: Any) -> None:
    """Set ``data[path...] = value`` in a raw scene (list entries by index; new ones append)."""
    where = ".".join(printable(p) for p in path)
    node: Any = data
    for i, part in enumerate(path[:-1]):
        nxt = path[i + 1]
        if isinstance(node, list):
            if part.isdigit() and int(part) == len(node):  # the next entry: a new table
                node.append({})
            try:
                node = node[int(part)]
            except (ValueError, IndexError):
                raise SceneError(f"--set {where}: no entry {printable(part)}") from None
        elif isinstance(node, dict):
            if part not in node:
                node[part] = [] if part in LIST_SECTIONS and nxt.isdigit() else {}
            node = node[part]
        else:
            raise SceneError(f"--set {where}: {'.'.join(path[:i])} = {node!r} is a value, not a "
                             "table")
        if not isinstance(node, dict | list):
            raise SceneError(f"--set {where}: {'.'.join(path[:i + 1])} = {node!r} is a value, "
                             "not a table")
    last = path[-1]
    if isinstance(node, list):
        try:
            node[int(last)] = value
        except (ValueError, IndexError):
            raise SceneError(f"--set {where}: no entry {printable(last)}") from None
    else:
        node[last] = value


def load_scene(source: str | Path, overrides: list[str] | None = None) -> Scene:
    """Load a built-in name or a TOML file, apply ``--set`` overrides and validate."""
    src = str(source)
    if Path(src).is_dir():
        text = _folder_named(src)
    elif src.endswith(".toml") or Path(src).exists():
        p = Path(src)
        if not p.is_file():
            raise SceneError(f"scene file {src!r} not found")
        try:
            text = p.read_bytes().decode("utf-8")
        except UnicodeDecodeError as e:
            raise SceneError(f"scene file {src!r} is not UTF-8 text (byte {e.start}: "
                             f"0x{e.object[e.start]:02x}); TOML files are UTF-8: save it as "
                             "UTF-8") from None
        except OSError as e:  # unreadable: bad input (exit 2), not an output that failed
            raise SceneError(f"cannot read the scene file {src!r}: "
                             f"{e.strerror or type(e).__name__}") from None
    else:
        text = builtin_text(src)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"scene {src!r} is not valid TOML: {e}") from None
    for path, value in parse_set(overrides or []):
        apply_set(data, path, value)
    return validate(data)


def _folder_named(src: str) -> str:
    """A scene argument that is a folder: the built-in of that name, said so, or a refusal.

    A folder is never a scene, so where a built-in has its name (``rockfrac run plane-wave``
    beside a folder ``plane-wave/``) the built-in is what was meant: it runs, with a one-line
    warning naming both. Any other folder is refused in one line.
    """
    import warnings

    name = Path(src).name
    if src.rstrip("/") == name and name in builtin_names():
        warnings.warn(f"scene {src!r}: a folder of that name is here, and a folder is no scene "
                      f"file: running the built-in scene {name!r} (a scene file is a .toml "
                      "file)", SceneWarning, stacklevel=3)
        return builtin_text(name)
    hint = f" (to continue the run in it: rockfrac run --resume {src})" if (
        Path(src) / "scene.toml").is_file() else ""
    raise SceneError(f"scene {src!r} is a folder, not a scene file (a .toml file) or a "
                     f"built-in ({', '.join(builtin_names())}){hint}")


class SceneWarning(UserWarning):
    """A scene argument read otherwise than it might look (a folder named like a built-in)."""


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string: JSON escapes are TOML escapes
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items() if x is not None) + " }"
    return repr(v)


def _table(lines: list[str], name: str, d: dict[str, Any], array: bool = False) -> None:
    lines.append(f"[[{name}]]" if array else f"[{name}]")
    subs = []
    for k, v in d.items():
        if v is None:
            continue
        if isinstance(v, list) and v and isinstance(v[0], dict):
            subs.append((k, v))
        else:
            lines.append(f"{k} = {_value(v)}")
    lines.append("")
    for k, items in subs:
        for it in items:
            _table(lines, f"{name}.{k}", it, array=True)


def scene_to_toml(data: Scene | dict[str, Any]) -> str:
    """Serialise a scene (validated or raw) as TOML."""
    d = data.to_dict() if isinstance(data, Scene) else data
    lines: list[str] = []
    for k, v in d.items():
        if isinstance(v, list):
            for it in v:
                _table(lines, k, it, array=True)
        elif isinstance(v, dict):
            _table(lines, k, v)
    return "\n".join(lines)


def scene_with(scene: Scene, changes: dict[str, Any]) -> Scene:
    """A validated copy with dotted keys changed, e.g. ``{"nucleation.model": "l2"}``.

    List entries are addressed by index (``"boundary.0.kind"``); a whole section or list may
    be given as a value (``{"interface": [...]}``, tables as dicts).
    """
    data = scene.to_dict()
    for key, value in changes.items():
        apply_set(data, key.split("."), value)
    return validate(data)


def scene_hash(scene: Scene) -> str:
    """SHA-256 of the validated scene's canonical JSON: equal scenes, equal hashes."""
    text = json.dumps(scene.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()
