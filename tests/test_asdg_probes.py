"""aSDG probes read from the spacetime solution (issue 22 item 4).

* Inside the tents: a probe sample at a flat front's time is the flat-front state there (the
  DOLFINx evaluation of the recorder's probes) to round-off, on the compiled and the NumPy tent
  path, and the two paths' samples agree to round-off at every time in between.
* A point force and an explosive in an absorbing box (the scene of
  ``test_asdg_sources.py``) at aSDG's default flat-front interval (t_end / 20): the probes are
  sampled at least 20 times per source period, and the seismograms' misfit against the
  Gaussian-averaged closed form is compared with DG-RK's on the same mesh.
"""

import warnings

import numpy as np
import pytest
from conftest import dg_problem
from test_asdg_sources import F0, PROBES, T0_BOX, XS, _box, _exact

from fenics_rockfrac.asdg.solver import ASDGSolver
from fenics_rockfrac.diagnostics import Probes, StateViews, locate_probes
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate
from fenics_rockfrac.sources import SourceWarning

ROUND_OFF = 1e-12  # relative, as in test_asdg.py
POINTS = np.array([[0.21, -0.13], [-0.33, 0.27], [0.05, 0.4]])


@pytest.mark.parametrize("p", [1, 2])
def test_tent_samples_equal_the_flat_front_state_and_the_paths_agree(p):
    """A Ricker point force in an absorbing box: samples at flat fronts (0.1, 0.2) and at times
    between them, read inside the tents; at the flat fronts they are the state's values."""
    src = {"kind": "point-force", "x": list(XS), "radius": 0.12, "force": [1.0, 0.5],
           "time": {"kind": "ricker", "f0": 3.0, "t0": 0.15}}
    space = dg_problem(validate(_box(0.5, 0.1, [src], degree=p))).space
    names = [f"p{i}" for i in range(len(POINTS))]
    _, mine, cells = locate_probes(space.msh, names, POINTS)
    flat = (0.1, 0.2)
    times = np.sort(np.concatenate([np.linspace(0.0, 0.2, 14)[1:], flat]))
    views = StateViews(space.W)
    ref = Probes(views, names, POINTS)
    got = {}
    for kernel in ("c", "numpy"):
        s = ASDGSolver(space, kernel=kernel)
        tp = s.sample_probes(POINTS[mine], cells, times)
        rows = []
        for T in flat:
            s.advance(T)
            t, vals = tp.take(T)
            assert t[-1] == T and np.all(t <= T)
            rows.append(vals)
            views.update(s.state())
            ref.record(T)
            state = ref.rows[-1].reshape(-1, 5)
            scale = np.abs(state).max()
            assert scale > 0
            assert np.abs(vals[-1] - state).max() < ROUND_OFF * scale, (kernel, T)
        got[kernel] = np.concatenate(rows)
        assert got[kernel].shape == (times.size, len(POINTS), 5)
    scale = np.abs(got["numpy"]).max()
    assert np.abs(got["c"] - got["numpy"]).max() < ROUND_OFF * scale


def _run(kind, method):
    src = {"kind": kind, "x": list(XS), "radius": 0.12, "force": [1.0, 0.5], "moment": 0.3,
           "time": {"kind": "ricker", "f0": F0, "t0": T0_BOX}}
    sc = _box(0.8, 0.1, [src], method=method, degree=2, t_end=1.1,
              probes=[{"name": n, "x": list(x)} for n, x in PROBES.items()],
              output={"fields": False, "png": False, "probe_every": 1})
    with warnings.catch_warnings():  # R = 0.12 at h = 0.1; aSDG's 20 flat fronts: 7 a period
        warnings.simplefilter("ignore")
        return run_scene(validate(sc), None, progress=False)


def _misfit(run, kind):
    """Max over probes of max_t |v - v_exact| / max_t |v_exact| at the run's probe times."""
    t = np.asarray(run.probes.times)
    out = []
    for name, x in PROBES.items():
        ex = _exact(kind, x, t)
        v = np.vstack([run.probes.series(name, c) for c in ("vx", "vy")])
        out.append(float(np.abs(v - ex).max() / np.abs(ex).max()))
    return max(out)


@pytest.mark.parametrize("kind", ["point-force", "explosive"])
def test_default_interval_probes_sample_the_period_and_meet_dg_rk(kind):
    """Measured (the run's misfit: max over probes and time, relative to the peak): point
    force aSDG 7.3 %, DG-RK 6.8 % (1.06x); explosive aSDG 2.2 %, DG-RK 1.6 % (1.37x). The
    tents are capped at 1/20 of the Ricker's period (ASDG.max_tent_height); at 1/10 the
    explosive's ratio is 2.6x, uncapped (0.07 s tents, 6 per period) 3.5x. Before (probes at
    the 21 flat fronts) the seismograms had 7 samples per period."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SourceWarning)
        asdg, rk = _run(kind, "asdg"), _run(kind, "dg-rk")
    assert asdg["steps"] == 20  # the default flat-front interval
    t = np.asarray(asdg.probes.times)
    assert t[0] == 0.0 and t[-1] == pytest.approx(1.1)
    assert np.diff(t).max() <= (1.0 / F0) / 20 * (1 + 1e-9)  # >= 20 samples per period
    ea, ed = _misfit(asdg, kind), _misfit(rk, kind)
    assert ea < 1.5 * ed, (ea, ed)
