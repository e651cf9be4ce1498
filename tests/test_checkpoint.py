"""Checkpoints: a run killed at a random step and resumed gives the uninterrupted results."""

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from conftest import BIN, ROOT, rockfrac

ARGS = ["--set", "scene.t_end=4e-5", "--set", "output.fields=false",
        "--set", "output.png=false", "--no-progress"]


def _summary(d):
    s = json.loads((d / "summary.json").read_text())
    s.pop("wall_s")
    s.pop("crack_timings", None)  # wall times of this process's checks, like wall_s
    return s


CRACKS = ["--set", "nucleation.A0=0.001", "--set", "geometry.h=0.01"]


def _killed_run(out, every, nproc=1, scene="bar-impact", extra=()):
    """Start a run, SIGKILL it once a checkpoint exists, return the checkpoint's step."""
    cmd = [str(BIN / "rockfrac"), "run", scene, "--out", str(out),
           "--set", f"output.checkpoint_every={every}", *ARGS, *extra]
    if nproc > 1:
        cmd = [str(BIN / "mpiexec"), "-n", str(nproc), *cmd]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    ck = out / "checkpoint.npz"
    t0 = time.time()
    while not ck.exists() and proc.poll() is None and time.time() - t0 < 300:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ck.exists(), "the run ended before its first checkpoint"
    assert not (out / "summary.json").exists() or json.loads(
        (out / "summary.json").read_text())["status"] != "completed"
    with np.load(ck) as z:
        return json.loads(str(z["meta"]))["step"]


def test_killed_and_resumed_run_equals_uninterrupted_run(tmp_path):
    ref = tmp_path / "ref"
    r = rockfrac("run", "bar-impact", "--out", str(ref), *ARGS)
    assert r.returncode == 0, r.stderr
    every = int(np.random.default_rng().integers(40, 300))
    out = tmp_path / "killed"
    step = _killed_run(out, every)
    assert step % every == 0
    r = rockfrac("run", "--resume", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert _summary(out) == _summary(ref)  # bitwise in serial, interface statistics included
    for name in ("probes.csv", "energy.csv", "interfaces.csv"):
        assert (out / name).read_text() == (ref / name).read_text(), name


def test_killed_and_resumed_run_with_cracks_equals_uninterrupted_run(tmp_path):
    """The checkpoint of a nucleation run holds the moved vertices, the crack network, the
    tip clocks and the re-divided steps: the resumed run writes the same files, bitwise."""
    ref = tmp_path / "ref"
    r = rockfrac("run", "compression-rectangle", "--out", str(ref), *ARGS, *CRACKS)
    assert r.returncode == 0, r.stderr
    ref_sum = _summary(ref)
    assert ref_sum["nucleations"] >= 5
    every = int(np.random.default_rng().integers(160, 240))  # after the first nucleations
    out = tmp_path / "killed"
    step = _killed_run(out, every, scene="compression-rectangle", extra=CRACKS)
    assert step % every == 0
    with np.load(out / "checkpoint.npz") as z:
        assert json.loads(str(z["meta"]))["nucleation"]["events"], "no crack at the kill yet"
    r = rockfrac("run", "--resume", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert _summary(out) == ref_sum
    for name in ("probes.csv", "energy.csv", "interfaces.csv", "cracks.csv",
                 "nucleations.csv"):
        assert (out / name).read_text() == (ref / name).read_text(), name


@pytest.mark.mpi
def test_checkpoint_on_two_ranks_resumes_on_one(tmp_path):
    ref = tmp_path / "ref"
    assert rockfrac("run", "bar-impact", "--out", str(ref), *ARGS).returncode == 0
    out = tmp_path / "n2"
    _killed_run(out, 150, nproc=2)
    r = rockfrac("run", "--resume", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    a, b = _summary(ref), _summary(out)
    for key, v in a["energies"].items():
        if key != "balance_residual":
            assert b["energies"][key] == pytest.approx(v, rel=1e-10, abs=1e-14)
    for key, v in a["interfaces"][0].items():
        if isinstance(v, float):
            assert b["interfaces"][0][key] == pytest.approx(v, rel=1e-9, abs=1e-15)


@pytest.mark.mpi
def test_crack_checkpoint_on_two_ranks_resumes_on_one(tmp_path):
    import csv

    ref = tmp_path / "ref"
    assert rockfrac("run", "compression-rectangle", "--out", str(ref), *ARGS,
                    *CRACKS).returncode == 0
    out = tmp_path / "n2"
    _killed_run(out, 200, nproc=2, scene="compression-rectangle", extra=CRACKS)
    r = rockfrac("run", "--resume", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    a, b = _summary(ref), _summary(out)
    for key in ("nucleations", "crack_growths", "crack_segments", "steps"):
        assert a[key] == b[key], key
    for key in ("crack_length", "fully_damaged_fraction", "sliding_fraction"):
        assert b[key] == pytest.approx(a[key], rel=1e-10, abs=1e-12), key
    assert b["energies"]["total"] == pytest.approx(a["energies"]["total"], rel=1e-10)
    rows = [list(csv.reader((d / "cracks.csv").open()))[1:] for d in (ref, out)]
    assert len(rows[0]) == len(rows[1])
    for r1, r2 in zip(*rows, strict=True):
        assert np.allclose(np.array(r1, float), np.array(r2, float), rtol=1e-9, atol=1e-12)


def test_refuses_a_folder_of_another_scene(tmp_path):
    out = tmp_path / "o"
    assert rockfrac("run", "bar-impact", "--out", str(out), *ARGS).returncode == 0
    before = (out / "summary.json").read_text()
    r = rockfrac("run", "plane-wave", "--out", str(out), "--set", "scene.t_end=1e-6",
                 "--no-progress")
    assert r.returncode == 2
    assert "holds results of scene 'bar-impact'" in r.stderr
    assert (out / "summary.json").read_text() == before
    r = rockfrac("run", "plane-wave", "--out", str(out), "--set", "scene.t_end=1e-6",
                 "--overwrite", "--no-progress")
    assert r.returncode == 0
    r = rockfrac("run", "--resume", str(tmp_path / "nothing"))
    assert r.returncode == 2 and "no scene.toml there" in r.stderr


def test_blow_up_stops_at_once_naming_step_time_cell_and_keeps_checkpoint(tmp_path,
                                                                          monkeypatch):
    import fenics_rockfrac.run as run_mod
    from fenics_rockfrac.methods.dg_rk import DGRK
    from fenics_rockfrac.run.checkpoint import load_checkpoint
    from fenics_rockfrac.scene import load_scene

    # bypass the refusal: 3x the stability limit
    monkeypatch.setattr(DGRK, "target_dt", lambda self: 3.0 * self.dt_limit)
    sc = load_scene("plane-wave", ["scene.t_end=4e-4", "output.checkpoint_every=1",
                                   "output.fields=false", "output.png=false"])
    out = tmp_path / "o"
    with pytest.raises(FloatingPointError, match=r"at step \d+, t = .* s, largest in cell \d+"):
        run_mod.run_scene(sc, out, progress=False)
    s = json.loads((out / "summary.json").read_text())
    assert s["status"].startswith("failed: energy")
    ck = load_checkpoint(out)
    assert 0 < ck["meta"]["step"] < s["steps"]  # the last good step, readable
    assert np.all(np.isfinite(ck["state"]))


def test_full_disk_stops_the_run_with_a_message_and_keeps_the_last_checkpoint(
        tmp_path, monkeypatch, capsys):
    """The disk fills up (ENOSPC) at the third checkpoint: the run stops with exit 4 and a
    message naming the error; the second checkpoint is intact, no partial file is left."""
    import errno

    import fenics_rockfrac.run.checkpoint as ck_mod
    from fenics_rockfrac.cli import main
    from fenics_rockfrac.run.checkpoint import load_checkpoint

    real = ck_mod.np.savez
    calls = []

    def savez(f, **arrays):
        calls.append(1)
        if len(calls) == 3:
            f.write(b"partial")
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(f, **arrays)

    monkeypatch.setattr(ck_mod.np, "savez", savez)
    out = tmp_path / "o"
    code = main(["run", "bar-impact", "--out", str(out), "--set",
                 "output.checkpoint_every=20", *ARGS])
    assert code == 4
    assert "cannot write outputs" in capsys.readouterr().err
    ck = load_checkpoint(out)
    assert ck["meta"]["step"] == 40
    assert not list(out.glob(".checkpoint.*"))
    assert json.loads((out / "summary.json").read_text())["status"].startswith("failed:")


def test_checkpoints_of_a_method_without_them_are_refused_before_the_run():
    from fenics_rockfrac.scene import SceneError, load_scene

    with pytest.raises(SceneError, match=r"'cg-newmark' does not support checkpoints "
                                         r"\(output.checkpoint_every"):
        load_scene("plane-wave", ["numerics.method=cg-newmark", "output.checkpoint_every=10"])


def test_killed_and_resumed_rupture_equals_uninterrupted_run(tmp_path):
    """Slip, k, the rupture records and the station series are kept: rupture.csv and
    fault_stations.csv of the resumed run are those of the uninterrupted one, bitwise."""
    extra = ["--set", "geometry.h=1000", "--set", "scene.t_end=2"]
    ref = tmp_path / "ref"
    r = rockfrac("run", "tpv3-2d", "--out", str(ref), *ARGS[2:], *extra)
    assert r.returncode == 0, r.stderr
    every = int(np.random.default_rng().integers(10, 40))
    out = tmp_path / "killed"
    step = _killed_run(out, every, scene="tpv3-2d", extra=extra)
    assert step % every == 0
    r = rockfrac("run", "--resume", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert _summary(out) == _summary(ref)
    for name in ("rupture.csv", "fault_stations.csv", "energy.csv"):
        assert (out / name).read_text() == (ref / name).read_text(), name
