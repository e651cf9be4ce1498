"""Make ``import dolfinx`` work before ``import fenics_rockfrac`` in the project's environment.

The PyPI DOLFINx wheel needs ``dolfinx_solver`` imported first (it loads MPI ahead of the
compiled bindings). ``scripts/env.sh`` installs a one-line ``.pth`` file that imports this
module at interpreter start-up; it only adds an import hook (no MPI start), which imports
``dolfinx_solver`` the first time ``dolfinx`` or ``petsc4py`` is imported.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from typing import Any

__all__ = ["install"]

_FIRST = ("dolfinx", "petsc4py", "slepc4py")


class _DolfinxSolverFirst(importlib.abc.MetaPathFinder):
    """Imports dolfinx_solver before the first of dolfinx / petsc4py, then steps aside."""

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> Any:
        if name in _FIRST and "dolfinx_solver" not in sys.modules:
            sys.meta_path.remove(self)
            if importlib.util.find_spec("dolfinx_solver") is not None:
                import dolfinx_solver  # noqa: F401
        return None


def install() -> None:
    """Register the hook once."""
    if not any(isinstance(f, _DolfinxSolverFirst) for f in sys.meta_path):
        sys.meta_path.insert(0, _DolfinxSolverFirst())


install()
