"""Sphinx configuration of the fenics_rockfrac documentation (``make docs``).

Before Sphinx reads the sources, two kinds of pages are generated into ``docs/_generated/``
(git-ignored): the jupytext-light demos of ``demos/`` as Markdown (their prose as text, their
code as code blocks; nothing is executed) and the scene reference, written from the schema by
:func:`fenics_rockfrac.scene.reference.scene_reference`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import jupytext

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
GEN = DOCS / "_generated"
sys.path.insert(0, str(ROOT))

import fenics_rockfrac  # noqa: E402,F401  (the MPI bootstrap before dolfinx)
from fenics_rockfrac.scene.reference import scene_reference  # noqa: E402

project = "fenics_rockfrac"
author = "the fenics_rockfrac developers"
copyright = "the fenics_rockfrac developers"
release = fenics_rockfrac.__version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "README.md"]
myst_heading_anchors = 3
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # an "Attributes:" section as fields: autodoc lists the members once
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "show-inheritance": False}
html_theme = "alabaster"
html_title = "fenics_rockfrac"


def _write(path: Path, text: str) -> None:
    """Write only what changed, so Sphinx rebuilds only changed pages."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def _demos() -> list[str]:
    """Each demos/demo_*.py as Markdown in _generated/demos/; their names."""
    names = []
    for src in sorted((ROOT / "demos").glob("demo_*.py")):
        nb = jupytext.read(src, fmt="py:light")
        nb.metadata = {"jupytext": {"notebook_metadata_filter": "-all"}}  # no front matter
        text = jupytext.writes(nb, fmt="md")
        text += (f"\n\n---\n\nThis page is `demos/{src.name}`; run it from the repository root "
                 f"with `.venv/bin/python demos/{src.name}`.\n")
        _write(GEN / "demos" / f"{src.stem}.md", text)
        names.append(src.stem)
    return names


_write(GEN / "scene_reference.md", scene_reference() + "\n")
_names = _demos()
_write(GEN / "demos" / "index.md", "# Demos\n\nEach demo is a Python script in `demos/` "
       "(jupytext light format: Markdown in comments). They are shown here as written, not "
       "run.\n\n```{toctree}\n:maxdepth: 1\n\n" + "\n".join(_names) + "\n```\n")
