# Two entry points for a new user; both create .venv/ when missing.
VENV := .venv
PY := $(VENV)/bin/python
JOBS ?= 2

.PHONY: env demo test lint bench clean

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

clean:
	rm -rf $(VENV) out results
