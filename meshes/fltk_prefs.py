"""Keep gmsh's FLTK from rewriting the user's and the system's FLTK preference files.

The gmsh wheel carries FLTK. ``gmsh.initialize`` sets its default options before any option
of ours can be set, and the default ``General.Tooltips = 1`` calls FLTK's
``Fl_Tooltip::enable``, which reads FLTK's option database and writes it back: it rewrites
``$HOME/.fltk/fltk.org/fltk.prefs`` and, where it may (as root), the system file
``/etc/fltk/fltk.org/fltk.prefs``, on every run. No gmsh option or environment variable stops
it (FLTK's ``Fl_Preferences::file_access`` would, but the wheel does not export it).

:func:`fltk_prefs_untouched` therefore points ``HOME`` at a fresh temporary folder for the
duration of ``gmsh.initialize`` (FLTK writes its user file there, and it is removed; gmsh reads
no ``~/.gmshrc`` either, so a user's gmsh configuration cannot change a run's mesh), and puts
the system file back as it was, bytes, mode and times (or removes it and the folders FLTK
made, where there was none). A run thus leaves both untouched.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["SYSTEM_PREFS", "fltk_prefs_untouched"]

SYSTEM_PREFS = (Path("/etc/fltk/fltk.org/fltk.prefs"),)  # hard-coded in FLTK (unix)


def _snapshot(path: Path) -> tuple[list[Path], tuple[bytes, int, int, int] | None]:
    """The missing folders above ``path`` (nearest first) and its (bytes, mode, atime, mtime)."""
    missing = []
    d = path.parent
    while not d.exists() and d != d.parent:
        missing.append(d)
        d = d.parent
    try:
        st = path.stat()
        return missing, (path.read_bytes(), st.st_mode, st.st_atime_ns, st.st_mtime_ns)
    except OSError:
        return missing, None


def _restore(path: Path, missing: list[Path], saved: tuple[bytes, int, int, int] | None) -> None:
    """Put ``path`` back as :func:`_snapshot` found it (quietly: a file we may not touch)."""
    try:
        if saved is None:
            if path.exists():
                path.unlink()
            for d in missing:  # nearest first: the folders FLTK made, if empty
                if d.is_dir() and not any(d.iterdir()):
                    d.rmdir()
            return
        data, mode, atime, mtime = saved
        if path.read_bytes() != data:
            path.write_bytes(data)
        os.chmod(path, mode & 0o7777)
        os.utime(path, ns=(atime, mtime))
    except OSError:
        pass


@contextmanager
def fltk_prefs_untouched() -> Iterator[None]:
    """Run the block (``gmsh.initialize``) with FLTK's preference files left as they are."""
    saved = [(p, *_snapshot(p)) for p in SYSTEM_PREFS]
    home = os.environ.get("HOME")
    with tempfile.TemporaryDirectory(prefix="rockfrac-gmsh-") as tmp:
        os.environ["HOME"] = tmp
        try:
            yield
        finally:
            if home is None:
                os.environ.pop("HOME", None)
            else:
                os.environ["HOME"] = home
            for path, missing, data in saved:
                _restore(path, missing, data)
