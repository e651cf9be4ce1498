"""The method registry, seen from the methods' side (:mod:`fenics_rockfrac.capabilities`).

``method_class(name)`` imports the class a scene's ``numerics.method`` names;
``register_method`` adds one (its capabilities are then refused or allowed by the validator
like the built-ins', its options validated when a scene chooses it). The table itself is
:data:`fenics_rockfrac.capabilities.METHODS`, the one registry.
"""

from __future__ import annotations

from fenics_rockfrac.capabilities import (
    METHODS,
    Capabilities,
    MethodEntry,
    method_names,
    method_options,
    option_fields,
    refuse_unsupported,
    register_method,
)
from fenics_rockfrac.methods.base import Method

__all__ = ["METHODS", "Capabilities", "MethodEntry", "method_class", "method_names",
           "method_options", "option_fields", "refuse_unsupported", "register_method"]


def method_class(name: str) -> type[Method]:
    """The class of a registered method (imported on first use).

    Raises:
        TypeError: the registered class is not a :class:`~fenics_rockfrac.methods.base.Method`.
    """
    cls = METHODS[name].load()
    if not issubclass(cls, Method):
        raise TypeError(f"method {name!r}: {cls!r} is not a fenics_rockfrac Method")
    return cls
