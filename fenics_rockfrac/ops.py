"""A tiny operator namespace so that each model function is written once.

Model functions are plain arithmetic plus the few operations named here. ``ops_for(*args)``
returns the UFL namespace when any argument is a UFL expression and the NumPy namespace
otherwise. NumPy vectors are stored component-first, shape ``(gdim, ...)``, so that a scalar
array of shape ``(...)`` multiplies a vector by ordinary broadcasting, exactly as in UFL.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import ufl
from ufl.core.expr import Expr

__all__ = ["NUMPY", "UFL", "ops_for"]


def _np_dot(a: Any, b: Any) -> Any:
    return np.sum(np.asarray(a) * np.asarray(b), axis=0)


NUMPY = SimpleNamespace(
    name="numpy",
    dot=_np_dot,
    sqrt=np.sqrt,
    max=np.maximum,
    min=np.minimum,
    exp=np.exp,
    sin=np.sin,
    cos=np.cos,
    abs=np.abs,
    conditional=lambda cond, a, b: np.where(cond, a, b),
    gt=np.greater,
    lt=np.less,
)

UFL = SimpleNamespace(
    name="ufl",
    dot=ufl.dot,
    sqrt=ufl.sqrt,
    max=ufl.max_value,
    min=ufl.min_value,
    exp=ufl.exp,
    sin=ufl.sin,
    cos=ufl.cos,
    abs=abs,
    conditional=ufl.conditional,
    gt=ufl.gt,
    lt=ufl.lt,
)


def ops_for(*args: Any) -> SimpleNamespace:
    """The operator namespace matching the arguments (UFL if any is a UFL expression)."""
    for a in args:
        if isinstance(a, Expr):
            return UFL
    return NUMPY
