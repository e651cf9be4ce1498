"""Time discretisations of a scene behind one interface (:class:`~.base.Method`).

The registry (:mod:`fenics_rockfrac.capabilities`, also :mod:`~.registry`) names every
method, its class, capabilities and own ``[numerics]`` options; the classes live in
``dg_rk``, ``dg_slab``, ``cg_newmark`` and ``asdg`` and are imported when a run builds one.
:func:`register_method` adds a method that scenes, ``rockfrac run`` / ``schema`` / ``methods``
and :func:`~fenics_rockfrac.run.pipeline.run_scene` then accept like the built-ins.
"""

from fenics_rockfrac.methods.base import DGStateMethod, Method
from fenics_rockfrac.methods.registry import (
    METHODS,
    Capabilities,
    MethodEntry,
    method_class,
    method_names,
    method_options,
    register_method,
)

__all__ = ["METHODS", "Capabilities", "DGStateMethod", "Method", "MethodEntry", "method_class",
           "method_names", "method_options", "register_method"]
