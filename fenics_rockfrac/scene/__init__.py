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

Every key, with its type, default, allowed values, unit and meaning, is declared once in
:mod:`~fenics_rockfrac.scene.schema`; :func:`~fenics_rockfrac.scene.reference.scene_reference`
writes them as the scene reference of the documentation (docs/, ``make docs``).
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
