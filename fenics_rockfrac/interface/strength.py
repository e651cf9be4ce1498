"""Effective stresses, failure criteria and compressive strength (MODEL.md §6).

An effective stress is a function ``s_eff(s1, tau, **params)`` of the bonded normal traction
s1 (tension positive) and the tangential traction magnitude tau, written with the op namespace
so that it works on floats, NumPy arrays and UFL alike. Damage is driven toward D_t(s_eff) of
(13) with strength s_bar. Built-ins:

- ``l2``:  sqrt(<s1>+^2 + (beta tau)^2); tensile strength s_bar, shear strength s_bar/beta (14)-(15)
- ``mc``:  tau + k s1 (Mohr-Coulomb); tensile strength s_bar/k, shear strength s_bar (16)-(18)
- ``mc-cutoff``: max(tau + k s1, s_bar s1 / t_cut): Mohr-Coulomb with a tension cut-off at
  t_cut (the paper's §6 direction: tensile strength no longer bound to k; compression as MC)

Matched parameters (19): beta = 1/k and s_bar_MC = k s_bar_l2 give both the same tensile and
shear strengths. Users add their own with :func:`register_effective_stress`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from fenics_rockfrac.ops import ops_for

__all__ = [
    "EFFECTIVE_STRESSES",
    "compressive_strength",
    "critical_plane",
    "fracture_angle",
    "l2",
    "matched_mc",
    "mohr_coulomb",
    "mohr_coulomb_cutoff",
    "model_parameters",
    "model_strength",
    "register_effective_stress",
    "strength_table",
    "traction_on_plane",
]


def l2(s1: Any, tau: Any, beta: float = 1.0) -> Any:
    """l2 (Tresca-like) effective stress, (14)."""
    ops = ops_for(s1, tau)
    t = ops.max(s1, 0.0)
    return ops.sqrt(t * t + (beta * tau) ** 2)


def mohr_coulomb(s1: Any, tau: Any, k: float = 0.3) -> Any:
    """Mohr-Coulomb effective stress tau + k s1, (16)."""
    return tau + k * s1


def mohr_coulomb_cutoff(s1: Any, tau: Any, k: float = 0.3, s_bar: float = 1.0,
                        t_cut: float = 1.0) -> Any:
    """Mohr-Coulomb with a tension cut-off: failure at s1 = t_cut in pure tension."""
    ops = ops_for(s1, tau)
    return ops.max(tau + k * s1, s_bar * s1 / t_cut)


EFFECTIVE_STRESSES: dict[str, Callable[..., Any]] = {
    "l2": l2,
    "mc": mohr_coulomb,
    "mc-cutoff": mohr_coulomb_cutoff,
}


def register_effective_stress(name: str, func: Callable[..., Any]) -> None:
    """Make ``func(s1, tau, **params)`` available as effective-stress model ``name``."""
    if not callable(func):
        raise TypeError(f"effective stress {name!r} must be callable")
    EFFECTIVE_STRESSES[name] = func


def matched_mc(k: float, s_bar_l2: float) -> dict[str, float]:
    """(19): l2 with beta = 1/k and MC with s_bar = k s_bar_l2 share tensile/shear strengths."""
    return {"beta": 1.0 / k, "s_bar_mc": k * s_bar_l2}


def traction_on_plane(sigma: np.ndarray, theta: Any) -> tuple[Any, Any]:
    """Normal traction s1 and shear magnitude tau on a plane of direction angle theta.

    theta is measured from the x axis; sigma is a 2x2 stress tensor.
    """
    t = np.array([np.cos(theta), np.sin(theta)])
    n = np.array([-np.sin(theta), np.cos(theta)])
    s = np.einsum("ij,j...->i...", sigma, n)
    s1 = np.sum(s * n, axis=0)
    tau = np.abs(np.sum(s * t, axis=0))
    return s1, tau


def critical_plane(sigma: np.ndarray, model: str | Callable[..., Any],
                   **params: float) -> tuple[float, float]:
    """The plane that maximises s_eff: (direction angle from the x axis in [0, pi), max).

    A grid search refined by a bounded scalar minimisation.
    """
    f = EFFECTIVE_STRESSES[model] if isinstance(model, str) else model

    def seff(th: float) -> float:
        s1, tau = traction_on_plane(sigma, th)
        return float(f(s1, tau, **params))

    grid = np.linspace(0.0, np.pi, 721, endpoint=False)
    s1, tau = traction_on_plane(sigma, grid)
    vals = np.asarray(f(s1, tau, **params), dtype=float)
    i = int(np.argmax(vals))
    h = grid[1] - grid[0]
    res = minimize_scalar(lambda th: -seff(th), bounds=(grid[i] - h, grid[i] + h),
                          method="bounded", options={"xatol": 1e-10})
    th = float(res.x) % np.pi
    return th, -float(res.fun)


def compressive_strength(model: str, k: float, sigma_bar: float = 1.0,
                         t_cut: float | None = None) -> float:
    """Uniaxial compressive strength in closed form.

    With tensile strength sigma_bar and shear strength tau_bar = k sigma_bar: l2 (20)
    2 k sigma_bar; MC (21) 2 sigma_bar k^2 (1 + sqrt(1 + 1/k^2)) (= 2 c cos(phi)/(1 - sin(phi)),
    c = tau_bar); the cut-off model is MC in compression.
    """
    if model == "l2":
        return 2.0 * k * sigma_bar
    if model in ("mc", "mc-cutoff"):
        return 2.0 * sigma_bar * k * (k + math.sqrt(1.0 + k * k))
    raise ValueError(f"no closed-form compressive strength for model {model!r}")


def fracture_angle(model: str, k: float) -> float:
    """Fracture angle from the loading axis under uniaxial compression (radians).

    pi/4 for l2; pi/4 - phi/2 (phi = atan k) for MC and its cut-off variant.
    """
    if model == "l2":
        return math.pi / 4
    return math.pi / 4 - 0.5 * math.atan(k)


def model_parameters(model: str, k: float, sigma_bar: float = 1.0,
                     t_cut: float | None = None) -> dict[str, float]:
    """Parameters of each built-in for tensile strength sigma_bar and shear k sigma_bar (19)."""
    if model == "l2":
        return {"beta": 1.0 / k} if k > 0 else {"beta": math.inf}
    if model == "mc":
        return {"k": k}
    if model == "mc-cutoff":
        return {"k": k, "s_bar": k * sigma_bar, "t_cut": sigma_bar if t_cut is None else t_cut}
    raise ValueError(f"model {model!r}; built-ins: {', '.join(EFFECTIVE_STRESSES)}")


def model_strength(model: str, k: float, sigma_bar: Any) -> Any:
    """The strength s_bar a model's effective stress is compared with (19).

    For tensile strength sigma_bar and shear strength k sigma_bar: sigma_bar for l2 (and user
    models), k sigma_bar for mc and mc-cutoff (their s_eff = tau + k s1 is a shear measure).

    The paper samples sigma_bar (Weibull, (22)) and reads the compressive strengths
    p_bar_l2 = 0.6 sigma_bar and p_bar_MC = 0.8064 sigma_bar at k = 0.3 off it.
    """
    return k * sigma_bar if model in ("mc", "mc-cutoff") else sigma_bar


def strength_table(k: float, sigma_bar: float = 1.0) -> list[dict[str, float | str]]:
    """p_bar / sigma_bar, p_bar / tau_bar and the fracture angle for each built-in model."""
    rows: list[dict[str, float | str]] = []
    for model in ("l2", "mc", "mc-cutoff"):
        p = compressive_strength(model, k, sigma_bar)
        rows.append({
            "model": model, "k": k,
            "p_bar/s_bar": p / sigma_bar,
            "p_bar/tau_bar": 2.0 if model == "l2" else 2.0 * (k + math.sqrt(1.0 + k * k)),
            "theta_deg": math.degrees(fracture_angle(model, k)),
        })
    return rows
