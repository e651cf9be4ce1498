"""Every demo runs as plain Python, in serial and under mpiexec -n 2 (it asserts its result)."""

import subprocess
import sys

import pytest
from conftest import BIN, ROOT

DEMOS = sorted((ROOT / "demos").glob("demo_*.py"))


@pytest.mark.parametrize("nproc", [1, 2])
@pytest.mark.parametrize("demo", DEMOS, ids=[d.stem for d in DEMOS])
def test_demo_runs(demo, nproc, tmp_path):
    cmd = [sys.executable, str(demo)]
    if nproc > 1:
        cmd = [str(BIN / "mpiexec"), "-n", str(nproc), *cmd]
    r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "observed rates" in r.stdout
    assert (tmp_path / "out" / "demo_plane_wave" / "convergence.png").exists()
