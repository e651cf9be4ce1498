"""The method registry: names, capabilities (:mod:`fenics_rockfrac.capabilities`), classes.

``method_class(name)`` imports the class a scene's ``numerics.method`` names;
``register_method`` adds one (its capabilities are then refused or allowed by the validator
like the built-ins').
"""

from __future__ import annotations

import importlib
from typing import Any

from fenics_rockfrac.capabilities import (
    METHODS,
    Capabilities,
    MethodEntry,
    refuse_unsupported,
    register_method,
)

__all__ = ["METHODS", "Capabilities", "MethodEntry", "method_class", "refuse_unsupported",
           "register_method"]


def method_class(name: str) -> Any:
    """The class of a registered method (imported on first use)."""
    mod, _, cls = METHODS[name].path.partition(":")
    return getattr(importlib.import_module(mod), cls)
