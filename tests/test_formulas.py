"""Each formula once: impedances, the contact/slip decision, the two sides, the C declarations.

Every path (floats, NumPy, UFL; DG-RK's forms and aSDG's tents) calls the one function of a
formula; these tests check that function against its closed form and the backends against
each other, and that the C declarations cffi sees are the ones the compiler checks.
"""

import re
from pathlib import Path

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from fenics_rockfrac.interface import riemann as R
from fenics_rockfrac.interface.modes import (
    bonded_parts,
    interface_modes,
    mode_weights,
    target_values,
)
from fenics_rockfrac.material import Material, impedances

rng = np.random.default_rng(2101)
PKG = Path(__file__).resolve().parents[1] / "fenics_rockfrac"


@pytest.fixture(scope="module")
def square():
    """A unit square: the integral of a constant UFL expression over it is its value."""
    msh = mesh.create_unit_square(MPI.COMM_SELF, 1, 1)
    return msh, ufl.Measure("dx", msh, metadata={"quadrature_degree": 0})


def _evaluator(msh, dx, names, build):
    """Compile build(constants) once; return values(**floats or 2-vectors) -> outputs."""
    c = {k: fem.Constant(msh, np.zeros(shape) if shape else 0.0) for k, shape in names.items()}
    outs = build(c)
    forms = [fem.form(o * dx) for o in outs]

    def values(**vals):
        for k, v in vals.items():
            c[k].value = v
        return np.array([fem.assemble_scalar(f) for f in forms])

    return values


# --- 1. impedances ------------------------------------------------------------------------


def test_impedances_closed_form_and_every_backend(square):
    m = Material.from_young(65e9, 0.27, 2600.0)
    Z1, Z2 = impedances(m.rho, m.lam2d, m.mu)
    assert isinstance(Z1, float) and isinstance(Z2, float)
    assert Z1 == pytest.approx(m.rho * m.c_d, rel=1e-15)  # rho c_d, eq. (2)
    assert Z2 == pytest.approx(m.rho * m.c_s, rel=1e-15)
    assert (m.Z_1, m.Z_2) == (Z1, Z2)
    ps = Material.from_young(20e9, 0.2, 2500.0, plane="stress")  # plane stress: lam2d
    assert ps.Z_1 == pytest.approx(ps.rho * np.sqrt((ps.lam2d + 2 * ps.mu) / ps.rho), rel=1e-15)
    rho, lam, mu = rng.uniform(1.0, 5.0, size=(3, 20))
    A1, A2 = impedances(rho, lam, mu)
    np.testing.assert_array_equal(A1, np.sqrt(rho * (lam + 2 * mu)))
    np.testing.assert_array_equal(A2, np.sqrt(rho * mu))
    np.testing.assert_array_equal(A1, [impedances(*x)[0] for x in zip(rho, lam, mu, strict=True)])
    msh, dx = square
    ev = _evaluator(msh, dx, {"rho": (), "lam": (), "mu": ()},
                    lambda c: impedances(c["rho"], c["lam"], c["mu"]))
    for x in zip(rho[:5], lam[:5], mu[:5], strict=True):
        np.testing.assert_allclose(ev(rho=x[0], lam=x[1], mu=x[2]), impedances(*x), rtol=1e-14)


# --- 2. the contact/slip decision -----------------------------------------------------------

N = 400


def _random_points():
    """States around every switch: signs of s_B,1 and the opening, tau_B near k <-s_B,1>+."""
    sB_n = rng.normal(size=N)
    sB_n[:20] = 0.0
    k = rng.uniform(0.0, 1.0, N)
    tau_B = np.abs(k * np.maximum(-sB_n, 0) * rng.uniform(0.5, 1.5, N))
    tau_B[20:40] = 0.0
    opening = rng.normal(size=N) * 1e-3
    opening[40:60] = 0.0
    D, eta = rng.uniform(0, 1, size=(2, N))
    D[60:80], eta[80:100] = 1.0, 1.0
    return sB_n, tau_B, opening, D, eta, k


def test_interface_modes_closed_form():
    sB_n, tau_B, opening, D, eta, k = _random_points()
    gap_tol = 1e-9
    gap = opening + gap_tol
    M = interface_modes(sB_n, tau_B, gap - gap_tol, D, eta, k)
    # MODEL.md section 4: separation where s_B,1 > 0 or the gap is open; (6) for slip
    sep = (sB_n > 0) | (gap > gap_tol)
    gamma = np.where(tau_B > k * np.maximum(-sB_n, 0.0), 0.0, 1.0)
    np.testing.assert_array_equal(M.separating, sep.astype(float))
    np.testing.assert_array_equal(M.gamma, gamma)
    np.testing.assert_array_equal(M.eta, eta * (~sep))
    a_B = 1 - D + D * M.eta * gamma
    a_SL = D * M.eta * (1 - gamma)
    a_S = D * (1 - M.eta)
    for got, want in zip((M.a_B, M.a_SL, M.a_S), (a_B, a_SL, a_S), strict=True):
        np.testing.assert_array_equal(got, want)
    assert {0.0, 1.0} <= set(np.unique(M.gamma)) and {0.0, 1.0} <= set(np.unique(M.separating))


def test_interface_modes_ufl_chooses_the_numpy_modes(square):
    msh, dx = square
    names = {k: () for k in ("sB_n", "tau_B", "opening", "D", "eta", "k")}
    ev = _evaluator(msh, dx, names, lambda c: list(interface_modes(**c)))
    pts = _random_points()
    M = np.array(interface_modes(*pts))
    for i in rng.choice(N, 60, replace=False).tolist() + list(range(0, 100, 10)):
        got = ev(**{k: float(p[i]) for k, p in zip(names, pts, strict=True)})
        np.testing.assert_allclose(got, M[:, i], rtol=0, atol=1e-15)


def _random_sides(n_pts):
    th = rng.uniform(0, 2 * np.pi, n_pts)
    n = np.array([np.cos(th), np.sin(th)])
    s_p, s_m, v_p, v_m = rng.normal(size=(4, 2, n_pts))
    Z = rng.uniform(0.5, 4.0, size=(4, n_pts))
    return R.Side(s_p, v_p, Z[0], Z[1]), R.Side(s_m, v_m, Z[2], Z[3]), n


def test_tent_slip_flux_is_the_model_slip_for_the_decided_direction(square):
    """The tents' fixed-direction slip (forms.spacetime.slip_flux, compiled into the C tent
    kernel) with the slip sign and weights of the mode decision gives the model's target
    values (modes.target_values) to round-off, wherever the interface is in contact."""
    from fenics_rockfrac.forms.spacetime import slip_flux

    msh, dx = square
    names = {"s_p": (2,), "s_m": (2,), "v_p": (2,), "v_m": (2,), "n": (2,), "Z1p": (),
             "Z2p": (), "Z1m": (), "Z2m": (), "k": (), "sign": (), "a_B": (), "a_SL": (),
             "a_S": ()}

    def build(c):
        p = R.Side(c["s_p"], c["v_p"], c["Z1p"], c["Z2p"])
        m = R.Side(c["s_m"], c["v_m"], c["Z1m"], c["Z2m"])
        n = c["n"]
        B = R.bonded(p, m, n)
        SL = slip_flux(p, m, n, c["k"], c["sign"])
        SE = R.separation(p, m, 0.0 * n, n)  # the tents' free separation part
        out = []
        for f in ("s", "v_plus", "v_minus"):
            T = c["a_B"] * getattr(B, f) + c["a_SL"] * getattr(SL, f) + c["a_S"] * getattr(SE, f)
            out += [T[0], T[1]]
        return out

    ev = _evaluator(msh, dx, names, build)
    P, M, n = _random_sides(N)
    B = R.bonded(P, M, n)
    sB_n, tau_B = bonded_parts(B.s, n)
    tau_s = -B.s[0] * n[1] + B.s[1] * n[0]  # along (-n_y, n_x), as aSDG's mode iteration
    k = rng.uniform(0.1, 0.9, N)
    D, eta = rng.uniform(0, 1, size=(2, N))
    D[: N // 2] = 1.0
    opening = np.where(rng.uniform(size=N) < 0.8, -1.0, 1.0)
    modes = interface_modes(sB_n, np.abs(tau_s), opening, D, eta, k)
    np.testing.assert_allclose(np.abs(tau_s), tau_B, rtol=1e-12, atol=1e-15)
    T = target_values(P, M, n, D, modes.eta, modes.gamma, k, 0.0 * n)
    want = np.concatenate([T.s, T.v_plus, T.v_minus])  # (6, N)
    contact = modes.a_SL > 0  # slip weight only where in contact and slipping
    idx = np.flatnonzero(contact)[:40].tolist() + np.flatnonzero(~contact)[:20].tolist()
    assert len(idx) == 60
    for i in idx:
        got = ev(s_p=P.s[:, i], s_m=M.s[:, i], v_p=P.v[:, i], v_m=M.v[:, i], n=n[:, i],
                 Z1p=P.Z1[i], Z2p=P.Z2[i], Z1m=M.Z1[i], Z2m=M.Z2[i], k=k[i],
                 sign=-1.0 if tau_s[i] < 0 else 1.0, a_B=modes.a_B[i], a_SL=modes.a_SL[i],
                 a_S=modes.a_S[i])
        np.testing.assert_allclose(got, want[:, i], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sum(mode_weights(D, modes.eta, modes.gamma)), 1.0, atol=1e-15)


# --- 3. the two sides -----------------------------------------------------------------------


def test_sides_swap_symmetry():
    """Swapping '+' and '-' (and n) gives the same fluxes with the sides exchanged."""
    P, M, n = _random_sides(50)
    swap = (R.Side(-M.s, M.v, M.Z1, M.Z2), R.Side(-P.s, P.v, P.Z1, P.Z2))  # s = sigma n
    for f, args in ((R.bonded, ()), (R.slip, (0.4,)), (R.separation, (0.0 * n,))):
        A = f(P, M, *args, n)
        Bf = f(*swap, *args, -n)
        np.testing.assert_allclose(Bf.s, -A.s, atol=1e-12)
        np.testing.assert_allclose(Bf.v_plus, A.v_minus, atol=1e-12)
        np.testing.assert_allclose(Bf.v_minus, A.v_plus, atol=1e-12)
    with pytest.raises(AttributeError):
        P.s = 0.0  # frozen


# --- 4. the C declarations ------------------------------------------------------------------

_C_DEF = re.compile(r"^(?!static\b)(?:int|void|double)\s+(\w+)\s*\(", re.MULTILINE)


@pytest.mark.parametrize("src, header, module", [
    ("kernels/_bulk.c", "kernels/_bulk.h", "fenics_rockfrac.kernels._cbulk"),
    ("asdg/_tents.c", "asdg/_tents.h", "fenics_rockfrac.asdg.ctents"),
])
def test_cffi_declarations_are_the_header_the_c_source_includes(src, header, module):
    import importlib

    c_text, h_text = (PKG / src).read_text(), (PKG / header).read_text()
    assert f'#include "{Path(header).name}"' in c_text
    assert importlib.import_module(module)._CDEF == h_text  # cffi's cdef is the header
    assert not re.search(r"^#", h_text, re.MULTILINE)  # nothing cffi's cdef cannot read
    # the structs are defined only in the header
    for name in re.findall(r"\}\s*(\w+);", h_text):
        assert not re.search(rf"\}}\s*{name};", c_text), name
    # every exported C function is declared there (the compiler checks the prototypes)
    exported = set(_C_DEF.findall(c_text))
    declared = set(re.findall(r"^\w+\s+(\w+)\s*\(", h_text, re.MULTILINE))
    assert exported and exported == declared


def test_loop_kernel_source_starts_with_its_cdef():
    from fenics_rockfrac.asdg import kernels

    assert kernels._LOOP_CDEF.strip() in kernels._LOOP_SRC.split("typedef")[0]
