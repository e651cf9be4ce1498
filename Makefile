# Two entry points for a new user; both create .venv/ when missing.
VENV := .venv
PY := $(VENV)/bin/python
JOBS ?= 2
DOCS_STAMP := $(VENV)/.rockfrac-docs-installed

.PHONY: env demo test lint bench docs clean

env:
	@bash scripts/env.sh

demo: env
	$(PY) demos/demo_plane_wave.py
	$(VENV)/bin/rockfrac run compression-rectangle --out out/compression-rectangle --overwrite

test: env
	$(VENV)/bin/ruff check fenics_rockfrac forms meshes demos tests benchmarks _fenics_rockfrac_mpi_first.py
	$(VENV)/bin/mypy
	MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=68719476736 \
	$(PY) -m pytest -n $(JOBS) --durations=15 tests

lint: env
	$(VENV)/bin/ruff check fenics_rockfrac forms meshes demos tests benchmarks _fenics_rockfrac_mpi_first.py
	$(VENV)/bin/mypy

bench: env
	$(PY) benchmarks/throughput.py

# The documentation (docs/, Sphinx with myst-parser): installs the `docs` extras into .venv/
# once (again when pyproject.toml changes), writes the demos (shown, not run) and the scene
# reference generated from the schema into docs/_generated/, and fails on any warning (-W;
# -E rereads every page, so a changed docstring is never missed). Output:
# docs/_build/html/index.html. Measured on this machine (2 shared cores) from a fresh state
# (no docs/_build, docs/_generated, Sphinx or its dependencies; .venv/ already there): 20 s,
# 13 s of it installing the extras; 7 s for a rebuild.
docs: $(DOCS_STAMP)
	$(VENV)/bin/sphinx-build -E -W --keep-going -q -b html docs docs/_build/html

$(DOCS_STAMP): pyproject.toml | env
	$(VENV)/bin/pip install --quiet -e '.[docs]'
	touch $@

clean:
	rm -rf $(VENV) out results docs/_build docs/_generated
