"""The output folder of a run: outside the package, locked while in use, cleared first.

Refused inside the package, locked while a run uses it, cleared of the outputs of an earlier
run before a new one writes:

- :func:`refuse_package_folder`: an ``--out`` inside the installed package (e.g. the built-in
  scene folder) would turn a run into a built-in scene, or its outputs into package files.
- :class:`OutLock`: ``.rockfrac.lock`` in the folder, created with O_EXCL and holding the pid,
  its start time, the host and the command; removed when the run ends. A second run on the
  folder is refused at once, naming the first; a lock left by a process that no longer runs
  (a killed run) is taken over.
- :func:`clear_outputs`: the files a run writes (by name, :data:`OUTPUTS`), removed before a
  new run starts writing, so that ``--overwrite`` or a rerun never leaves an earlier run's
  crack tables or fields beside the new summary. Nothing else in the folder is touched.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import sys
import time
from pathlib import Path
from typing import Any

from fenics_rockfrac.errors import InputError

__all__ = ["LOCK", "OUTPUTS", "OutLock", "OutputInUse", "clear_outputs",
           "refuse_package_folder"]

LOCK = ".rockfrac.lock"
# every file and folder a run writes into its --out (scene.toml is written anew by the run)
OUTPUTS = ("summary.json", "probes.csv", "energy.csv", "interfaces.csv", "final.png",
           "fields.pvd", "fields", "fields.bp", "checkpoint.npz", "cracks.csv",
           "nucleations.csv", "crack_series.csv", "cracks_D.png", "cracks_aSL.png",
           "cracks_eta.png", "strain_energy.png", "crack_angles.png", "probes.png", "energy.png")


class OutputInUse(InputError):
    """The output folder is locked by another run."""


def _package_dirs() -> list[Path]:
    """The folders of the installed package (an editable install maps forms/, meshes/)."""
    import importlib.util

    dirs = []
    for name in ("fenics_rockfrac", "fenics_rockfrac.forms", "fenics_rockfrac.meshes"):
        spec = importlib.util.find_spec(name)
        locs = spec.submodule_search_locations if spec is not None else None
        dirs += [Path(p).resolve() for p in (locs or [])]
    return dirs


def refuse_package_folder(out: Path) -> None:
    """Raise InputError for an output folder inside the installed package."""
    target = Path(out).resolve()
    for d in _package_dirs():
        if target == d or d in target.parents:
            raise InputError(f"--out {out}: inside the installed package ({d}); a run there "
                             "would add files to it (the built-in scenes among them); choose a "
                             "folder outside it")


def clear_outputs(out: Path) -> list[str]:
    """Remove the outputs of an earlier run from ``out`` (by name); returns what was removed."""
    gone = []
    for name in OUTPUTS:
        p = Path(out) / name
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        elif p.exists() or p.is_symlink():
            p.unlink()
        else:
            continue
        gone.append(name)
    return gone


def _start_time(pid: int) -> str | None:
    """The process's start time in clock ticks after boot (/proc), None where unknown."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
        return stat.rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _alive(pid: int) -> bool:
    """True while the process runs (a zombie, killed but not reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    try:
        with open(f"/proc/{pid}/stat") as f:
            state = f.read().rsplit(")", 1)[1].split()[0]
        return state not in ("Z", "X", "x")
    except (OSError, IndexError):
        return True


class OutLock:
    """An exclusive lock on an output folder (see the module).

    Args:
        out: The output folder (created if missing).
    """

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.path = self.out / LOCK
        self.held = False

    def _info(self) -> dict[str, Any]:
        pid = os.getpid()
        return {"pid": pid, "start": _start_time(pid), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%d %H:%M:%S"), "command": " ".join(sys.argv)}

    def _stale(self, other: dict[str, Any] | None) -> bool:
        if other is None:  # unreadable: a lock being written, unless it is old
            try:
                return time.time() - self.path.stat().st_mtime > 30.0
            except OSError:
                return True
        if other.get("host") != socket.gethostname():
            return False  # another machine's process: cannot be checked
        pid = int(other.get("pid", -1))
        if pid <= 0 or not _alive(pid):
            return True
        start = _start_time(pid)
        return bool(other.get("start")) and start is not None and start != other["start"]

    def _read(self) -> dict[str, Any] | None:
        try:
            data = json.loads(self.path.read_text())
            return data if isinstance(data, dict) else None
        except (OSError, ValueError):
            return None

    def acquire(self) -> None:
        """Take the lock, or raise OutputInUse naming the run that holds it."""
        self.out.mkdir(parents=True, exist_ok=True)
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                other = self._read()
                if self._stale(other):
                    self.path.unlink(missing_ok=True)  # a dead run's lock: take it over
                    continue
                who = (f"pid {other.get('pid')} on {other.get('host')}, started "
                       f"{other.get('started')}: {other.get('command')}") if other else \
                    "a run starting now"
                raise OutputInUse(f"--out {self.out} is in use by another run ({who}); wait "
                                  f"for it to end or choose another folder (a lock left by a "
                                  f"run that is gone: remove {self.path})") from None
            with os.fdopen(fd, "w") as f:
                json.dump(self._info(), f)
            self.held = True
            return
        raise OutputInUse(f"--out {self.out}: cannot take the lock {self.path}")

    def release(self) -> None:
        """Remove the lock if this process holds it."""
        if self.held:
            other = self._read()
            if other is None or other.get("pid") == os.getpid():
                self.path.unlink(missing_ok=True)
            self.held = False
