"""Every demo runs as plain Python, in serial and under mpiexec -n 2 (each asserts its result)."""

import subprocess
import sys

import pytest
from conftest import BIN, ROOT

DEMOS = sorted((ROOT / "demos").glob("demo_*.py"))
# what a reader of each demo looks at afterwards
OUTPUTS = {
    "demo_plane_wave": "out/demo_plane_wave/convergence.png",
    "demo_bar_impact": "out/demo_bar_impact/interface.png",
    "demo_strength_curves": "out/demo_strength_curves/fig5.png",
    "demo_custom_effective_stress": None,
    "demo_custom_terms": "out/demo_custom_terms/budget.png",
    "demo_compression_rectangle": "out/demo_compression_rectangle/fig7.png",
    "demo_wellbore_blast": "out/demo_wellbore_blast/l2_vs_mc.png",
}
# these demos draw the mesh of a serial run (their sweeps run on one rank each; a parallel run
# gives the same crack network, tests/test_cracks.py); the tests run their --quick size
SERIAL_ONLY = {"demo_compression_rectangle", "demo_wellbore_blast"}


def test_every_demo_is_listed():
    assert {d.stem for d in DEMOS} == set(OUTPUTS)


CASES = [(d, n) for d in DEMOS for n in (1, 2) if n == 1 or d.stem not in SERIAL_ONLY]


@pytest.mark.parametrize("demo, nproc", CASES, ids=[f"{d.stem}-{n}" for d, n in CASES])
def test_demo_runs(demo, nproc, tmp_path):
    cmd = [sys.executable, str(demo)]
    if demo.stem in SERIAL_ONLY:
        cmd.append("--quick")
    if nproc > 1:
        cmd = [str(BIN / "mpiexec"), "-n", str(nproc), *cmd]
    r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.strip(), "a demo prints what it found"
    if OUTPUTS[demo.stem]:
        assert (tmp_path / OUTPUTS[demo.stem]).exists()
