"""SIGTERM and Ctrl-C never lose a run: on gmsh meshes, under mpiexec, while writing (issue 20).

Signals are sent to real processes with os.kill. Where the signal must land in a given phase
(while gmsh meshes, while the final outputs are written), the process sends it to itself from
inside that phase: a small driver wraps the phase's function and then runs the command line.
"""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import BIN, ROOT

OUTPUTS = ("summary.json", "probes.csv", "energy.csv", "final.png")


def _env():
    return dict(os.environ, OMP_NUM_THREADS="1")


def _start(cmd, **kw):
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=_env(), **kw)


def _wait_for(path, proc, limit=300.0):
    """Wait until ``path`` exists while ``proc`` runs (a run that ends first fails the test)."""
    t0 = time.time()
    while not path.exists() and proc.poll() is None and time.time() - t0 < limit:
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    assert path.exists(), f"{path} did not appear"


def _end(proc, timeout=300):
    """The process's (stdout, stderr); one that hangs is killed (with its group) and fails."""
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("the run did not end after the signal (hung)")


def _interrupted(out, code, proc, err, sig="SIGTERM"):
    assert proc.returncode == code, (proc.returncode, err)
    assert "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == (f"rockfrac: interrupted ({sig}); the outputs of "
                                            f"what was computed are in {out}/"), err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and 0 < s["t"] < s["t_end"], s
    for name in OUTPUTS:
        assert (out / name).is_file(), name
    assert not (out / ".rockfrac.lock").exists()
    return s


LONG = ["--no-progress", "--set", "scene.t_end=1e-2", "--set", "output.checkpoint_every=2",
        "--set", "output.fields=false"]


# --- 4: gmsh resets the SIGTERM handler; --overwrite must not clear before the run starts ---
def test_sigterm_during_a_run_on_a_gmsh_mesh_keeps_the_outputs(tmp_path):
    out = tmp_path / "o"  # plane-wave: the default unstructured (gmsh) mesh
    proc = _start([str(BIN / "rockfrac"), "run", "plane-wave", "--out", str(out), *LONG],
                  start_new_session=True)
    _wait_for(out / "checkpoint.npz", proc)
    os.kill(proc.pid, signal.SIGTERM)
    _, err = _end(proc)
    _interrupted(out, 143, proc, err)


# the process sends itself SIGTERM from inside gmsh's meshing (after gmsh.initialize)
MESHING = """
import os, signal, sys
import gmsh
real = gmsh.model.mesh.generate
def generate(dim=3):
    os.kill(os.getpid(), signal.SIGTERM)
    return real(dim)
gmsh.model.mesh.generate = generate
from fenics_rockfrac.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_sigterm_while_meshing_leaves_the_earlier_run_as_it_was(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    old = {"summary.json": json.dumps({"scene": "bar-impact", "status": "completed"}),
           "probes.csv": "t,old\n", "scene.toml": "# the old run's\n"}
    for name, text in old.items():
        (out / name).write_text(text)
    r = subprocess.run([sys.executable, "-c", MESHING, "run", "plane-wave", "--out", str(out),
                        "--overwrite", "--no-progress"], cwd=ROOT, capture_output=True,
                       text=True, env=_env(), timeout=300)
    assert r.returncode == 143, (r.returncode, r.stderr)
    assert r.stderr.splitlines() == [f"rockfrac: interrupted (SIGTERM) during the set-up, before "
                                     f"the first step; nothing was written to {out}/"], r.stderr
    for name, text in old.items():  # --overwrite clears only once the new run can write
        assert (out / name).read_text() == text, name
    assert sorted(p.name for p in out.iterdir()) == sorted(old)  # no lock, nothing new


# --- 5: SIGTERM (or Ctrl-C) to mpiexec only: every rank stops at the same step -------------
@pytest.mark.mpi
@pytest.mark.parametrize("mesh, sig", [
    pytest.param("unstructured", signal.SIGTERM, id="unstructured-SIGTERM"),
    pytest.param("structured", signal.SIGTERM, id="structured-SIGTERM"),
    pytest.param("structured", signal.SIGINT, id="structured-SIGINT")])
def test_signal_to_mpiexec_ends_every_rank_with_outputs(tmp_path, mesh, sig):
    out = tmp_path / "o"
    proc = _start([str(BIN / "mpiexec"), "-n", "2", str(BIN / "rockfrac"), "run", "plane-wave",
                   "--out", str(out), "--set", f"geometry.mesh={mesh}", *LONG],
                  start_new_session=True)  # its own group: the signal reaches mpiexec only
    _wait_for(out / "checkpoint.npz", proc)
    os.kill(proc.pid, sig)
    _, err = _end(proc, timeout=120)
    name, code = ("SIGTERM", 143) if sig == signal.SIGTERM else ("Ctrl-C", 130)
    s = _interrupted(out, code, proc, err, name)
    assert s["ranks"] == 2
    assert err.count("rockfrac: interrupted") == 1  # rank 0 speaks for all


# --- 6: a signal while the final outputs are written is held back until they are ----------
WRITING = """
import os, signal, sys
import fenics_rockfrac.run.recorder as recorder
real = recorder.plot_state
def plot_state(*args, **kw):
    os.kill(os.getpid(), signal.{sig})
    return real(*args, **kw)
recorder.plot_state = plot_state
from fenics_rockfrac.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_signal_while_the_outputs_are_written_loses_none(tmp_path, sig):
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, "-c", WRITING.format(sig=sig), "run", "bar-impact",
                        "--out", str(out), "--no-progress", "--set", "scene.t_end=2e-6"],
                       cwd=ROOT, capture_output=True, text=True, env=_env(), timeout=300)
    assert r.returncode == 0, r.stderr  # the run had ended: it stays a completed run
    assert "Traceback" not in r.stderr and "interrupted" not in r.stderr, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "completed"
    for name in OUTPUTS:
        assert (out / name).is_file(), name
    assert not (out / ".rockfrac.lock").exists()
