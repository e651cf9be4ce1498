"""Loads the time step does not resolve, and runs whose energy balance does not close (issue
20.2, 20.3; the rule is in :mod:`fenics_rockfrac.run.resolution`).

The loaded patch at h = 0.02 takes steps of 1.67e-7 s: a Ricker of f0 = 1e8 Hz there used to
run silently to a final energy of 2.6e-5 J (2e-17 J at a resolving step), and one of 2e6 Hz (3
steps per period) ends with a balance residual of 7 % of the work, unflagged.
"""

import json

import pytest
from conftest import rockfrac

from fenics_rockfrac.run.resolution import (
    BALANCE_TOLERANCE,
    MIN_PULSE_STEPS,
    MIN_STEPS,
    balance_flag,
    check_time_resolution,
)
from fenics_rockfrac.scene import load_scene

PATCH = ["loaded-patch", "--set", "geometry.h=0.02", "--set", "output.fields=false",
         "--set", "output.png=false", "--no-progress"]
DT = 0.2 / 1.2e6  # the patch's step at h = 0.02 (t_end / steps, as summary.json has it)


def _ricker(f0, t0, t_end):
    return ["--set", f"scene.t_end={t_end}", "--set", "boundary.0.time.kind=ricker",
            "--set", f"boundary.0.time.f0={f0}", "--set", f"boundary.0.time.t0={t0}"]


def _one_line_error(r):
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("rockfrac: error: "), r.stderr
    return r.stderr


def test_a_pulse_below_two_steps_per_period_is_refused_before_the_first_step(tmp_path):
    out = tmp_path / "o"
    r = rockfrac("run", *PATCH, "--out", str(out), *_ricker(1e8, 2e-6, 5e-6))
    err = _one_line_error(r)
    assert "boundary[0].time: a Ricker pulse of f0 = 1e+08 Hz" in err
    assert "not resolved by the time step" in err and "numerics.dt" in err
    assert not (out / "summary.json").exists()  # nothing was stepped


def test_blast_source_names_the_unresolved_pulse_not_a_cell(tmp_path):
    """Issue 20.3: it stopped with exit 3, 'energy above ... largest in cell 79'."""
    r = rockfrac("run", "blast-source", "--set", "source.0.time.f0=1e7", "--out",
                 str(tmp_path / "o"), "--no-progress")
    err = _one_line_error(r)
    assert "source[0].time: a Ricker pulse of f0 = 1e+07 Hz" in err and "cell" not in err


def test_an_under_resolved_pulse_warns_and_its_open_balance_is_flagged(tmp_path):
    out = tmp_path / "o"
    r = rockfrac("run", *PATCH, "--out", str(out), *_ricker(2e6, 2e-6, 5e-6))
    assert r.returncode == 0, r.stderr
    warn = [ln for ln in r.stderr.splitlines() if ln.startswith("rockfrac: warning: ")]
    assert len(warn) == 2, r.stderr
    assert "boundary[0].time: a Ricker pulse of f0 = 2e+06 Hz" in warn[0]
    assert f"fewer than {MIN_STEPS}" in warn[0]
    assert "the energy balance does not close" in warn[1]
    s = json.loads((out / "summary.json").read_text())
    e = s["energies"]
    frac = abs(e["balance_residual"]) / max(e["total"], e["work"])
    assert frac > BALANCE_TOLERANCE and s["balance"]["residual_rel"] == pytest.approx(frac)
    assert s["balance"]["closed"] is False
    assert [w[len("rockfrac: warning: "):] for w in warn] == s["warnings"]


def test_a_resolved_pulse_runs_without_warning_and_its_balance_closes(tmp_path):
    out = tmp_path / "o"
    r = rockfrac("run", *PATCH, "--out", str(out), *_ricker(3e5, 4e-6, 8e-6))
    assert r.returncode == 0 and "warning" not in r.stderr, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["balance"]["closed"] is True and s["warnings"] == []
    assert s["balance"]["residual_rel"] < BALANCE_TOLERANCE


@pytest.mark.parametrize("time, n_warn", [
    ({"kind": "ramp", "t_ramp": 0.5 * DT}, 1),  # shorter than a step: a step load
    ({"kind": "ramp", "t_ramp": 3 * DT}, 0),  # a few steps: the mesh smears it as much
    ({"kind": "smooth", "t_ramp": 0.5 * DT}, 1),
    ({"kind": "table", "t": [0.0, 1e-5, 1e-5 + 0.2 * DT, 2e-5], "value": [0, 1, -1, 0]}, 1),
    ({"kind": "table", "t": [0.0, 5 * DT, 1e-5], "value": [0, 1, 1]}, 0),
    ({"kind": "ricker", "f0": 1 / (5 * DT), "t0": 1e-6}, 1),
    ({"kind": "constant"}, 0),
])
def test_the_rule_per_time_function(time, n_warn):
    sc = load_scene("loaded-patch").to_dict()
    sc["boundary"][0]["time"] = time
    from fenics_rockfrac.scene import validate

    lines = check_time_resolution(validate(sc), DT)
    assert len(lines) == n_warn, lines
    assert all(ln.startswith("boundary[0].time: ") and "\n" not in ln for ln in lines)
    if time["kind"] != "ricker":
        assert all("acts as a step load" in ln for ln in lines)


def test_the_refusal_threshold_is_two_steps_per_period():
    from fenics_rockfrac.errors import SetupError
    from fenics_rockfrac.scene import validate

    sc = load_scene("blast-source").to_dict()
    period = 1.0 / sc["source"][0]["time"]["f0"]
    check_time_resolution(validate(sc), period / MIN_PULSE_STEPS)  # just enough: a warning
    with pytest.raises(SetupError, match=r"source\[0\].time: a Ricker pulse"):
        check_time_resolution(validate(sc), 1.01 * period / MIN_PULSE_STEPS)


def test_balance_flag_measures_against_the_larger_of_energy_and_work():
    base = {"total": 1.0, "initial": 0.0, "work": 10.0}
    assert balance_flag({**base, "balance_residual": 0.09}) is None  # 0.9 % of the work
    assert "0.11" in balance_flag({**base, "balance_residual": 0.11})  # 1.1 %
    assert balance_flag({"total": 5.0, "initial": 5.0, "work": 0.0, "balance_residual": 0.04}
                        ) is None
