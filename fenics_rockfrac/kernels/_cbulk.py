"""Compile (once per source version, cached) and call the C bulk kernel through cffi.

The compiled kernels live in the kernel cache, :func:`cache_dir`: ``$ROCKFRAC_CACHE``, else
``$XDG_CACHE_HOME/fenics_rockfrac``, else ``~/.cache/fenics_rockfrac``. A library found there
is loaded, so nobody else may be able to put one there: the cache is created with mode 0700,
refused if another user owns it (or the library), closed to 0700 if it is the user's but
group- or world-writable, and a library of the user's that others could have changed is
rebuilt. Only the exact file built for the source hash is loaded
(``<name>_<hash><EXT_SUFFIX>``), never a file that merely matches a pattern. Deleting the
folder is safe: the kernels are rebuilt on first use. Without a working C compiler
(``$CC``) the build raises :class:`KernelBuildError`; the DG methods then fall back to
``numerics.kernel = "numpy"`` with a warning.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import stat
import sys
import sysconfig
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from fenics_rockfrac.errors import SetupError

__all__ = ["CBulk", "KernelBuildError", "KernelCacheError", "cache_dir", "compile_cached",
           "load_module"]


class KernelBuildError(SetupError):
    """The C kernels cannot be compiled (no working C compiler)."""


class KernelCacheError(SetupError):
    """The kernel cache is not safe to load code from (another owner, writable by others)."""

_SRC = Path(__file__).with_name("_bulk.c")
_HEADER = _SRC.with_name("_bulk.h")
# the declarations, written once in _bulk.h: the C source includes it, cffi's cdef reads it
_CDEF = _HEADER.read_text()
_modules: dict[int, Any] = {}
_failed: dict[str, KernelBuildError] = {}  # builds that failed in this process (not retried)


_FLAGS = ["-O3", "-march=native", "-fno-fast-math", "-std=c99"]


def _cpu_id() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            lines = [ln for ln in f if ln.startswith(("model name", "flags"))][:2]
        return "".join(lines) + " ".join(_FLAGS)
    except OSError:  # pragma: no cover
        import platform

        return platform.processor() + " ".join(_FLAGS)


def cache_dir() -> Path:
    """The kernel cache: $ROCKFRAC_CACHE, $XDG_CACHE_HOME/fenics_rockfrac or ~/.cache/..."""
    root = os.environ.get("ROCKFRAC_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "fenics_rockfrac")
    return Path(root)


def _check_owned(path: Path, what: str) -> bool:
    """Refuse a path another user owns; False if group or others may write it (ours)."""
    st = path.stat()
    if st.st_uid != os.getuid():
        raise KernelCacheError(f"{what} {path} is owned by uid {st.st_uid}, not by you (uid "
                               f"{os.getuid()}); code is loaded from there, so set "
                               "ROCKFRAC_CACHE to a folder of your own")
    return not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def _safe_cache() -> Path:
    """The kernel cache, created 0700, the user's own (made 0700 if others could write it)."""
    cache = cache_dir()
    if not cache.is_dir():
        cache.mkdir(mode=0o700, parents=True, exist_ok=True)
    real = cache.resolve()
    if not _check_owned(real, "kernel cache"):
        os.chmod(real, 0o700)  # ours: close it; libraries others planted are not ours (below)
    return cache


def _build(name: str, cdef: str, src: str, flags: list[str], cache: Path, target: Path,
           include_dirs: list[str] | None = None) -> None:
    """Compile in a temporary folder of the cache and rename the library to ``target``."""
    import cffi

    ffi = cffi.FFI()
    ffi.cdef(cdef)
    ffi.set_source(name, src, extra_compile_args=flags, include_dirs=include_dirs or [])
    with tempfile.TemporaryDirectory(dir=cache) as tmp:
        try:
            so = Path(ffi.compile(tmpdir=tmp, verbose=False))
        except Exception as e:  # cffi/setuptools raise several kinds; all mean "no build"
            cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
            why = " ".join(str(e).split())[:200] or type(e).__name__
            raise KernelBuildError(f"cannot compile the C kernels (compiler {cc!r}: {why})"
                                   ) from None
        os.chmod(so, 0o700)
        os.replace(so, target)


def compile_cached(name: str, cdef: str, src: str, flags: list[str],
                   include_dirs: list[str] | None = None) -> Any:
    """The cffi module ``name`` (its source hash in the name), built once into the cache.

    ``include_dirs``: where the source's ``#include "..."`` headers are (their text must be
    part of ``cdef`` or ``src``, which the name's hash covers).

    Only ``cache_dir() / (name + EXT_SUFFIX)`` is loaded: the exact file built for this
    source. The build happens in a temporary folder and the library is renamed into place,
    so concurrent first uses (test workers, ranks) never load a half-written file.

    Raises:
        KernelBuildError: no working C compiler.
        KernelCacheError: the cache or the library is not the user's own.
    """
    cache = _safe_cache()
    target = cache / f"{name}{sysconfig.get_config_var('EXT_SUFFIX') or '.so'}"
    if target.is_file() and not _check_owned(target, "kernel library"):
        target.unlink()  # ours, but others could have changed it: build it again
    if not target.is_file():
        if name in _failed:
            raise _failed[name]
        try:
            _build(name, cdef, src, flags, cache, target, include_dirs)
        except KernelBuildError as e:
            _failed[name] = e
            raise
    spec = importlib.util.spec_from_file_location(name, target)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def load_module(degree: int) -> Any:
    """The kernel module for a degree; compiled on first use into the cache (atomic rename)."""
    if degree in _modules:
        return _modules[degree]
    nb, nq = (degree + 1) * (degree + 2) // 2, degree + 1
    src = f"#define NB {nb}\n#define NQ {nq}\n" + _SRC.read_text()
    # -march=native: the binary is tied to this processor, so its identity is in the cache key
    tag = hashlib.sha256((src + _CDEF + sys.version + _cpu_id()).encode()).hexdigest()[:16]
    mod = compile_cached(f"_rockfrac_bulk_p{degree}_{tag}", _CDEF, src, _FLAGS,
                         [str(_SRC.parent)])
    _modules[degree] = mod
    return mod


def is_contiguous(dofs: np.ndarray) -> bool:
    """True when cell c's dofs are exactly c * nd + [0, nd)."""
    return bool(np.array_equal(dofs.ravel(), np.arange(dofs.size)))


def _impedance_factors(Z1: np.ndarray, Z2: np.ndarray, fc: np.ndarray) -> np.ndarray:
    """Per interior facet [Zm/Zs, Zp/Zs, Zp Zm/Zs, 1/Zs] for the normal then tangential part."""
    out = np.zeros((fc.shape[0], 8))
    for k, Z in enumerate((Z1, Z2)):
        Zp, Zm = Z[fc[:, 0]], Z[fc[:, 1]]
        Zs = Zp + Zm
        out[:, 4 * k: 4 * k + 4] = np.column_stack([Zm / Zs, Zp / Zs, Zp * Zm / Zs, 1.0 / Zs])
    return np.ascontiguousarray(out)


class CBulk:
    """Holds contiguous copies of the operator data and calls the C kernel."""

    def __init__(self, op: Any) -> None:
        self.mod = load_module(op.ref.degree)
        ffi = self.mod.ffi
        geo, ref = op.geo, op.ref
        self.keep = {
            "dofs": np.ascontiguousarray(op.dofs, dtype=np.int64),
            "D": np.ascontiguousarray(ref.D.transpose(0, 2, 1), dtype=float),  # Dt[r][j][i]
            "detJ": np.ascontiguousarray(geo.detJ[: geo.nc], dtype=float),
            "Jinv": np.ascontiguousarray(geo.Jinv, dtype=float),
            "Tf": np.ascontiguousarray(ref.Tf, dtype=float),  # Tf[f][o][q][m]
            "fnodes": np.ascontiguousarray(ref.facet_nodes, dtype=np.int64),
            "qw": np.ascontiguousarray(ref.qw, dtype=float),
            "fc": np.ascontiguousarray(geo.fc, dtype=np.int64),
            "flf": np.ascontiguousarray(geo.flf, dtype=np.int64),
            "fo": np.ascontiguousarray(geo.fo, dtype=np.int64),
            "n": np.ascontiguousarray(geo.n, dtype=float),
            "length": np.ascontiguousarray(geo.length, dtype=float),
            "zk": _impedance_factors(op.Z1, op.Z2, geo.fc),
        }
        self.p = {k: ffi.from_buffer(("int64_t *" if v.dtype == np.int64 else "double *"), v)
                  for k, v in self.keep.items()}
        if is_contiguous(op.dofs):  # the usual DG layout: address cells without an index array
            self.p["dofs"] = ffi.NULL
        self.nc_owned, self.nb, self.nq, self.nf = geo.nc_owned, ref.nb, ref.nq, geo.fc.shape[0]
        if self.nq != op.ref.degree + 1:
            raise RuntimeError("facet quadrature size differs from the compiled NQ")

    def apply(self, y: np.ndarray, b: np.ndarray) -> None:
        """B += bulk residual of y (both float64, contiguous)."""
        ffi, lib, p = self.mod.ffi, self.mod.lib, self.p
        yp = ffi.from_buffer("double *", y)
        bp = ffi.from_buffer("double *", b)
        lib.bulk_volume(self.nc_owned, ffi.NULL, self.nb, yp, bp, p["dofs"], p["D"], p["detJ"],
                        p["Jinv"], 1)
        lib.bulk_facets(self.nf, ffi.NULL, ffi.NULL, 0.0, self.nc_owned, self.nb, self.nq, yp,
                        bp, ffi.NULL, p["dofs"], p["Tf"], p["fnodes"], p["qw"], p["fc"],
                        p["flf"], p["fo"], p["n"], p["length"], p["zk"])

    def apply_subset(self, y: Any, b: Any, cells: Any, nc: int, facets: Any, modes: Any,
                     nsel: int, bf: Any, wf: float, add: bool) -> None:
        """The bulk residual of a cell and facet subset (cffi pointers, see BulkOperator)."""
        lib, p = self.mod.lib, self.p
        lib.bulk_volume(nc, cells, self.nb, y, b, p["dofs"], p["D"], p["detJ"], p["Jinv"],
                        int(add))
        lib.bulk_facets(nsel, facets, modes, wf, self.nc_owned, self.nb, self.nq, y, b, bf,
                        p["dofs"], p["Tf"], p["fnodes"], p["qw"], p["fc"], p["flf"], p["fo"],
                        p["n"], p["length"], p["zk"])
