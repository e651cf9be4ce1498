"""Isotropic linear-elastic materials: moduli, wave speeds and impedances (MODEL.md section 1).

In 2D the in-plane response is that of plane strain (default) or plane stress. Plane stress is
plane strain with the effective Lame constant ``lambda* = 2 lambda mu / (lambda + 2 mu)``; every
in-plane quantity below (``lam2d``, ``c_d``, ``Z_1``) uses the effective constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = ["Material", "MaterialError", "impedances", "material_from_spec"]


def impedances(rho: Any, lam: Any, mu: Any) -> tuple[Any, Any]:
    """Normal and tangential impedances (Z1, Z2) = (rho c_d, rho c_s) of eq. (2).

    Z1 = sqrt(rho (lam + 2 mu)), Z2 = sqrt(rho mu): the one place these are written. Works
    elementwise on floats (returns floats), NumPy arrays and UFL expressions (``lam``: the 2D
    Lame constant, plane stress already folded in).
    """
    from fenics_rockfrac.ops import ops_for  # lazy: UFL is not needed for plain numbers

    ops = ops_for(rho, lam, mu)
    Z1, Z2 = ops.sqrt(rho * (lam + 2 * mu)), ops.sqrt(rho * mu)
    if all(isinstance(a, int | float) for a in (rho, lam, mu)):
        return float(Z1), float(Z2)
    return Z1, Z2


class MaterialError(ValueError):
    """A material parameter is out of its physical range."""


@dataclass(frozen=True)
class Material:
    """An isotropic material given by (lambda, mu, rho); build it with a classmethod.

    Attributes:
        lam: First Lame constant (Pa), three-dimensional.
        mu: Shear modulus (Pa).
        rho: Mass density (kg/m^3).
        plane: ``"strain"`` or ``"stress"``: the 2D reduction.
    """

    lam: float
    mu: float
    rho: float
    plane: str = "strain"

    def __post_init__(self) -> None:
        for name in ("lam", "mu", "rho"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise MaterialError(f"material.{name} = {value!r} must be a finite number")
        if self.rho <= 0:
            raise MaterialError(f"material.rho = {self.rho} must be > 0 (kg/m^3)")
        if self.mu <= 0:
            raise MaterialError(f"material.mu = {self.mu} must be > 0 (Pa)")
        # Strong ellipticity in 3D: lambda + 2 mu/3 > 0  <=>  -1 < nu < 0.5.
        if self.lam + 2.0 * self.mu / 3.0 <= 0:
            raise MaterialError(
                f"material: lambda = {self.lam}, mu = {self.mu} give nu outside (-1, 0.5); "
                "need lambda + 2 mu / 3 > 0"
            )
        if self.plane not in ("strain", "stress"):
            raise MaterialError(f"material.plane = {self.plane!r}; allowed: 'strain', 'stress'")

    @classmethod
    def from_young(cls, E: float, nu: float, rho: float, plane: str = "strain") -> Material:
        """Material from Young's modulus E (Pa), Poisson ratio nu and density rho."""
        for name, value in (("E", E), ("nu", nu), ("rho", rho)):
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise MaterialError(f"material.{name} = {value!r} must be a finite number")
        if E <= 0:
            raise MaterialError(f"material.E = {E} must be > 0 (Pa)")
        if not -1.0 < nu < 0.5:
            raise MaterialError(f"material.nu = {nu} must satisfy -1 < nu < 0.5")
        if rho <= 0:
            raise MaterialError(f"material.rho = {rho} must be > 0 (kg/m^3)")
        lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
        mu = E / (2.0 * (1.0 + nu))
        return cls(lam=lam, mu=mu, rho=rho, plane=plane)

    @classmethod
    def from_lame(cls, lam: float, mu: float, rho: float, plane: str = "strain") -> Material:
        """Material from the Lame constants (Pa) and density rho."""
        return cls(lam=lam, mu=mu, rho=rho, plane=plane)

    @property
    def E(self) -> float:
        """Young's modulus (Pa)."""
        return self.mu * (3.0 * self.lam + 2.0 * self.mu) / (self.lam + self.mu)

    @property
    def nu(self) -> float:
        """Poisson's ratio."""
        return self.lam / (2.0 * (self.lam + self.mu))

    @property
    def lam2d(self) -> float:
        """Effective first Lame constant of the 2D model (plane strain: lambda)."""
        if self.plane == "stress":
            return 2.0 * self.lam * self.mu / (self.lam + 2.0 * self.mu)
        return self.lam

    @property
    def c_d(self) -> float:
        """Dilatational (P) wave speed of the 2D model, eq. (1)."""
        return math.sqrt((self.lam2d + 2.0 * self.mu) / self.rho)

    @property
    def c_s(self) -> float:
        """Shear (S) wave speed, eq. (1)."""
        return math.sqrt(self.mu / self.rho)

    @property
    def c_R(self) -> float:
        """Rayleigh wave speed, by bisection.

        The root xi = c/c_s in (0, 1) of (2 - xi^2)^2 = 4 sqrt(1 - xi^2 c_s^2/c_d^2)
        sqrt(1 - xi^2).
        """
        k2 = (self.c_s / self.c_d) ** 2

        def f(xi: float) -> float:
            x2 = xi * xi
            return (2.0 - x2) ** 2 - 4.0 * math.sqrt(1.0 - x2 * k2) * math.sqrt(1.0 - x2)

        lo, hi = 1e-6, 1.0 - 1e-15  # f(lo) < 0 < f(1)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
        return 0.5 * (lo + hi) * self.c_s

    @property
    def Z_1(self) -> float:
        """Normal impedance rho c_d, eq. (2)."""
        return float(impedances(self.rho, self.lam2d, self.mu)[0])

    @property
    def Z_2(self) -> float:
        """Tangential impedance rho c_s, eq. (2)."""
        return float(impedances(self.rho, self.lam2d, self.mu)[1])


def material_from_spec(m: Any, plane: str = "strain") -> Material:
    """A :class:`Material` from a scene's material table (E, nu, rho or lam, mu, rho)."""
    if m.E is not None:
        return Material.from_young(m.E, m.nu, m.rho, plane=plane)
    return Material.from_lame(m.lam, m.mu, m.rho, plane=plane)
