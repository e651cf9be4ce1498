"""Does the time step resolve the loads? The rule, checked once before the first step.

Every load's time function g(t) (boundary loads, a traction part's pressure, sources,
crack-face pressures) has a shortest time scale T, and the run samples g at its steps (the RK
stages, the slab's quadrature, the tents): n = T / dt steps per time scale, with dt the time
over which the method samples its loads (:meth:`~fenics_rockfrac.methods.base.Method.load_dt`).

- **Pulses** (``ricker``, T = its period 1 / f0). A Ricker has no net impulse: sampled too
  coarsely it turns into one, and the run's energies are those of a load the scene does not
  contain. Below :data:`MIN_STEPS` (10) steps per period a one-line warning names the load, T,
  dt, n and the step that resolves it (at 10 the balance residual of a loaded patch is 0.5 %
  of the work, at 5 it is 2 %, at 3 7 %); below :data:`MIN_PULSE_STEPS` (2) the pulse aliases
  and the run is refused (exit 2, before the first step; ``blast-source`` with f0 = 1e7 used
  to end with exit 3 naming a cell).
- **Rises** (``ramp`` and ``smooth``: T = t_ramp; ``table``: T = its shortest rise, the least
  over the segments of dt_i |range| / |dv_i|, the time the steepest segment would take to cover
  the table's whole range). Below :data:`MIN_RISE_STEPS` (1) step per rise a warning says the
  load acts as a step load (or a table's features fall between steps). A rise over a few steps
  is no error: the mesh smears it as the step does (the paper's wellbore ramp of 750 ns takes
  3 steps at its default h, and its balance closes to 1e-4), and t_ramp = 0 is a step load.
- ``constant``: nothing to resolve.

A run whose energy balance does not close (:func:`balance_flag`: |balance_residual| above 1 %
of max(energy, work)) is flagged at the end as well, whatever the cause.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.forms.boundary import boundary_kind

if TYPE_CHECKING:
    from fenics_rockfrac.scene.schema import Scene

__all__ = ["BALANCE_TOLERANCE", "MIN_PULSE_STEPS", "MIN_RISE_STEPS", "MIN_STEPS", "TimeScale",
           "balance_flag", "balance_fraction", "check_time_resolution", "time_scales"]

MIN_STEPS = 10  # steps per pulse period below which it is under-resolved (warning)
MIN_PULSE_STEPS = 2  # steps per pulse period below which it aliases (refused)
MIN_RISE_STEPS = 1  # steps per rise below which a load acts as a step (warning)
BALANCE_TOLERANCE = 0.01  # |balance_residual| above this fraction of max(energy, |work|): flag


@dataclass(frozen=True)
class TimeScale:
    """The shortest time scale of one load's time function.

    Attributes:
        key: The scene key of the time function (``source[0].time``).
        what: The time function in words (``a Ricker pulse of f0 = 1e+07 Hz``).
        T: The time scale (s).
        name: What T is (``period 1/f0``, ``t_ramp``, ``shortest rise``).
        pulse: A pulse (a Ricker), else a rise (see the module).
    """

    key: str
    what: str
    T: float
    name: str
    pulse: bool = False


def _scale(key: str, tf: Any) -> TimeScale | None:
    kind = tf.kind
    if kind == "ricker" and tf.f0 > 0:
        return TimeScale(key, f"a Ricker pulse of f0 = {tf.f0:g} Hz", 1.0 / tf.f0,
                         "period 1/f0", pulse=True)
    if kind in ("ramp", "smooth") and tf.t_ramp > 0:
        return TimeScale(key, f"a {kind} over t_ramp = {tf.t_ramp:g} s", tf.t_ramp, "t_ramp")
    if kind == "table" and tf.t and tf.value:
        span = max(tf.value) - min(tf.value)
        rises = [(t1 - t0) * span / abs(v1 - v0) for t0, t1, v0, v1 in
                 zip(tf.t, tf.t[1:], tf.value, tf.value[1:], strict=False) if v1 != v0]
        if rises:
            return TimeScale(key, "a table", min(rises), "shortest rise")
    return None


def time_scales(scene: Scene) -> list[TimeScale]:
    """The time scale of every load of the scene that has one."""
    found: list[tuple[str, Any]] = []
    for i, b in enumerate(scene.boundary):
        kind = boundary_kind(b.kind)
        if kind.time_functions:
            found.append((f"boundary[{i}].time", b.time))
            if ("pressure_time" in kind.fields and b.pressure != 0.0
                    and b.pressure_time.kind != "same"):
                found.append((f"boundary[{i}].pressure_time", b.pressure_time))
    found += [(f"source[{i}].time", s.time) for i, s in enumerate(scene.source)]
    found += [(f"interface[{i}].time", itf.time) for i, itf in enumerate(scene.interface)
              if itf.pressure != 0.0]
    scales = [_scale(key, tf) for key, tf in found]
    return [s for s in scales if s is not None]


def check_time_resolution(scene: Scene, dt: float) -> list[str]:
    """The warnings of the rule above for a load step dt (the module explains the rule).

    Returns:
        One line per under-resolved load (empty when the step resolves every load).

    Raises:
        SetupError: for a pulse with fewer than :data:`MIN_PULSE_STEPS` steps per period.
    """
    lines = []
    for s in time_scales(scene):
        n = s.T / dt
        if n >= (MIN_STEPS if s.pulse else MIN_RISE_STEPS):
            continue
        if not s.pulse:
            lines.append(f"{s.key}: {s.what} ({s.name} {s.T:.3g} s) is shorter than the time "
                         f"step dt = {dt:.3g} s ({n:.2g} steps): the load acts as a step load; "
                         f"numerics.dt = {s.T / MIN_STEPS:.2g} resolves it")
            continue
        want = s.T / MIN_STEPS
        if n < MIN_PULSE_STEPS:
            raise SetupError(f"{s.key}: {s.what} (period {s.T:.3g} s) is not resolved by the "
                             f"time step dt = {dt:.3g} s ({n:.2g} steps per period; below "
                             f"{MIN_PULSE_STEPS} it aliases, {MIN_STEPS} are wanted): set "
                             f"numerics.dt = {want:.2g} or lower f0")
        lines.append(f"{s.key}: {s.what} ({s.name} {s.T:.3g} s) gets {n:.2g} time steps of "
                     f"dt = {dt:.3g} s (fewer than {MIN_STEPS}): the pulse is under-resolved "
                     f"in time; numerics.dt = {want:.2g} resolves it")
    return lines


def balance_fraction(energies: dict[str, float]) -> float:
    """|balance_residual| / max(energy, |work|) (the energy: the larger of final and initial).

    Measured against the initial energy too, so that a run that ends at rest is measured
    against what it held; 0 for a run that never held or received energy.
    """
    res = energies.get("balance_residual", 0.0)
    scale = max(abs(energies.get("total", 0.0)), abs(energies.get("initial", 0.0)),
                abs(energies.get("work", 0.0)))
    if not math.isfinite(res) or not math.isfinite(scale):
        return math.inf
    if res == 0.0:
        return 0.0
    return abs(res) / scale if scale > 0 else math.inf


def balance_flag(energies: dict[str, float]) -> str | None:
    """A one-line flag when :func:`balance_fraction` exceeds 1 %, else None."""
    frac = balance_fraction(energies)
    if frac <= BALANCE_TOLERANCE:
        return None
    res = energies.get("balance_residual", math.nan)
    return (f"the energy balance does not close: balance_residual = {res:.3g} is "
            f"{100 * frac:.3g} % of max(energy, work) (above {100 * BALANCE_TOLERANCE:g} %): "
            "the results are not to be trusted; a load the step does not resolve is the "
            "usual cause (see the warnings), else lower numerics.dt")
