"""The generated scene reference covers the whole schema (no Sphinx needed)."""

import dataclasses
import re

from fenics_rockfrac.capabilities import method_names
from fenics_rockfrac.scene import schema
from fenics_rockfrac.scene.reference import scene_reference


def _tables(cls, prefix=""):
    """(TOML path, dataclass) of every table reachable from cls, walked from the schema."""
    for f in dataclasses.fields(cls):
        if f.metadata.get("kind") in ("table", "tables"):
            path = f"{prefix}.{f.name}" if prefix else f.name
            yield path, f.metadata["cls"], f.metadata["kind"]
            yield from _tables(f.metadata["cls"], path)


def _sections(text):
    """Section heading -> body, split at the '## ' headings of the page."""
    parts = re.split(r"^## (.*)$", text, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2], strict=True))


def _rows(body):
    """Key -> its table row's cells."""
    out = {}
    for line in body.splitlines():
        m = re.match(r"^\| `([A-Za-z0-9_]+)` \|(.*)\|$", line)
        if m:
            out[m.group(1)] = [c.strip() for c in re.split(r"(?<!\\)\|", m.group(2))]
    return out


def test_every_scene_key_is_in_the_reference():
    sections = _sections(scene_reference())
    tables = list(_tables(schema.Scene))
    assert len(tables) >= 14
    for path, cls, kind in tables:
        header = f"`[[{path}]]`" if kind == "tables" else f"`[{path}]`"
        # a dataclass used under several keys (time functions) has one section naming all
        heading = [h for h in sections if header in h.split(", ")]
        assert len(heading) == 1, f"{header}: no section (or several) in the reference"
        rows = _rows(sections[heading[0]])
        # (an "extra" field holds registered methods' keys: no key of its own)
        names = [f.name for f in dataclasses.fields(cls) if f.metadata.get("kind") != "extra"]
        assert list(rows) == names, f"{header}: keys {list(rows)} != schema {names}"


def test_reference_rows_carry_type_default_bounds_and_doc():
    rows = {h: _rows(b) for h, b in _sections(scene_reference()).items()}
    numerics = rows["`[numerics]`"]
    assert numerics["degree"][:3] == ["integer", "`2`", "an integer 1..4"]
    assert numerics["method"][2] == " \\| ".join(
        f'`"{m}"`' for m in method_names()).strip()
    assert rows["`[scene]`"]["t_end"][:3] == ["number", "required", "> 0 (s)"]
    assert rows["`[[boundary]]`"]["kind"][1] == "required"
    assert rows["`[nucleation]`"]["zone"][3].startswith("process-zone length")
    # bounds with their unit
    assert rows["`[[source]]`"]["radius"][2] == "> 0 (m)"
    # every field's doc text is in its row
    for path, cls, _ in _tables(schema.Scene):
        for f in dataclasses.fields(cls):
            doc = f.metadata.get("doc", "") if f.metadata.get("kind") != "extra" else ""
            if doc:
                assert doc.replace("|", "\\|") in scene_reference(), f"{path}.{f.name}"
