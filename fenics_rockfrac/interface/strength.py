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

import inspect
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from fenics_rockfrac.ops import ops_for

__all__ = [
    "EFFECTIVE_STRESSES",
    "compressive_strength",
    "critical_plane",
    "critical_planes",
    "effective_stress",
    "effective_stress_names",
    "find_effective_stress",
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
# Installed plug-ins name their effective stresses in this entry-point group (pyproject.toml:
# [project.entry-points."fenics_rockfrac.effective_stress"] name = "package.module:function"),
# so a scene (and every process of an ensemble) can name them without running user code from
# the scene file itself.
ENTRY_POINT_GROUP = "fenics_rockfrac.effective_stress"


def register_effective_stress(name: str, func: Callable[..., Any]) -> None:
    """Make ``func(s1, tau, **params)`` available as effective-stress model ``name``."""
    if not callable(func):
        raise TypeError(f"effective stress {name!r} must be callable")
    EFFECTIVE_STRESSES[name] = func


def _entry_points() -> dict[str, Any]:
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def find_effective_stress(name: str) -> Callable[..., Any] | None:
    """The effective stress called ``name``: built-in, registered, or an installed entry point.

    An entry point is loaded (and registered) on first use; None if nothing has that name.
    """
    if name in EFFECTIVE_STRESSES:
        return EFFECTIVE_STRESSES[name]
    ep = _entry_points().get(name)
    if ep is None:
        return None
    func = ep.load()
    register_effective_stress(name, func)
    return func


def effective_stress(name: str) -> Callable[..., Any]:
    """Like :func:`find_effective_stress`, but a missing name raises ValueError."""
    f = find_effective_stress(name)
    if f is None:
        raise ValueError(f"effective stress {name!r}: allowed one of "
                         + ", ".join(repr(m) for m in effective_stress_names()))
    return f


def effective_stress_names() -> list[str]:
    """Every name a scene may give: built-ins, registered ones and installed entry points."""
    return list(dict.fromkeys([*EFFECTIVE_STRESSES, *sorted(_entry_points())]))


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


def _plane_values(f: Callable[..., Any], sxx: np.ndarray, syy: np.ndarray, sxy: np.ndarray,
                  th: np.ndarray, params: dict[str, float]) -> np.ndarray:
    """s_eff on planes th (broadcast against the states), n = (-sin, cos), t = (cos, sin)."""
    c, s = np.cos(th), np.sin(th)
    sn_x = -sxx * s + sxy * c
    sn_y = -sxy * s + syy * c
    return np.asarray(f(-s * sn_x + c * sn_y, np.abs(c * sn_x + s * sn_y), **params),
                      dtype=float)


def critical_planes(sxx: Any, syy: Any, sxy: Any, model: str | Callable[..., Any],
                    params: dict[str, float], n_angles: int = 720) -> tuple[np.ndarray, ...]:
    """For each stress state, the plane direction maximising s_eff (vectorised over states).

    Plane direction angles theta in [0, pi) from the x axis; the traction on a plane of normal
    n = (-sin theta, cos theta) gives s1 = n.sigma.n and tau = ``|t.sigma.n|``. The best of a
    grid of n_angles is refined by three parabolic steps on shrinking brackets (to ~1e-12 for a
    smooth maximum).

    Returns:
        (theta_best, s_eff_max, theta_conjugate): the maximiser, its value, and the mirror
        plane about the principal axes (equally critical in uniaxial compression; equal to
        theta_best where the maximum is unique up to symmetry).
    """
    f = effective_stress(model) if isinstance(model, str) else model
    sxx, syy, sxy = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (sxx, syy, sxy))
    th = np.linspace(0.0, np.pi, n_angles, endpoint=False)[:, None]
    vals = _plane_values(f, sxx[None], syy[None], sxy[None], th, params)
    theta = th[np.argmax(vals, axis=0), 0]
    h = np.pi / n_angles
    for _ in range(3):
        ym, y0, yp = (_plane_values(f, sxx, syy, sxy, theta + d, params) for d in (-h, 0, h))
        den = ym - 2 * y0 + yp
        shift = np.clip(np.where(den < 0, 0.5 * (ym - yp) / np.where(den < 0, den, -1.0), 0.0),
                        -1, 1)
        theta = theta + shift * h
        h = h / 16
    theta = theta % np.pi
    smax = _plane_values(f, sxx, syy, sxy, theta, params)
    phi = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # principal axis angle
    conj = (2 * phi - theta) % np.pi
    return theta, smax, conj


def critical_plane(sigma: np.ndarray, model: str | Callable[..., Any],
                   **params: float) -> tuple[float, float]:
    """The plane of one stress tensor that maximises s_eff: (angle in [0, pi), maximum)."""
    th, smax, _ = critical_planes(sigma[0, 0], sigma[1, 1], sigma[0, 1], model, params)
    return float(th[0]), float(smax[0])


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
    if model in ("mc", "mc-cutoff"):
        return math.pi / 4 - 0.5 * math.atan(k)
    raise ValueError(f"no closed-form fracture angle for model {model!r}")


def model_parameters(model: str | Callable[..., Any], k: float, strength: float | None = None,
                     beta: float = 0.0, t_cut: float = 0.0) -> dict[str, float]:
    """The parameters of a model's effective stress: the one place for the matching (19).

    Given the friction k and the strength ``strength`` the model's s_eff is compared with
    (:func:`model_strength` of a unit tensile strength when None): beta = 1/k for l2 (tensile
    strength s_bar, shear strength s_bar / beta = k s_bar), and for the cut-off model s_bar =
    strength and t_cut = strength / k (the tensile strength MC would have). ``beta`` or
    ``t_cut`` > 0 override the matched values. Any function's parameters are filled by name
    from {k, beta, s_bar, t_cut}.
    """
    f = effective_stress(model) if isinstance(model, str) else model
    s_bar = float(model_strength(model, k, 1.0)) if strength is None else float(strength)
    avail = {"k": float(k), "beta": beta or (1.0 / k if k > 0 else math.inf), "s_bar": s_bar,
             "t_cut": t_cut or (s_bar / k if k > 0 else math.inf)}
    names = inspect.signature(f).parameters
    return {n: v for n, v in avail.items() if n in names}


def model_strength(model: str | Callable[..., Any], k: float, sigma_bar: Any) -> Any:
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
