"""Time discretisations of a scene behind one interface (:class:`~.base.Method`).

:mod:`~fenics_rockfrac.methods.registry` names every method and its capabilities (data only,
read by the scene validator); the classes live in ``dg_rk``, ``dg_slab``, ``cg_newmark`` and
``asdg`` and are imported when a run builds one.
"""

from fenics_rockfrac.methods.registry import METHODS, Capabilities, method_class

__all__ = ["METHODS", "Capabilities", "method_class"]
