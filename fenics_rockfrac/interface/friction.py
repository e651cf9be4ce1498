"""Friction laws of the contact-slip mode: k as a pure function of a point's state (MODEL.md §9).

A law gives the friction coefficient k of an interface point from its accumulated slip delta
(path length, m), its along-fault coordinate s (m) and the time t (s); every method evaluates
it at its points between flux solves, as it does the effective stresses, and the slip mode
(MODEL.md (7)) uses the k it returns. Built-ins:

- ``constant``: Coulomb k (the paper's; the interface's ``k``);
- ``slip-weakening``: k(delta) = k_s - (k_s - k_d) min(delta / d_c, 1)  (linear slip weakening);
- ``time-weakening``: forced nucleation, k falls from k_s to k_d behind a front s = v t
  expanding from ``s0`` within |s - s0| < radius (over ``t_c`` after the front passes; 0: at
  once), combined with slip weakening when d_c > 0 (the weaker of the two wins).

The fracture energy of linear slip weakening is G = (k_s - k_d) sigma_n d_c / 2 per unit area;
the energy a weakening law books as fracture energy is the friction work above the residual
k_d (:meth:`FrictionLaw.residual`), the rest being frictional heat. Users add laws with
:func:`register_friction_law`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from fenics_rockfrac.ops import ops_for

__all__ = [
    "FRICTION_LAWS",
    "Constant",
    "FrictionLaw",
    "SlipWeakening",
    "TimeWeakening",
    "fracture_energy",
    "friction_law",
    "friction_law_names",
    "register_friction_law",
    "slip_weakening",
    "time_weakening",
]


def slip_weakening(delta: Any, k_s: Any, k_d: Any, d_c: Any) -> Any:
    """k(delta) = k_s - (k_s - k_d) min(delta / d_c, 1) (floats, arrays or UFL)."""
    ops = ops_for(delta)
    return k_s - (k_s - k_d) * ops.min(delta / d_c, 1.0)


def time_weakening(s: Any, t: Any, k_s: float, k_d: float, s0: float, v: float,
                   radius: float, t_c: float) -> Any:
    """K of forced nucleation: k_d behind the front |s - s0| = v t inside the patch (arrays).

    Over t_c after the front passes k falls linearly from k_s to k_d (t_c = 0: a step).
    """
    r = np.abs(np.asarray(s, dtype=float) - s0)
    behind = np.asarray(t, dtype=float) - r / v
    f = (np.where(behind >= 0, 1.0, 0.0) if t_c <= 0 else np.clip(behind / t_c, 0.0, 1.0))
    return k_s - (k_s - k_d) * np.where(r < radius, f, 0.0)


def fracture_energy(k_s: float, k_d: float, sigma_n: float, d_c: float) -> float:
    """G = (k_s - k_d) sigma_n d_c / 2 (J/m^2) of linear slip weakening at normal stress sigma_n."""
    return 0.5 * (k_s - k_d) * sigma_n * d_c


@dataclass(frozen=True)
class FrictionLaw:
    """A friction law: k at points from (slip, along-fault coordinate, time).

    Subclasses set ``kind``, the scene keys they need (``needs``) and :meth:`k`.
    """

    kind: ClassVar[str] = ""
    needs: ClassVar[tuple[str, ...]] = ()
    time_dependent: ClassVar[bool] = False

    def k(self, slip: np.ndarray, s: np.ndarray, t: float) -> np.ndarray:
        """Friction coefficient at points with accumulated slip ``slip`` and coordinate ``s``."""
        raise NotImplementedError

    def residual(self) -> float:
        """The residual coefficient k_d: friction work above it is booked as fracture energy."""
        raise NotImplementedError

    @property
    def weakening(self) -> bool:
        """Whether k can change during a run (False: k stays the scene's constant)."""
        return True


@dataclass(frozen=True)
class Constant(FrictionLaw):
    """Coulomb friction with a constant k (MODEL.md (6)-(7))."""

    kind: ClassVar[str] = "constant"
    k0: float = 0.3

    def k(self, slip: np.ndarray, s: np.ndarray, t: float) -> np.ndarray:
        """k0 at every point."""
        return np.full(np.shape(slip), self.k0)

    def residual(self) -> float:
        """k0: no fracture energy."""
        return self.k0

    @property
    def weakening(self) -> bool:
        """False."""
        return False


@dataclass(frozen=True)
class SlipWeakening(FrictionLaw):
    """Linear slip weakening from k_s to k_d over the slip d_c (m)."""

    kind: ClassVar[str] = "slip-weakening"
    needs: ClassVar[tuple[str, ...]] = ("k_s", "k_d", "d_c")
    k_s: float = 0.677
    k_d: float = 0.525
    d_c: float = 0.4

    def k(self, slip: np.ndarray, s: np.ndarray, t: float) -> np.ndarray:
        """The slip-weakened coefficient (:func:`slip_weakening`)."""
        return np.asarray(slip_weakening(np.asarray(slip, dtype=float), self.k_s, self.k_d,
                                         self.d_c))

    def residual(self) -> float:
        """k_d."""
        return self.k_d


@dataclass(frozen=True)
class TimeWeakening(FrictionLaw):
    """Forced nucleation: k_d behind a front of speed v (m/s) from s0 within a radius (m).

    With d_c > 0 the point also weakens with slip (the smaller k of both).
    """

    kind: ClassVar[str] = "time-weakening"
    needs: ClassVar[tuple[str, ...]] = ("k_s", "k_d", "v")
    time_dependent: ClassVar[bool] = True
    k_s: float = 0.677
    k_d: float = 0.525
    d_c: float = 0.0
    s0: float = 0.0
    v: float = 1.0
    radius: float = math.inf
    t_c: float = 0.0

    def k(self, slip: np.ndarray, s: np.ndarray, t: float) -> np.ndarray:
        """The smaller of the time-weakened and (d_c > 0) slip-weakened k."""
        kt = time_weakening(s, t, self.k_s, self.k_d, self.s0, self.v, self.radius, self.t_c)
        if self.d_c > 0:
            kt = np.minimum(kt, slip_weakening(np.asarray(slip, dtype=float), self.k_s,
                                               self.k_d, self.d_c))
        return np.asarray(kt)

    def residual(self) -> float:
        """k_d."""
        return self.k_d


FrictionFactory = Callable[[Any, float], FrictionLaw]


def _constant(spec: Any, k: float) -> FrictionLaw:
    return Constant(k)


def _slip_weakening(spec: Any, k: float) -> FrictionLaw:
    return SlipWeakening(float(spec.k_s), float(spec.k_d), float(spec.d_c))


def _time_weakening(spec: Any, k: float) -> FrictionLaw:
    return TimeWeakening(float(spec.k_s), float(spec.k_d), float(spec.d_c), float(spec.s0),
                         float(spec.v), float(spec.radius) if spec.radius > 0 else math.inf,
                         float(spec.t_c))


# name -> (factory from the scene's friction table and the interface's k, keys it needs)
FRICTION_LAWS: dict[str, tuple[FrictionFactory, tuple[str, ...]]] = {
    "constant": (_constant, ()),
    "slip-weakening": (_slip_weakening, SlipWeakening.needs),
    "time-weakening": (_time_weakening, TimeWeakening.needs),
}


def register_friction_law(name: str, factory: FrictionFactory,
                          needs: tuple[str, ...] = ()) -> None:
    """Make ``factory(friction_table, k) -> FrictionLaw`` available as ``kind = name``.

    ``needs`` names the keys of the ``friction`` table that must be given (> 0 checked by the
    scene validation where they are lengths or speeds).
    """
    if not callable(factory):
        raise TypeError(f"friction law {name!r} must be callable")
    FRICTION_LAWS[name] = (factory, tuple(needs))


def friction_law_names() -> list[str]:
    """Every friction kind a scene may name."""
    return list(FRICTION_LAWS)


def friction_law(spec: Any, k: float) -> FrictionLaw:
    """The law of a scene's ``friction`` table (``kind``; ``k``: the constant law's value)."""
    if spec.kind not in FRICTION_LAWS:
        raise ValueError(f"friction kind {spec.kind!r}: allowed one of "
                         + ", ".join(repr(n) for n in FRICTION_LAWS))
    return FRICTION_LAWS[spec.kind][0](spec, k)
