import math

import pytest

from fenics_rockfrac.material import Material, MaterialError


def test_paper_wave_speeds():
    # MODEL.md section 8: c_d = 5589 m/s, c_s = 3137 m/s (granite); c_d = 2981 m/s (wellbore)
    m = Material.from_young(65e9, 0.27, 2600.0)
    assert m.c_d == pytest.approx(5589, abs=0.5)
    assert m.c_s == pytest.approx(3137, abs=0.5)
    assert Material.from_young(20e9, 0.2, 2500.0).c_d == pytest.approx(2981, abs=0.5)
    assert m.Z_1 == pytest.approx(2600.0 * m.c_d)
    assert m.Z_2 == pytest.approx(2600.0 * m.c_s)


def test_lame_roundtrip_and_plane_stress():
    m = Material.from_young(10.0, 0.3, 2.0)
    assert m.E == pytest.approx(10.0)
    assert m.nu == pytest.approx(0.3)
    ml = Material.from_lame(m.lam, m.mu, 2.0)
    assert ml.c_d == pytest.approx(m.c_d)
    ps = Material.from_young(10.0, 0.3, 2.0, plane="stress")
    # plane-stress P-wave modulus is E / (1 - nu^2)
    assert ps.rho * ps.c_d**2 == pytest.approx(10.0 / (1 - 0.3**2))
    assert ps.c_s == pytest.approx(m.c_s)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"E": 1.0, "nu": 0.5, "rho": 1.0}, "nu = 0.5"),
        ({"E": 1.0, "nu": -1.0, "rho": 1.0}, "nu = -1.0"),
        ({"E": 0.0, "nu": 0.2, "rho": 1.0}, "E = 0.0"),
        ({"E": -3.0, "nu": 0.2, "rho": 1.0}, "E = -3.0"),
        ({"E": 1.0, "nu": 0.2, "rho": 0.0}, "rho = 0.0"),
        ({"E": 1.0, "nu": 0.2, "rho": math.nan}, "rho = nan"),
    ],
)
def test_bad_material_refused(kwargs, fragment):
    with pytest.raises(MaterialError, match=fragment.replace(".", r"\.")):
        Material.from_young(**kwargs)


def test_bad_lame_refused():
    with pytest.raises(MaterialError, match="nu"):
        Material.from_lame(-1.0, 1.0, 1.0)
    with pytest.raises(MaterialError, match="mu = 0"):
        Material.from_lame(1.0, 0.0, 1.0)
