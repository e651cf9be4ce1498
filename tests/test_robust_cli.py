"""The command line cannot be misdirected, and ends every fault in one line (issue 15)."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import BIN, ROOT, rockfrac

from fenics_rockfrac.scene import builtin_dir, builtin_names

QUICK = ["--set", "geometry.h=0.25", "--set", "scene.t_end=2e-5", "--no-progress"]


def _one_line(r, code, start="rockfrac: error: "):
    assert r.returncode == code, (r.returncode, r.stderr)
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.startswith(start), r.stderr
    return r.stderr


# --- 3: resume into another scene, --set with --resume -----------------------------------
def _checkpointed(out, *extra):
    r = rockfrac("run", "plane-wave", "--out", str(out), *QUICK,
                 "--set", "output.checkpoint_every=2", "--set", "output.fields=false",
                 "--set", "output.png=false", *extra)
    assert r.returncode == 0, r.stderr
    assert (out / "checkpoint.npz").is_file()


def test_resume_refuses_a_checkpoint_of_another_scene_and_set(tmp_path):
    p = tmp_path / "p"
    _checkpointed(p)
    s = tmp_path / "s"  # an S-wave folder holding the P-wave checkpoint
    _checkpointed(s, "--set", "initial.wave=S")
    (s / "checkpoint.npz").write_bytes((p / "checkpoint.npz").read_bytes())
    msg = _one_line(rockfrac("run", "--resume", str(s), "--no-progress"), 2)
    assert "the checkpoint was written by another scene" in msg
    msg = _one_line(rockfrac("run", "--resume", str(p), "--set", "material.rho=2601"), 2)
    assert "--set cannot change it" in msg


# --- 13: a truncated or corrupt checkpoint, --set through a value, no compiler ------------
@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty"])
def test_corrupt_checkpoint_is_one_line(tmp_path, damage):
    out = tmp_path / "o"
    _checkpointed(out)
    ck = out / "checkpoint.npz"
    data = ck.read_bytes()
    ck.write_bytes({"truncate": data[: len(data) // 2], "garbage": os.urandom(len(data)),
                    "empty": b""}[damage])
    msg = _one_line(rockfrac("run", "--resume", str(out), "--no-progress"), 2)
    assert "checkpoint.npz is truncated or corrupt" in msg


@pytest.mark.parametrize("item, message", [
    ("numerics.degree.x=3", "numerics.degree = 2 is a value, not a table"),
    ("numerics.degree.x.y=3", "numerics.degree = 2 is a value, not a table"),
    ("scene.t_end.0=1", "scene.t_end"),
    ("boundary.x.kind=free", "--set boundary.x.kind: no entry x"),
    ("probes.7.name=a", "--set probes.7.name: no entry 7"),
])
def test_set_through_a_value_is_one_line(item, message, tmp_path):
    r = rockfrac("run", "plane-wave", "--out", str(tmp_path / "o"), "--set", item)
    assert message in _one_line(r, 2)


def test_no_c_compiler_falls_back_with_one_warning(tmp_path):
    env = dict(os.environ, CC=str(tmp_path / "no-such-cc"), ROCKFRAC_CACHE=str(tmp_path / "c"),
               OMP_NUM_THREADS="1")
    r = subprocess.run([str(BIN / "rockfrac"), "run", "plane-wave", "--out", str(tmp_path / "o"),
                        *QUICK, "--set", "output.fields=false", "--set", "output.png=false"],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stderr
    warn = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(warn) == 1 and warn[0].startswith("rockfrac: warning: cannot compile the C "
                                                 "kernels"), r.stderr
    assert "numerics.kernel = 'numpy'" in warn[0]
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status"] == "completed"


# --- 7: a mesh that would not fit is refused before meshing ------------------------------
def test_too_fine_mesh_is_refused_before_meshing(tmp_path):
    msg = _one_line(rockfrac("run", "plane-wave", "--out", str(tmp_path / "o"),
                             "--set", "geometry.h=1e-6"), 2)
    assert "geometry.h = 1e-06: the mesh would have about 2.3e+12 cells" in msg
    assert "of memory" in msg and "--max-cells" in msg
    assert not (tmp_path / "o").exists()  # refused before anything was written
    msg = _one_line(rockfrac("run", "plane-wave", "--out", str(tmp_path / "o"),
                             "--max-cells", "100"), 2)
    assert "the limit is 100 cells (--max-cells)" in msg


def test_cell_estimates_match_the_meshes():
    from mpi4py import MPI

    from fenics_rockfrac.domain import build_mesh
    from fenics_rockfrac.run.budget import estimate_cells
    from fenics_rockfrac.scene import load_scene

    for name, sets in (("plane-wave", ["geometry.h=0.05"]),
                       ("plane-wave", ["geometry.h=0.05", "geometry.mesh=structured"]),
                       ("wellbore-blast", [])):
        sc = load_scene(name, sets)
        n = build_mesh(sc, MPI.COMM_WORLD).topology.index_map(2).size_global
        assert estimate_cells(sc) == pytest.approx(n, rel=0.15), name


# --- 8 and 11: the folder's lock; SIGTERM keeps the outputs --------------------------------
def test_second_run_on_a_folder_is_refused_and_sigterm_keeps_the_outputs(tmp_path):
    out = tmp_path / "o"
    cmd = [str(BIN / "rockfrac"), "run", "bar-impact", "--out", str(out), "--no-progress",
           "--set", "scene.t_end=1e-2", "--set", "output.checkpoint_every=5",
           "--set", "output.png=false"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        t0 = time.time()
        while not (out / "checkpoint.npz").exists() and proc.poll() is None \
                and time.time() - t0 < 300:
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        r = rockfrac("run", "bar-impact", "--out", str(out), "--overwrite", "--no-progress")
        msg = _one_line(r, 2)
        assert f"is in use by another run (pid {proc.pid} on" in msg
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143
    assert err.strip().splitlines() == [f"rockfrac: interrupted (SIGTERM); the outputs of what "
                                        f"was computed are in {out}/"]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and 0 < s["t"] < 1e-2
    for name in ("probes.csv", "energy.csv", "interfaces.csv", "fields.pvd"):
        assert (out / name).is_file(), name
    assert np.loadtxt(out / "energy.csv", delimiter=",", skiprows=1).shape[0] == s["steps"] + 1
    assert not (out / ".rockfrac.lock").exists()


def test_a_dead_runs_lock_is_taken_over(tmp_path):
    from fenics_rockfrac.run.outdir import LOCK, OutLock, OutputInUse

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / LOCK).write_text(json.dumps({"pid": dead.pid, "host": os.uname().nodename}))
    lock = OutLock(tmp_path)
    lock.acquire()
    assert json.loads((tmp_path / LOCK).read_text())["pid"] == os.getpid()
    with pytest.raises(OutputInUse, match="is in use by another run"):
        OutLock(tmp_path).acquire()  # this process is alive
    lock.release()
    assert not (tmp_path / LOCK).exists()


# --- 10: --out inside the package; the earlier run's files ---------------------------------
def test_out_inside_the_package_is_refused(tmp_path):
    before = sorted(p.name for p in builtin_dir().iterdir())
    for target in (builtin_dir(), builtin_dir() / "new"):
        msg = _one_line(rockfrac("run", "plane-wave", "--out", str(target), *QUICK), 2)
        assert "inside the installed package" in msg
    assert sorted(p.name for p in builtin_dir().iterdir()) == before
    assert "new" not in builtin_names()


def test_overwrite_removes_the_earlier_runs_outputs_only(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "summary.json").write_text(json.dumps({"scene": "compression-rectangle"}))
    stale = ["cracks.csv", "nucleations.csv", "cracks_D.png", "crack_angles.png",
             "interfaces.csv", "checkpoint.npz"]
    for name in stale:
        (out / name).write_text("old")
    (out / "fields.bp").mkdir()
    (out / "fields.bp" / "data.0").write_text("old")
    (out / "fields").mkdir()
    (out / "fields" / "fields_000042.vtu").write_text("old")
    (out / "notes.txt").write_text("mine")
    r = rockfrac("run", "plane-wave", "--out", str(out), "--overwrite", *QUICK)
    assert r.returncode == 0, r.stderr
    for name in [*stale, "fields.bp", "fields/fields_000042.vtu"]:
        assert not (out / name).exists(), name
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "summary.json").read_text())["scene"] == "plane-wave"
    assert (out / "fields.pvd").is_file()


# --- 16: a closed pipe -----------------------------------------------------------------------
def test_closed_stdout_pipe_exits_quietly():
    proc = subprocess.Popen([str(BIN / "rockfrac"), "scenes"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=ROOT)
    proc.stdout.close()  # like `| head -0`: the reader is gone before anything is written
    err = proc.stderr.read()
    proc.wait(timeout=120)
    assert proc.returncode == 141 and err == b""


# --- 18: rockfrac plot ------------------------------------------------------------------------
def test_plot_writes_seismograms_and_the_energy_budget(tmp_path):
    out = tmp_path / "o"
    assert rockfrac("run", "plane-wave", "--out", str(out), *QUICK,
                    "--set", "output.fields=false").returncode == 0
    r = rockfrac("plot", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [f"wrote {out / 'probes.png'}", f"wrote {out / 'energy.png'}"]
    for name in ("probes.png", "energy.png"):
        assert (out / name).stat().st_size > 10_000
    _one_line(rockfrac("plot", str(tmp_path)), 2)  # no tables there
    (out / "energy.csv").write_text("t,x\n1,2\n")
    assert "no column kinetic" in _one_line(rockfrac("plot", str(out)), 2)
