# Two entry points for a new user; both create .venv/ when missing.
VENV := .venv
PY := $(VENV)/bin/python
JOBS ?= 2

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

# The documentation (docs/, Sphinx with myst-parser): installs the `docs` extras into .venv/,
# renders the demos (not run) and the scene reference generated from the schema, and fails on
# any warning. Output: docs/_build/html/index.html. From a fresh state (no docs/_build,
# docs/_generated, docs extras already installed) it takes about TIME_TBD s on this machine.
docs: env
	$(VENV)/bin/pip install --quiet -e '.[docs]'
	$(VENV)/bin/sphinx-build -W --keep-going -q -b html docs docs/_build/html

clean:
	rm -rf $(VENV) out results docs/_build docs/_generated
