"""Sources in aSDG (issue 14.2): the tent load, its work, and the closed forms of line sources.

Checks, from the parts to the whole:

* the collapsed spacetime rule integrates polynomials of degree 2p + 3 exactly;
* over a run the tents apply exactly the asked impulse F int g dt and moment M0 int g dt
  (g linear: the rule is exact), and the compiled and NumPy tent paths agree to round-off;
* the closed forms (:mod:`fenics_rockfrac.exact_sources`, time domain) agree with an
  independent frequency-domain evaluation (Hankel functions, FFT);
* a point force and an explosive in an absorbing box: aSDG's and DG-RK's probes against the
  Gaussian-averaged closed form, and the energy booked by aSDG (work >= 0 put in, upwind
  dissipation >= 0 and never decreasing).
"""

import math
import warnings

import numpy as np
import pytest
from conftest import dg_problem

from fenics_rockfrac.asdg.solver import ASDGSolver
from fenics_rockfrac.asdg.sources import collapsed_rule
from fenics_rockfrac.exact_sources import (
    gaussian_average,
    line_explosion_velocity,
    line_force_velocity,
)
from fenics_rockfrac.run import run_scene
from fenics_rockfrac.scene import validate
from fenics_rockfrac.sources import SourceWarning
from fenics_rockfrac.timefunctions import ricker, ricker_rate

ROUND_OFF = 1e-12  # relative, as in test_asdg.py
UNIT = {"E": 1.0, "nu": 0.25, "rho": 1.0}  # plane strain: lambda = mu = 0.4
LAM = MU = 0.4
XS = (0.013, -0.021)  # off the vertices
SIDES = ("left", "right", "bottom", "top")


def _box(half, h, sources, method="asdg", degree=1, t_end=0.3, **upd):
    num = {"method": method, "degree": degree, "cfl": 0.9 if method == "asdg" else 0.5}
    sc = {"scene": {"t_end": t_end},
          "geometry": {"width": 2 * half, "height": 2 * half, "origin": [-half, -half],
                       "h": h, "mesh": "unstructured"},
          "material": dict(UNIT), "source": sources,
          "boundary": [{"side": s, "kind": "absorbing"} for s in SIDES],
          "numerics": num, "output": {"fields": False, "png": False}}
    for key, val in upd.items():
        sc[key] = {**sc.get(key, {}), **val} if isinstance(val, dict) else val
    return sc


@pytest.mark.parametrize("p", [1, 2])
def test_collapsed_rule_is_exact_to_degree_2p_plus_3(p):
    """int_ref X^a Y^b Z^c = a! b! c! / (a + b + c + 3)! for a + b + c <= 2p + 3."""
    X, w = collapsed_rule(p)
    f = math.factorial
    for a in range(2 * p + 4):
        for b in range(2 * p + 4 - a):
            for c in range(2 * p + 4 - a - b):
                got = np.sum(w * X[:, 0] ** a * X[:, 1] ** b * X[:, 2] ** c)
                assert got == pytest.approx(f(a) * f(b) * f(c) / f(a + b + c + 3), rel=1e-13)


@pytest.mark.parametrize("kind", ["point-force", "explosive"])
def test_tents_apply_the_exact_impulse_and_moment(kind):
    """With g(t) = t the source's load summed over every tetrahedron up to a flat front T is
    F T^2/2 (tested with a uniform velocity) and M0 T^2/2 (tested with (x - x_s)/2): the
    rule is exact for g linear and f_h carries the exact force and moment."""
    T = 0.2
    src = {"kind": kind, "x": list(XS), "radius": 0.12, "force": [0.7, -0.4], "moment": 0.3,
           "time": {"kind": "table", "t": [0.0, 1.0], "value": [0.0, 1.0]}}
    s = ASDGSolver(dg_problem(validate(_box(0.5, 0.1, [src]))).space)
    seen = np.zeros(3)
    inner = s.sources.load

    def record(X, cell, k):
        out = inner(X, cell, k)
        if out is not None:
            sel, b = out
            b = b.reshape(sel.size, s.nn, 5)
            J = np.transpose(X[sel, 1:] - X[sel, :1], (0, 2, 1))
            nodes = X[sel, :1] + np.einsum("nij,aj->nai", J, s.X_tet)  # (n, nn, 3)
            d = nodes[:, :, :2] - np.array(XS)
            seen[:2] += b[:, :, :2].sum(axis=1).sum(axis=0)
            seen[2] += 0.5 * np.sum(b[:, :, :2] * d)
        return out

    s.sources.load = record
    s.advance(T)
    assert s.source_tets > 0
    # the net force of f_h (F, or ~1e-9 M0/R for the explosive: the projection's), as DG-RK
    import ufl
    from dolfinx import fem

    from fenics_rockfrac.sources import source_density

    f = source_density(s.domain.scene.source[0], s.domain.msh, s.p).f
    net = np.array([fem.assemble_scalar(fem.form(f[i] * ufl.dx)) for i in range(2)])
    np.testing.assert_allclose(seen[:2], net * T**2 / 2, rtol=0,
                               atol=ROUND_OFF * np.abs(net).max() if kind == "point-force"
                               else ROUND_OFF * src["moment"] / src["radius"])
    if kind == "point-force":
        np.testing.assert_allclose(net, src["force"], rtol=ROUND_OFF)
    else:
        assert seen[2] == pytest.approx(src["moment"] * T**2 / 2, rel=ROUND_OFF)


@pytest.mark.parametrize("p", [1, 2])
def test_compiled_and_numpy_tents_agree_with_sources(p):
    """A point force (Ricker) and an explosive (smooth ramp) in an absorbing box."""
    srcs = [{"kind": "point-force", "x": list(XS), "radius": 0.08, "force": [1.0, 0.5],
             "time": {"kind": "ricker", "f0": 3.0, "t0": 0.3}},
            {"kind": "explosive", "x": [0.2, 0.1], "radius": 0.06, "moment": 0.3,
             "time": {"kind": "smooth", "t_ramp": 0.1}}]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SourceWarning)  # h = 0.1 does not resolve R = 0.06
        space = dg_problem(validate(_box(0.5, 0.1, srcs, degree=p))).space
    runs = {}
    for kernel in ("numpy", "c"):
        s = ASDGSolver(space, kernel=kernel)
        s.advance(0.25)
        runs[kernel] = s
    ref, got = runs["numpy"], runs["c"]
    assert got.source_tets == ref.source_tets > 0
    assert np.abs(got.trace - ref.trace).max() < ROUND_OFF * np.abs(ref.trace).max()
    scale = abs(ref.work) + abs(ref.radiated)
    assert got.work == pytest.approx(ref.work, rel=0, abs=ROUND_OFF * scale)
    assert got.source_work == pytest.approx(ref.source_work, rel=0, abs=ROUND_OFF * scale)
    assert ref.source_work > 0


# --- closed forms ---------------------------------------------------------------------------
F0, T0 = 2.5, 0.65  # Ricker: g(0) ~ e^-26, the medium starts at rest


def _hankel_velocity(x, t, kind):
    """The same velocities from the frequency domain: G^(omega) of Hankel functions, FFT.

    rho G^ = I g_b + grad grad (Phi_a - Phi_b), g_c = i H0(k_c r) / (4 c^2),
    Phi_c = -c^2 g_c / omega^2 (e^{-i omega t}); the explosive: v^ = -(M0/rho) grad g_a g'^.
    """
    from scipy.special import hankel1

    dt, n = 1e-3, 2**17  # a 131 s window: the 1/t tails have died when it wraps
    ts = np.arange(n) * dt
    w = 2 * np.pi * np.fft.fftfreq(n, dt)
    rate = n * dt * np.fft.ifft(ricker_rate(F0, T0, 1)(ts))  # int g' e^{i w t} dt
    a, b = math.sqrt(LAM + 2 * MU), math.sqrt(MU)
    r = math.hypot(*x)
    gam = np.asarray(x) / r
    pos = np.flatnonzero(w > 0)
    om = w[pos]
    ka, kb = om / a, om / b
    H0 = {c: hankel1(0, k * r) for c, k in (("a", ka), ("b", kb))}
    H1 = {c: hankel1(1, k * r) for c, k in (("a", ka), ("b", kb))}
    spec = np.zeros((2, n), complex)
    if kind == "point-force":
        F = np.array([1.0, 0.5])
        # F'' and F'/r of F(r) = H0(k r)
        d2 = {c: -k**2 * (H0[c] - H1[c] / (k * r)) for c, k in (("a", ka), ("b", kb))}
        d1 = {c: -k * H1[c] / r for c, k in (("a", ka), ("b", kb))}
        for i in range(2):
            for j in range(2):
                dij = float(i == j)
                G = dij * 1j * H0["b"] / (4 * b**2) - 1j / (4 * om**2) * (
                    (d2["a"] - d2["b"]) * gam[i] * gam[j]
                    + (d1["a"] - d1["b"]) * (dij - gam[i] * gam[j]))
                spec[i, pos] += G * F[j]
    else:
        radial = -0.3 * (1j / (4 * a**2)) * (-ka * H1["a"])
        spec[:, pos] = gam[:, None] * radial[None, :]
    neg = np.flatnonzero(w < 0)
    mirror = np.round(-w[neg] / w[1]).astype(int)
    ok = mirror < n // 2
    spec[:, neg[ok]] = np.conj(spec[:, mirror[ok]])
    v = np.real(np.fft.fft(spec * rate[None, :], axis=1)) / (n * dt)
    return np.array([np.interp(t, ts, v[i]) for i in range(2)])


def _closed(kind, x, t, n=200):
    if kind == "point-force":
        return line_force_velocity(x, t, force=(1.0, 0.5), rho=1.0, lam=LAM, mu=MU,
                                   rate=ricker_rate(F0, T0, 1), n=n)
    return line_explosion_velocity(x, t, moment=0.3, rho=1.0, lam=LAM, mu=MU,
                                   rate2=ricker_rate(F0, T0, 2), n=n)


@pytest.mark.parametrize("kind", ["point-force", "explosive"])
def test_closed_forms_agree_with_the_frequency_domain(kind):
    x = np.array([0.3, 0.17])
    t = np.linspace(0.0, 1.6, 161)  # on the FFT grid
    v = _closed(kind, x, t)
    scale = np.abs(v).max()
    assert np.abs(_closed(kind, x, t, n=100) - v).max() < 1e-12 * scale  # converged in n
    # FFT: 1e-3 s sampling of g', 131 s window (measured 4e-7 and 3e-7)
    assert np.abs(_hankel_velocity(x, t, kind) - v).max() < 1e-5 * scale
    g, dg = ricker(F0, T0), ricker_rate(F0, T0, 1)
    e = 1e-6
    assert (g(0.7 + e) - g(0.7 - e)) / (2 * e) == pytest.approx(float(dg(0.7)), rel=1e-8)


# --- the whole: aSDG and DG-RK against the closed form --------------------------------------
PROBES = {"a": (0.35, 0.2), "b": (-0.1, 0.4)}
T0_BOX = 0.45  # g(0) = 4e-6 of its peak: the medium starts at rest to that level


def _probe_run(kind, method):
    src = {"kind": kind, "x": list(XS), "radius": 0.12, "force": [1.0, 0.5], "moment": 0.3,
           "time": {"kind": "ricker", "f0": F0, "t0": T0_BOX}}
    sc = _box(0.8, 0.1, [src], method=method, degree=2, t_end=1.1,
              probes=[{"name": n, "x": list(x)} for n, x in PROBES.items()],
              output={"fields": False, "png": False, "probe_every": 1})
    if method == "asdg":
        sc["numerics"]["dt"] = 0.02  # flat fronts, where the probes read the state
    return run_scene(validate(sc), None, progress=False)


def _exact(kind, x, t):
    d = np.asarray(x) - np.asarray(XS)
    if kind == "point-force":
        def point(y):
            return line_force_velocity(y, t, force=(1.0, 0.5), rho=1.0, lam=LAM, mu=MU,
                                       rate=ricker_rate(F0, T0_BOX, 1), n=120)
    else:
        def point(y):
            return line_explosion_velocity(y, t, moment=0.3, rho=1.0, lam=LAM, mu=MU,
                                           rate2=ricker_rate(F0, T0_BOX, 2), n=120)
    return gaussian_average(point, d, 0.12)


@pytest.mark.parametrize("kind", ["point-force", "explosive"])
def test_source_in_an_absorbing_box_asdg_equals_dg_rk_within_their_errors(kind):
    """Velocity seismograms 0.4 m from a Ricker line force / line explosion (p = 2, h = 0.1,
    R = 0.12): each method against the Gaussian-averaged closed form, and the two against each
    other (aSDG read at its flat fronts, DG-RK interpolated there).

    Measured (max over the seismogram, relative to its peak; aSDG / DG-RK / their difference):
    point force, probe a (P-dominated) 1.0 / 1.0 / 0.2 %, probe b (S-dominated, 2.5 cells per
    S wavelength: the mesh's dispersion, shared by both) 7.3 / 6.9 / 1.2 %; explosive
    1.6 / 1.6 / 0.3 % and 2.6 / 1.2 / 1.5 %. The issue's criterion, the difference within the
    sum of the errors, holds by the triangle inequality; what is asserted is stronger: the two
    methods agree with each other better than the worse of them agrees with the closed form
    (ratio 0.17-0.56 measured), and both follow the closed form to 10 % of its peak.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SourceWarning)
        runs = {m: _probe_run(kind, m) for m in ("asdg", "dg-rk")}
    ta = np.asarray(runs["asdg"].probes.times)
    td = np.asarray(runs["dg-rk"].probes.times)
    assert ta[-1] == pytest.approx(1.1) and td[-1] == pytest.approx(1.1)
    for name, x in PROBES.items():
        ex = _exact(kind, x, ta)
        peak = np.abs(ex).max()
        va = np.vstack([runs["asdg"].probes.series(name, c) for c in ("vx", "vy")])
        vd = np.vstack([np.interp(ta, td, runs["dg-rk"].probes.series(name, c))
                        for c in ("vx", "vy")])
        ea = np.abs(va - ex).max() / peak
        ed = np.abs(vd - ex).max() / peak
        assert ea < 0.1 and ed < 0.1, (name, ea, ed)
        assert np.abs(va - vd).max() / peak < max(ea, ed), name
    # the energy: what the source put in is carried, radiated or dissipated (upwind, >= 0)
    e = runs["asdg"]["energies"]
    assert e["work"] > 0 and e["dissipated"] >= 0
    assert abs(e["balance_residual"]) < 1e-9 * e["work"]
    assert e["work"] == pytest.approx(runs["dg-rk"]["energies"]["work"], rel=0.01)


RECEIVERS = {"near": (0.25, 0.0), "far": (0.5, 0.0)}


def _lamb_run(method, h):
    """A vertical Ricker line force 0.2 m under a free surface (a Lamb-type problem), absorbing
    elsewhere; two receivers on the surface."""
    src = {"kind": "point-force", "x": [XS[0], -0.2], "radius": 0.08, "force": [0.0, 1.0],
           "time": {"kind": "ricker", "f0": F0, "t0": T0_BOX}}
    sc = _box(0.8, h, [src], method=method, degree=2, t_end=1.0,
              geometry={"height": 0.9, "origin": [-0.8, -0.9]},
              boundary=[{"side": s, "kind": "absorbing"} for s in ("left", "right", "bottom")]
              + [{"side": "top", "kind": "free"}],
              probes=[{"name": n, "x": list(x)} for n, x in RECEIVERS.items()],
              output={"fields": False, "png": False, "probe_every": 1})
    if method == "asdg":
        sc["numerics"]["dt"] = 0.02
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SourceWarning)
        return run_scene(validate(sc), None, progress=False)


def test_lamb_type_source_under_a_free_surface_asdg_and_dg_rk_converge_together():
    """A line force under a free surface (P, S and the Rayleigh wave at the receivers; no closed
    form here): the finest DG-RK run (h = 0.05, p = 2) is the reference. At h = 0.1 each method
    is off it by about 7 % of the peak while the two differ by 0.9 % (near) and 4.3 % (far)
    (asserted: less than the smaller error); at h = 0.05 they differ by 0.6 % and 0.9 %
    (asserted < 1.5 % and below a third of the h = 0.1 error): both converge to one solution."""
    runs = {(m, h): _lamb_run(m, h) for m in ("asdg", "dg-rk") for h in (0.1, 0.05)}
    ta = np.asarray(runs[("asdg", 0.1)].probes.times)

    def seis(run, name):
        t = np.asarray(run.probes.times)
        return np.vstack([np.interp(ta, t, run.probes.series(name, c)) for c in ("vx", "vy")])

    for name in RECEIVERS:
        ref = seis(runs[("dg-rk", 0.05)], name)
        peak = np.abs(ref).max()

        def off(a, b, peak=peak):
            return float(np.abs(a - b).max() / peak)

        a1, d1 = seis(runs[("asdg", 0.1)], name), seis(runs[("dg-rk", 0.1)], name)
        err = min(off(a1, ref), off(d1, ref))
        assert off(a1, d1) < err, name
        close = off(seis(runs[("asdg", 0.05)], name), ref)
        assert close < 0.015 and close < err / 3, (name, close, err)
