#!/usr/bin/env bash
# Create .venv/ (when missing or stale) with a Python >= 3.12 and install fenics_rockfrac into it.
# Usage: bash scripts/env.sh   (called by `make demo` / `make test`)
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=.venv
STAMP=$VENV/.rockfrac-installed

find_python() {
    local cand
    for cand in python3.13 python3.12; do
        if command -v "$cand" >/dev/null 2>&1; then command -v "$cand"; return 0; fi
    done
    local roots=()
    [ -n "${PYENV_ROOT:-}" ] && roots+=("$PYENV_ROOT/versions")
    roots+=("$HOME/.pyenv/versions")
    local root dir
    for root in "${roots[@]}"; do
        [ -d "$root" ] || continue
        for dir in $(ls -1d "$root"/3.13* "$root"/3.12* 2>/dev/null | sort -rV); do
            if [ -x "$dir/bin/python3" ]; then echo "$dir/bin/python3"; return 0; fi
        done
    done
    if command -v python3 >/dev/null 2>&1 &&
        python3 -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)'; then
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
touch "$STAMP"
echo "environment ready: $VENV (command: $VENV/bin/rockfrac)"
