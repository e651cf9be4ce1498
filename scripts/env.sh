#!/usr/bin/env bash
# Create .venv/ (when missing or stale) with a Python >= 3.12 and install fenics_rockfrac into it.
# Usage: bash scripts/env.sh   (called by `make demo` / `make test`)
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=.venv
STAMP=$VENV/.rockfrac-installed

# A candidate counts only if it runs and is >= 3.12 (pyenv shims exist on PATH even for
# versions that are not selected, and fail when called).
usable() {
    "$1" -c 'import sys, venv; sys.exit(0 if sys.version_info >= (3, 12) else 1)' >/dev/null 2>&1
}

find_python() {
    local cand
    for cand in python3.13 python3.12; do
        if command -v "$cand" >/dev/null 2>&1 && usable "$(command -v "$cand")"; then
            command -v "$cand"; return 0
        fi
    done
    local roots=()
    [ -n "${PYENV_ROOT:-}" ] && roots+=("$PYENV_ROOT/versions")
    roots+=("$HOME/.pyenv/versions")
    local root dir
    for root in "${roots[@]}"; do
        [ -d "$root" ] || continue
        for dir in $(ls -1d "$root"/3.13* "$root"/3.12* 2>/dev/null | sort -rV); do
            if [ -x "$dir/bin/python3" ] && usable "$dir/bin/python3"; then
                echo "$dir/bin/python3"; return 0
            fi
        done
    done
    if command -v python3 >/dev/null 2>&1 && usable "$(command -v python3)"; then
        command -v python3; return 0
    fi
    return 1
}

if [ -f "$STAMP" ] && [ "$STAMP" -nt pyproject.toml ] && [ -x "$VENV/bin/rockfrac" ]; then
    exit 0
fi

if [ ! -x "$VENV/bin/python" ]; then
    if ! PY=$(find_python); then
        echo "error: fenics_rockfrac needs Python >= 3.12 (DOLFINx 0.11 wheels); none found." >&2
        echo "       Install python3.12 or python3.13 (e.g. 'pyenv install 3.12') and re-run." >&2
        exit 1
    fi
    echo "creating $VENV with $PY"
    "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --upgrade pip
"$VENV/bin/python" -m pip install --quiet -e ".[test]"
# `import dolfinx` before `import fenics_rockfrac` works too: a start-up hook imports the
# wheel's dolfinx_solver first (_fenics_rockfrac_mpi_first.py; it starts no MPI by itself)
"$VENV/bin/python" - <<'PY'
import pathlib, sysconfig
pth = pathlib.Path(sysconfig.get_paths()["purelib"]) / "fenics_rockfrac_mpi_first.pth"
pth.write_text("import _fenics_rockfrac_mpi_first\n")
PY
touch "$STAMP"
echo "environment ready: $VENV (command: $VENV/bin/rockfrac)"
