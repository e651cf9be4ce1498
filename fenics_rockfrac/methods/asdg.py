"""``asdg``: asynchronous spacetime DG by tent pitching (:mod:`fenics_rockfrac.asdg`).

A step of the run pipeline advances the front from one flat time to the next (numerics.dt
apart when given, else t_end / 20; with nucleation the crack-check interval split into parts
no longer than that); there the per-triangle traces are a DG state of the domain's DG space,
from which energies, fields, interface samples and errors come exactly as for the other
methods. Probes are read from the spacetime solution instead (:mod:`fenics_rockfrac.asdg.
probes`): each sample is the P_p polynomial of the spacetime tetrahedron covering (x_probe, t),
at times of their own, :meth:`ASDG.probe_times` (t_end in equal parts of at most
``output.probe_every`` times the tallest tent, and of at most 1/20 of the loads' shortest time
scale, e.g. a source's period), so that seismograms do not depend on the flat-front interval.
``numerics.cfl`` is the pitcher's fraction (< 1) of the causal front slope. The energy that
the boundary fluxes account for is the work, the radiated energy and what dissipative
boundary kinds take out (``term:boundary:<part>``, part of ``dissipated``); what is left is
the upwind dissipation.

Interfaces and cracks. The solver keeps the interface point fields (D, eta, gap, s_bar) at the
Gauss points of its interface edges; at every flat front they are also held by an
:class:`~fenics_rockfrac.interface_set.InterfaceSet` of the domain (the same points), the store
every other part of a run reads and writes: the crack driver gathers them for its check and
sets them on the modified mesh, the interface statistics of the summary and the samples of
interfaces.csv read them (its forms are compiled on a mesh's first read). Each step
ends by writing the solver's fields into the store and the next starts by reading them back,
so the store is always the current one. On a modified mesh
(:meth:`ASDG.rebuild`) a new solver is built on the new domain with the transferred traces,
its front flat at the time of the check, and tent pitching continues there; its work,
radiated energy, tents and elements add to those of the solvers before it.
"""

from __future__ import annotations

import math
import time
from typing import Any, ClassVar

import numpy as np

from fenics_rockfrac.dgspace import DGSpace
from fenics_rockfrac.diagnostics import locate_probes
from fenics_rockfrac.domain import Domain
from fenics_rockfrac.errors import SetupError
from fenics_rockfrac.forms.user import Extensions
from fenics_rockfrac.interface_set import InterfaceSet
from fenics_rockfrac.methods.base import DGStateMethod

__all__ = ["ASDG"]

POINT_FIELDS = ("D", "eta", "gap", "s_bar")
PROBE_SAMPLES_PER_SCALE = 20  # probe samples per load time scale (a source's period), at least
TENTS_PER_PULSE = 20  # tents (in time) per pulse period at least: the tallest tent
# what each retired solver adds to the run's totals (ASDG.rebuild)
_COUNTS = ("work", "radiated", "crack_work", "elements", "mode_iterations", "mode_unconverged",
           "tents")


class ASDG(DGStateMethod):
    """aSDG on a (serial) domain.

    Args:
        domain: The domain.
        extensions: Not supported (None).
    """

    name: ClassVar[str] = "asdg"
    counts_planned_steps: ClassVar[bool] = False  # the steps are flat fronts, not tents

    def __init__(self, domain: Domain, extensions: Extensions | None = None) -> None:
        super().__init__(domain, extensions)
        self.solve_s = 0.0
        self.rebuilds = 0
        self._done = dict.fromkeys(_COUNTS, 0.0)  # totals of the solvers before this one
        self._done_terms: dict[str, float] = {}  # their dissipative boundary parts' energy
        self._probe_times = np.zeros(0)  # the probes' sample times (probe_times), when built
        self._probes_taken = 0  # of them, taken from the solvers
        self._probes_held: tuple[np.ndarray, np.ndarray] | None = None  # not yet handed out
        self._build(0.0)
        self._probe_times = self.probe_times()
        self._attach_probes()
        self.y = self.solver.state()

    def _build(self, t0: float) -> None:
        """Space, solver (front flat at t0) and interface store on the current domain."""
        from fenics_rockfrac.asdg.solver import ASDGSolver

        num = self.scene.numerics
        self.space = DGSpace(self.domain, int(num.degree), num.kernel)
        try:
            self.solver = ASDGSolver(self.space, safety=float(num.cfl), t0=t0,
                                     max_height=self.max_tent_height())
        except ValueError as e:
            raise SetupError(str(e)) from None
        self._attach_probes()
        self.itf: InterfaceSet | None = None
        self._points: np.ndarray = np.zeros(0, dtype=np.int64)
        self._itf_forms = False
        if self.domain.interfaces is None:
            return
        from fenics_rockfrac.cracks.mirror import match

        # its forms (point tractions, statistics) are compiled when first read (sync_state):
        # the crack driver only reads and writes the fields, at every rebuild
        itf = InterfaceSet(self.domain, self.space.degree)
        # the store's point of every solver point (edge, Gauss point), by position
        self._points = match(itf.point_coordinates(),
                             self.solver.edge_points().reshape(-1, 2),
                             self.scene.geometry.h).reshape(self.solver.D.shape)
        self.itf = itf
        self._push()

    def max_tent_height(self) -> float:
        """The tallest tent: the shortest pulse period over :data:`TENTS_PER_PULSE` (else inf).

        A tent's time span is where the solution is one polynomial in time: a Ricker source
        (or pulse load) sampled by 6 tents per period gives seismograms 3.5x further from the
        closed form than DG-RK's on the same mesh (whose CFL step samples it hundreds of
        times); capped so, aSDG's explosive probes meet DG-RK's (tests/test_asdg_probes.py).
        Rises (ramps, tables) need no cap: after them the load is steady.
        """
        from fenics_rockfrac.run.resolution import time_scales

        pulses = [s.T for s in time_scales(self.scene) if s.pulse]
        return min(pulses) / TENTS_PER_PULSE if pulses else math.inf

    # --- probes -----------------------------------------------------------------------------
    def probe_interval(self) -> float:
        """The time between probe samples: ``output.probe_every`` probe steps.

        A probe step is aSDG's step-equivalent, the tallest tent (:meth:`load_dt`, at most the
        flat-front interval), and at most 1/:data:`PROBE_SAMPLES_PER_SCALE` of the shortest
        time scale of the scene's loads (a source's period 1/f0, a ramp's t_ramp:
        :func:`~fenics_rockfrac.run.resolution.time_scales`), so that a seismogram resolves
        what drives it whatever the flat-front interval.
        """
        from fenics_rockfrac.run.resolution import time_scales

        step = self.load_dt(self.target_dt())
        scales = [s.T for s in time_scales(self.scene)]
        if scales:
            step = min(step, min(scales) / PROBE_SAMPLES_PER_SCALE)
        return float(self.scene.output.probe_every * step)

    def probe_times(self) -> np.ndarray:
        """The probes' sample times after t = 0, fixed for the run (a modified mesh keeps them).

        t_end divided into equal parts no longer than :meth:`probe_interval`, t_end the last.
        """
        t_end = self.scene.scene.t_end
        n = max(1, math.ceil(t_end / self.probe_interval() - 1e-9))
        times = t_end * np.arange(1, n + 1) / n
        times[-1] = t_end
        return times

    def _attach_probes(self) -> None:
        """The solver reads the probe samples still to come inside its tents.

        In the cells the recorder's :class:`~fenics_rockfrac.diagnostics.Probes` picks.
        """
        pr = self.scene.probes
        names = [p.name for p in pr]
        pts = np.array([p.x for p in pr], dtype=float).reshape(-1, 2)
        _, mine, cells = locate_probes(self.domain.msh, names, pts)  # serial: every probe
        self._tent_probes = self.solver.sample_probes(pts[mine], cells,
                                                      self._probe_times[self._probes_taken:])

    def probe_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """The probe samples read inside the tents up to the current flat front.

        Each is the spacetime polynomial of the tetrahedron that covers (x_probe, t) (see
        :mod:`~fenics_rockfrac.asdg.probes`) at the times of :meth:`probe_times`.
        """
        times, values = self._tent_probes.take(self.solver.time)
        self._probes_taken += times.size
        if self._probes_held is not None:  # read by the solver a rebuild retired
            times = np.concatenate([self._probes_held[0], times])
            values = np.concatenate([self._probes_held[1], values])
            self._probes_held = None
        return times, values

    # --- the interface store ----------------------------------------------------------------
    def _push(self) -> None:
        """Solver -> store: the point fields at the flat front."""
        if self.itf is None:
            return
        for k in POINT_FIELDS:
            getattr(self.itf, k).x.array[self._points] = getattr(self.solver, k)
        self.itf.set_time(self.solver.time)

    def _pull(self) -> None:
        """Store -> solver (what the crack driver or a restore wrote there)."""
        if self.itf is None:
            return
        for k in POINT_FIELDS:
            getattr(self.solver, k)[:] = getattr(self.itf, k).x.array[self._points]

    @property
    def interfaces(self) -> InterfaceSet | None:
        """The interface fields at the flat front."""
        return self.itf

    def sync_state(self) -> None:
        """The state into the space's Function; the store's forms compiled on first use."""
        super().sync_state()
        if self.itf is not None and not self._itf_forms:
            import ufl

            v, sigma = ufl.split(self.space.q)
            self.itf.build(v, sigma, self.domain.mat, ufl.FacetNormal(self.space.msh))
            self.itf.compile()
            self._itf_forms = True

    # --- stepping ---------------------------------------------------------------------------
    def load_dt(self, dt: float) -> float:
        """About the tallest tent: the front's slope times the largest cell altitude, capped."""
        pt = self.solver.pitcher
        return min(dt, float(pt.slope * pt.H.max()), pt.max_height)

    def target_dt(self) -> float:
        """The interval between flat fronts: numerics.dt, else t_end / 20.

        With nucleation (and no numerics.dt) it is the crack-check interval
        (:func:`~fenics_rockfrac.cracks.network.check_interval`) divided into as few equal
        parts as keep it at most t_end / 20, so that the checks fall on flat fronts at the
        times DG-RK's checks take.
        """
        num, t_end = self.scene.numerics, self.scene.scene.t_end
        dt = num.dt if num.dt > 0 else t_end / 20
        if self.scene.nucleation.enabled and num.dt <= 0:
            from fenics_rockfrac.cracks.network import check_interval

            every = check_interval(self.scene, self.scene.geometry.h, self.domain.c_max)
            dt = every / math.ceil(every / dt - 1e-9)
        return dt

    def step(self, t: float, dt: float) -> None:
        """Pitch and solve tents until the whole front is at t + dt."""
        s0 = time.perf_counter()
        t_end = self.scene.scene.t_end
        target = t_end if abs(t + dt - t_end) <= 1e-12 * t_end else t + dt
        self._pull()
        # a sample meant at this flat front is read there, not in the next tents
        self._tent_probes.snap(target, 1e-9 * t_end)
        self.solver.advance(target)
        self._push()
        self.solve_s += time.perf_counter() - s0
        self.y = self.solver.state()
        self.integrals["work"] = self._done["work"] + self.solver.work
        self.integrals["radiated"] = self._done["radiated"] + self.solver.radiated
        for key in {*self._done_terms, *self.solver.dissipated}:
            self.integrals[f"term:{key}"] = (self._done_terms.get(key, 0.0)
                                             + self.solver.dissipated.get(key, 0.0))
        self.count_step()

    def _total(self, key: str) -> float:
        s = self.solver
        now = s.pitcher.tents if key == "tents" else getattr(s, key)
        return float(self._done[key] + now)

    # --- meshes that change -----------------------------------------------------------------
    def rebuild(self, domain: Domain, coeffs: np.ndarray | None = None) -> None:
        """Continue on ``domain``: a new solver, its front flat at the current time.

        On the same mesh (more interfaces) the state and the point fields carry over (fields
        by position). On a new mesh ``coeffs`` holds the DG coefficients by original cell index
        (the caller then sets the point fields in :attr:`interfaces`); without them the state
        is left zero for a restore.
        """
        from fenics_rockfrac.methods.dg_rk import transfer_interface_fields

        old_itf, y = self.itf, self.y  # the store is current: every step ends with a push
        same = domain.msh is self.domain.msh
        t0 = self.solver.time
        for key in _COUNTS:
            self._done[key] = self._total(key)
        for key, e in self.solver.dissipated.items():
            self._done_terms[key] = self._done_terms.get(key, 0.0) + e
        # the samples the retired solver read (the recorder takes them after the check)
        self._probes_held = self.probe_samples()
        self.domain = domain
        self._build(t0)
        self.rebuilds += 1
        if same:
            if y.size != self.space.new_vector().array.size:
                raise RuntimeError("rebuild changed the dof layout")
            transfer_interface_fields(old_itf, self.itf)
            self._pull()
        elif coeffs is not None:
            from fenics_rockfrac.cracks.mirror import scatter_cells

            y = scatter_cells(self.space, coeffs)
        else:
            y = self.space.new_vector().array.copy()
        self.restore_state(y)

    def refresh_geometry(self) -> None:
        """Vertices moved (topology unchanged): rebuild the solver on the same domain."""
        self.rebuild(self.domain)  # the new DGSpace re-reads the geometry

    def restore_state(self, y: np.ndarray) -> None:
        """Take a DG state vector as the traces of a flat front."""
        self.y = np.array(y, dtype=float)
        self.solver.trace = self.solver.from_state(self.y)

    # --- reports ----------------------------------------------------------------------------
    def model_terms(self) -> list[str]:
        """The spacetime forms the tents use."""
        kinds = {part.kind for part in self.domain.active_parts()}
        return ["spacetime:volume", "spacetime:front", "spacetime:vertical:bonded",
                *sorted(f"spacetime:vertical:{k}" for k in kinds)]

    def summary(self) -> dict[str, Any]:
        """Tents, spacetime elements, cost per element, rebuilds; ``asdg_interfaces``.

        ``asdg_interfaces``: the solver's gap range, mean D at its points, mode iterations
        (the per-interface statistics are ``interfaces``, as for every method).
        """
        n_el = int(self._total("elements"))
        out: dict[str, Any] = {
            "degree": self.space.degree, "dofs": self.space.num_dofs, "h_min": self.domain.h_min,
            "tents": int(self._total("tents")), "spacetime_elements": n_el,
            "safety": float(self.scene.numerics.cfl), "solve_s": self.solve_s,
            "us_per_element": 1e6 * self.solve_s / n_el if n_el else None,
            "rebuilds": self.rebuilds}
        if self.scene.interface and self.solver.gap.size:
            g, D = self.solver.gap, self.solver.D
            out["asdg_interfaces"] = {"min_gap": float(g.min()), "mean_gap": float(g.mean()),
                                      "max_gap": float(g.max()), "mean_D": float(D.mean()),
                                      "mode_iterations": int(self._total("mode_iterations")),
                                      "tents_unconverged_modes":
                                          int(self._total("mode_unconverged"))}
        return out
