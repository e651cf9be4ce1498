"""The smaller things a user notices (issue 20.15-20.19): progress, help, scene arguments,
files written outside --out, checkpoints that do not fit, messages that promise a checkpoint.
"""

import json
import os
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import rockfrac

from fenics_rockfrac.cli import main
from fenics_rockfrac.errors import SceneError
from fenics_rockfrac.scene import builtin_text, load_scene, validate

TINY = ["--set", "scene.t_end=1e-6", "--set", "output.fields=false", "--set",
        "output.png=false", "--no-progress"]


def _err_line(capsys):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("rockfrac: error: "), err
    return err


# --- 15: progress in physical time ------------------------------------------------------------
def test_progress_shows_physical_time_and_a_step_rate_through_crack_checks(monkeypatch):
    """The bar's total is t_end, never re-set when a crack check shortens the step (it jumped
    385 -> 1104 -> 1623 steps); the steps are its postfix, as a count and a rate."""
    import tqdm

    from fenics_rockfrac.run import run_scene

    bars = []

    class Bar:
        def __init__(self, total=None, initial=0, **kw):
            self.__dict__.update(n=initial, totals=[total], seen=[], postfix="")
            bars.append(self)

        def __setattr__(self, key, value):
            if key == "total":
                self.totals.append(value)
            self.__dict__[key] = value

        def update(self, d):
            self.n += d
            self.seen.append(self.n)

        def set_postfix_str(self, s, refresh=True):
            self.postfix = s

        def close(self):
            pass

    monkeypatch.setattr(tqdm, "tqdm", Bar)
    t_end = 2e-6
    sc = validate({  # weak rock in its loaded state: cracks at the first check, finer steps
        "scene": {"t_end": t_end},
        "geometry": {"width": 0.08, "height": 0.16, "h": 0.02},
        "material": {"E": 65e9, "nu": 0.27, "rho": 2600.0},
        "initial": {"kind": "uniform", "sigma": [0.0, -2.5e6, 0.0]},
        "boundary": [{"side": s, "kind": "pressure", "pressure": 2.5e6} for s in ("top",
                                                                                  "bottom")],
        "nucleation": {"enabled": True, "m": 4, "s0": 1e5, "s_min": 1e3, "A0": 1.0,
                       "model": "mc", "k": 0.3, "max_per_check": 1},
        "adapt": {"h_tip": 0.01, "tip_radius": 0.02},
        "numerics": {"degree": 1}, "output": {"fields": False, "png": False}})
    res = run_scene(sc, None, progress=True)
    assert res["nucleations"] >= 1
    (bar,) = bars
    assert bar.totals == [t_end]
    assert np.all(np.diff(bar.seen) > 0) and bar.seen[-1] == pytest.approx(t_end, rel=1e-12)
    m = re.fullmatch(r"step (\d+), (\S+) steps/s", bar.postfix)
    assert m and int(m.group(1)) == res["steps"] and float(m.group(2)) > 0


# --- 16: run --help names where the keys are ----------------------------------------------
def test_run_help_points_to_show_and_schema(capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert e.value.code == 0
    assert "rockfrac show NAME" in out and "rockfrac schema" in out and "--set" in out


# --- 17: scene arguments ------------------------------------------------------------------
def test_non_utf8_scene_names_the_file(tmp_path, capsys):
    f = tmp_path / "latin1.toml"
    f.write_bytes('[scene]\nname = "caf\u00e9"\nt_end = 1.0\n'.encode("latin-1"))
    assert main(["run", str(f)]) == 2
    err = _err_line(capsys)
    assert f"scene file {str(f)!r} is not UTF-8 text" in err


def test_a_folder_named_like_a_built_in_says_the_built_in_was_meant(tmp_path, monkeypatch):
    from fenics_rockfrac.scene.toml import SceneWarning

    monkeypatch.chdir(tmp_path)
    (tmp_path / "plane-wave").mkdir()
    with pytest.warns(SceneWarning, match="a folder of that name is here.*running the "
                      "built-in scene 'plane-wave'"):
        sc = load_scene("plane-wave")
    assert sc == validate(tomllib.loads(builtin_text("plane-wave")))
    (tmp_path / "runs").mkdir()
    with pytest.raises(SceneError, match=r"scene 'runs' is a folder, not a scene file"):
        load_scene("runs")


@pytest.mark.parametrize("cmd", [["run", "plane-wave", *TINY], ["ensemble", "plane-wave",
                                                                "--seeds", "1"]])
def test_empty_out_is_refused(cmd, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([*cmd, "--out", ""]) == 2
    assert "--out '': an empty folder name" in _err_line(capsys)
    assert not (tmp_path / "out").exists()


# --- 18: a run writes only inside --out ---------------------------------------------------
def test_a_gmsh_run_leaves_the_users_fltk_files_untouched(tmp_path, monkeypatch):
    """gmsh's FLTK rewrote $HOME/.fltk/fltk.org/fltk.prefs (and /etc/fltk as root) on every
    run; the run's HOME holds a prefs file of its own, which must come out as it went in."""
    home = tmp_path / "home"
    prefs = home / ".fltk" / "fltk.org" / "fltk.prefs"
    prefs.parent.mkdir(parents=True)
    prefs.write_text("; mine\n[./options]\nShowTooltips:0\n")
    os.utime(prefs, ns=(1_000_000_000, 1_000_000_000))
    before = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in home.rglob("*")
              if p.is_file()}
    # the compiled-form caches stay where they are (else HOME would hold a new one)
    monkeypatch.setenv("XDG_CACHE_HOME", os.environ.get("XDG_CACHE_HOME",
                                                        str(Path.home() / ".cache")))
    monkeypatch.setenv("HOME", str(home))
    r = rockfrac("run", "plane-wave", "--out", str(tmp_path / "o"), *TINY)  # gmsh mesh
    assert r.returncode == 0, r.stderr
    after = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in home.rglob("*")
             if p.is_file()}
    assert after == before


def test_the_system_fltk_file_is_put_back_as_it_was(tmp_path, monkeypatch):
    """As root FLTK rewrites /etc/fltk/fltk.org/fltk.prefs (a path compiled into it): put
    back byte for byte with its times, or removed with the folders made for it."""
    import fenics_rockfrac.meshes.fltk_prefs as fp

    kept = tmp_path / "etc" / "fltk.org" / "fltk.prefs"
    kept.parent.mkdir(parents=True)
    kept.write_bytes(b"; system\n")
    os.utime(kept, ns=(2_000_000_000, 3_000_000_000))
    (tmp_path / "none").mkdir()
    made = tmp_path / "none" / "fltk" / "fltk.org" / "fltk.prefs"
    monkeypatch.setattr(fp, "SYSTEM_PREFS", (kept, made))
    with fp.fltk_prefs_untouched():  # what FLTK does inside gmsh.initialize
        kept.write_bytes(b"; rewritten\n")
        made.parent.mkdir(parents=True)
        made.write_bytes(b"; created\n")
        assert os.environ["HOME"] != str(tmp_path)
    st = kept.stat()  # before reading it (a read moves the access time)
    assert (st.st_atime_ns, st.st_mtime_ns) == (2_000_000_000, 3_000_000_000)
    assert kept.read_bytes() == b"; system\n"
    assert not (tmp_path / "none" / "fltk").exists() and (tmp_path / "none").is_dir()


def test_strength_writes_nothing_unless_asked(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["strength", "--k", "0.3"]) == 0
    assert "36.65" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []
    assert main(["strength", "--out", "fig"]) == 0
    assert sorted(p.name for p in (tmp_path / "fig").iterdir()) == ["fig5.csv", "fig5.png"]


# --- 19: checkpoints that do not fit, and the promise of one --------------------------------
@pytest.fixture(scope="module")
def checkpointed(tmp_path_factory):
    out = tmp_path_factory.mktemp("ck") / "o"
    r = rockfrac("run", "plane-wave", "--out", str(out), "--set", "geometry.h=0.25", "--set",
                 "scene.t_end=2e-5", "--set", "output.checkpoint_every=2", "--set",
                 "output.fields=false", "--set", "output.png=false", "--no-progress")
    assert r.returncode == 0, r.stderr
    return out


@pytest.mark.parametrize("key, cut, named", [
    ("state", np.s_[:, :-1], "'state'"),  # -1 value per cell
    ("state", np.s_[:-1], "'state' of shape"),  # a cell short of 'cells'
    ("history", np.s_[:, :-2], "'history' of shape"),
    ("displacement", np.s_[:-1], "'displacement' of shape"),
    ("probes", np.s_[:, :-1], "'probes' of shape"),
])
def test_a_checkpoint_with_arrays_of_another_shape_is_one_line(checkpointed, tmp_path, key,
                                                              cut, named):
    out = tmp_path / "o"
    out.mkdir()
    for f in checkpointed.iterdir():
        (out / f.name).write_bytes(f.read_bytes())
    with np.load(out / "checkpoint.npz") as z:
        data = {k: z[k] for k in z.files}
    data[key] = data[key][cut]
    np.savez(out / "checkpoint.npz", **data)  # a valid archive, one array cut
    r = rockfrac("run", "--resume", str(out), "--no-progress")
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("rockfrac: error: "), r.stderr
    assert named in r.stderr and "rerun without --resume" in r.stderr


def test_a_blow_up_names_the_checkpoint_only_where_there_is_one(tmp_path, monkeypatch):
    from fenics_rockfrac.methods.dg_rk import DGRK
    from fenics_rockfrac.run import run_scene

    monkeypatch.setattr(DGRK, "target_dt", lambda self: 3.0 * self.dt_limit)  # unstable
    sets = ["scene.t_end=4e-4", "output.fields=false", "output.png=false"]
    with pytest.raises(FloatingPointError) as none:
        run_scene(load_scene("plane-wave", sets), tmp_path / "a", progress=False)
    assert "checkpoint" not in str(none.value)
    with pytest.raises(FloatingPointError) as kept:
        run_scene(load_scene("plane-wave", [*sets, "output.checkpoint_every=1"]),
                  tmp_path / "b", progress=False)
    m = re.search(r"at step (\d+),.*; the last checkpoint \(step (\d+), t = \S+ s\) is kept in "
                  r"(\S+)$", str(kept.value))
    assert m and int(m.group(2)) == int(m.group(1)) - 1, str(kept.value)
    from fenics_rockfrac.run.checkpoint import load_checkpoint

    assert m.group(3) == str(tmp_path / "b" / "checkpoint.npz")
    assert load_checkpoint(tmp_path / "b")["meta"]["step"] == int(m.group(2))
    assert json.loads((tmp_path / "b" / "summary.json").read_text())["status"].startswith(
        "failed")
