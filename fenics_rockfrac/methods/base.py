"""The interface every time discretisation implements, so that one run pipeline drives all.

A method is built from a :class:`~fenics_rockfrac.domain.Domain` (and optional user
:class:`~fenics_rockfrac.forms.user.Extensions`); the pipeline
(:mod:`fenics_rockfrac.run.pipeline`) asks it for the step it wants on the current mesh
(:meth:`Method.target_dt`), advances it (:meth:`Method.step`), reads its energies and energy
integrals (:attr:`Method.integrals`), evaluates probes and fields through its views
(:meth:`Method.views`), and after a crack check hands it a modified domain
(:meth:`Method.rebuild`) or tells it that vertices moved (:meth:`Method.refresh_geometry`).

Everything the pipeline, the recorder (:mod:`~fenics_rockfrac.run.recorder`), the health
check (:mod:`~fenics_rockfrac.run.health`), checkpoints and the crack driver
(:mod:`~fenics_rockfrac.cracks.driver`) use of a method is declared here, with a default where
a method may do without it; the crack driver and checkpoints take a :class:`DGStateMethod`.

Energy bookkeeping is the same for every method: ``integrals`` holds the time integrals of
the load work, the radiated power and, where the method has one, the power dE/dt as the
scheme sees it; what is left of E - E0 = work + radiated - dissipated is the dissipation.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from fenics_rockfrac.capabilities import METHODS, Capabilities, method_options

if TYPE_CHECKING:
    from fenics_rockfrac.dgspace import DGSpace
    from fenics_rockfrac.diagnostics import StateViews
    from fenics_rockfrac.domain import Domain
    from fenics_rockfrac.forms.user import Extensions
    from fenics_rockfrac.interface_set import InterfaceSet
    from fenics_rockfrac.scene.schema import Scene

__all__ = ["DGStateMethod", "Method"]


class Method(ABC):
    """A time discretisation of a scene on a domain.

    Attributes:
        name: The registry name (``numerics.method``).
        domain: The current domain.
        integrals: Energy time integrals (``work``, ``radiated``, ``power`` when the scheme
            integrates dE/dt, ``remesh``, and method-specific ones).
        steps_by_method: Steps taken under each scheme (the pipeline reports it).
        energy_slack: The fraction of the load work the scheme may gain by itself (the health
            check allows it; 0: none).
        counts_planned_steps: Whether the pipeline's steps are the method's own, so that their
            number is refused above ``--max-steps`` before stepping (aSDG's are its flat
            fronts, not its tents: False).
    """

    name: ClassVar[str]
    counts_planned_steps: ClassVar[bool] = True
    energy_slack: float = 0.0

    def __init__(self, domain: Domain, extensions: Extensions | None = None) -> None:
        self.domain = domain
        self.extensions = extensions
        self.integrals: dict[str, float] = {"work": 0.0, "radiated": 0.0}
        self.steps_by_method: dict[str, int] = {}

    @classmethod
    def capabilities(cls) -> Capabilities:
        """What the method supports (from the registry)."""
        return METHODS[cls.name].capabilities

    @property
    def scene(self) -> Scene:
        """The scene of the current domain."""
        return self.domain.scene

    @property
    def options(self) -> Any:
        """The method's own ``[numerics]`` options (its registry entry's dataclass; or None)."""
        return method_options(self.scene)

    # --- stepping ---------------------------------------------------------------------------
    @abstractmethod
    def target_dt(self) -> float:
        """The step the scene asks for on the current mesh (the pipeline divides t_end by it)."""

    def load_dt(self, dt: float) -> float:
        """The longest time over which the method samples its loads' time functions.

        The pipeline's step dt, unless the method steps its loads in smaller pieces (aSDG's
        tents); :mod:`fenics_rockfrac.run.resolution` compares it with the loads' time
        scales.
        """
        return dt

    @abstractmethod
    def step(self, t: float, dt: float) -> None:
        """Advance the state from t to t + dt."""

    def before_step(self) -> Any:
        """What :meth:`after_step` needs to integrate the displacement (None: nothing)."""
        return None

    def after_step(self, dt: float, before: Any) -> None:
        """Integrate the displacement over the step just taken (methods that carry one)."""
        return None

    def count_step(self) -> None:
        """Record one step under this method's name."""
        self.steps_by_method[self.name] = self.steps_by_method.get(self.name, 0) + 1

    # --- state ------------------------------------------------------------------------------
    @abstractmethod
    def views(self) -> StateViews:
        """Velocity and stress Functions holding the current state (for probes and fields)."""

    @abstractmethod
    def energies(self) -> tuple[float, float]:
        """Kinetic and strain energy of the current state (reduced over ranks)."""

    def probe_samples(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Probe samples the method read itself since the last call, or None.

        None (the default): the recorder evaluates the probes in the state every
        ``output.probe_every`` steps. A method that reads them between its steps (aSDG, inside
        its tents) returns the times (m,) and values (m, n_probes, 5) in the order of
        :data:`~fenics_rockfrac.diagnostics.PROBE_FIELDS`, the same on every rank.
        """
        return None

    @property
    def work(self) -> float:
        """Integrated load work."""
        return self.integrals["work"]

    @property
    def radiated(self) -> float:
        """Integrated power through absorbing/exact boundaries (negative: energy left)."""
        return self.integrals["radiated"]

    def dissipated(self, energy: float, energy0: float) -> float:
        """Energy lost: work + radiated - the integral of dE/dt (or E - E0 without one)."""
        power = self.integrals.get("power", energy - energy0 - self.integrals.get("remesh", 0.0))
        return self.work + self.radiated - power

    @property
    def interfaces(self) -> InterfaceSet | None:
        """The interface fields (methods with interfaces)."""
        return None

    def sync_state(self) -> None:
        """Make the state readable by the interface fields' forms (before sampling them)."""
        return None

    def state_vector(self) -> np.ndarray | None:
        """The state as a DG vector (DG-state methods; None otherwise)."""
        return None

    def model_terms(self) -> list[str]:
        """Names of the terms and kernels the method assembles."""
        return []

    def summary(self) -> dict[str, Any]:
        """Method-specific entries of summary.json."""
        return {}

    # --- meshes that change -----------------------------------------------------------------
    def rebuild(self, domain: Domain, coeffs: np.ndarray | None = None) -> None:
        """Continue on a modified domain (methods with nucleation).

        Args:
            domain: The same mesh with more interfaces (the state carries over), or a new mesh.
            coeffs: On a new mesh, the DG coefficients by original cell index (None: the state
                is left zero, for a restore).
        """
        raise NotImplementedError(f"method {self.name!r} cannot continue on a modified mesh")

    def refresh_geometry(self) -> None:
        """Vertices moved (topology and dofs unchanged): re-read the cell geometry."""
        raise NotImplementedError(f"method {self.name!r} cannot continue on a modified mesh")

    # --- checkpoints ------------------------------------------------------------------------
    def checkpoint_state(self) -> np.ndarray:
        """The state as an array of the DG layout (methods with checkpoints)."""
        raise NotImplementedError(f"method {self.name!r} has no checkpoints")

    def restore_state(self, y: np.ndarray) -> None:
        """Continue from a state given in the layout of :meth:`checkpoint_state`."""
        raise NotImplementedError(f"method {self.name!r} has no checkpoints")


class DGStateMethod(Method):
    """A method whose state is a DG (v, sigma) vector of a :class:`DGSpace` (``self.y``).

    It also carries the displacement since t = 0, u = int v dt, in DG P_p (the velocity's
    space of the views), integrated by the trapezoidal rule over each step of the pipeline
    (second order; for aSDG a step is the interval between flat fronts, ``numerics.dt``). It
    is an output (fields, checkpoints, moved with the mesh by the crack transfer); the
    physics does not use it.
    """

    space: DGSpace
    y: np.ndarray
    u: np.ndarray | None = None  # displacement, in the views' velocity layout
    _views: StateViews | None = None
    _views_space: DGSpace | None = None
    _vmap: np.ndarray | None = None
    _vmap_space: DGSpace | None = None

    def views(self) -> StateViews:
        """The state views, updated."""
        if self._views is None or self._views_space is not self.space:
            from fenics_rockfrac.diagnostics import StateViews

            self._views = StateViews(self.space.W)
            self._views_space = self.space
        self._velocity_map()  # u sized for the current space
        self._views.update(self.y, self.u)
        return self._views

    def _velocity_map(self) -> np.ndarray:
        """Indices of the velocity entries of ``y``, in the views' (and ``u``'s) order."""
        if self._vmap is None or self._vmap_space is not self.space:
            from fenics_rockfrac.diagnostics import collapse_dg

            self._vmap = np.asarray(collapse_dg(self.space.W, 0)[1]).reshape(-1)
            self._vmap_space = self.space
            if self.u is None or self.u.size != self._vmap.size:
                self.u = np.zeros(self._vmap.size)
        return self._vmap

    def before_step(self) -> np.ndarray:
        """The velocity at the start of the step."""
        return self.y[self._velocity_map()].copy()

    def after_step(self, dt: float, before: np.ndarray) -> None:
        """The trapezoidal rule: u += dt (v_start + v_end) / 2."""
        vm = self._velocity_map()
        assert self.u is not None
        self.u += 0.5 * dt * (before + self.y[vm])

    def displacement_state(self) -> np.ndarray:
        """The displacement in the layout of ``y`` (the velocity entries; zero elsewhere)."""
        vm = self._velocity_map()
        out = np.zeros_like(self.y)
        assert self.u is not None
        out[vm] = self.u
        return out

    def set_displacement_state(self, uy: np.ndarray) -> None:
        """Take a displacement given in the layout of ``y`` (see :meth:`displacement_state`)."""
        self.u = np.asarray(uy)[self._velocity_map()].copy()

    def energies(self) -> tuple[float, float]:
        """Kinetic and strain energy of the state."""
        return self.space.energies(self.y)

    def sync_state(self) -> None:
        """Put the state into the space's Function (UFL evaluations read it)."""
        self.space.q.x.array[:] = self.y

    def state_vector(self) -> np.ndarray:
        """The DG state vector ``y``."""
        return self.y

    def summary(self) -> dict[str, Any]:
        """The degree and the dofs of the DG space."""
        return {"degree": self.space.degree, "dofs": self.space.num_dofs}

    def checkpoint_state(self) -> np.ndarray:
        """The DG state vector."""
        return self.y

    def restore_state(self, y: np.ndarray) -> None:
        """Take a DG state vector (owned and ghost entries)."""
        self.y[:] = y
