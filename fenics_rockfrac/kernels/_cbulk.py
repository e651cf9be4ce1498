"""Compile (once per source version, cached) and call the C bulk kernel through cffi."""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CBulk", "load_module"]

_SRC = Path(__file__).with_name("_bulk.c")
_CDEF = """
void bulk_volume(int nc_owned, int nb, const double *y, double *b, const int64_t *dofs,
                 const double *D, const double *detJ, const double *Jinv);
void bulk_facets(int nf, int nc_owned, int nb, int nq, const double *y, double *b,
                 const int64_t *dofs, const double *T, const double *qw, const int64_t *fc,
                 const int64_t *flf, const int64_t *fo, const double *normal,
                 const double *length, const double *Z1, const double *Z2);
void mass_solve(int nc_owned, int nb, const double *b, double *out, const int64_t *dofs,
                const double *Minv, const double *inv_rho_detJ, const double *Winv);
void mass_energy(int nc_owned, int nb, const double *y, const int64_t *dofs, const double *M,
                 const double *rho_detJ, const double *W, double *energies);
"""
_module: Any = None


def _cache_dir() -> Path:
    root = os.environ.get("ROCKFRAC_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "fenics_rockfrac")
    return Path(root)


def load_module() -> Any:
    """The compiled kernel module; compiled on first use into the cache (atomic rename)."""
    global _module
    if _module is not None:
        return _module
    import cffi

    src = _SRC.read_text()
    tag = hashlib.sha256((src + _CDEF + sys.version).encode()).hexdigest()[:16]
    name = f"_rockfrac_bulk_{tag}"
    cache = _cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    found = sorted(cache.glob(f"{name}*.so"))
    if not found:
        ffi = cffi.FFI()
        ffi.cdef(_CDEF)
        ffi.set_source(name, src, extra_compile_args=["-O3", "-fno-fast-math", "-std=c99"])
        with tempfile.TemporaryDirectory(dir=cache) as tmp:
            so = Path(ffi.compile(tmpdir=tmp, verbose=False))
            os.replace(so, cache / so.name)
        found = sorted(cache.glob(f"{name}*.so"))
    spec = importlib.util.spec_from_file_location(name, found[0])
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    _module = mod
    return mod


class CBulk:
    """Holds contiguous copies of the operator data and calls the C kernel."""

    def __init__(self, op: Any) -> None:
        self.mod = load_module()
        ffi = self.mod.ffi
        geo, ref = op.geo, op.ref
        self.keep = {
            "dofs": np.ascontiguousarray(op.dofs, dtype=np.int64),
            "D": np.ascontiguousarray(ref.D, dtype=float),
            "detJ": np.ascontiguousarray(geo.detJ[: geo.nc], dtype=float),
            "Jinv": np.ascontiguousarray(geo.Jinv, dtype=float),
            "T": np.ascontiguousarray(ref.T, dtype=float),
            "qw": np.ascontiguousarray(ref.qw, dtype=float),
            "fc": np.ascontiguousarray(geo.fc, dtype=np.int64),
            "flf": np.ascontiguousarray(geo.flf, dtype=np.int64),
            "fo": np.ascontiguousarray(geo.fo, dtype=np.int64),
            "n": np.ascontiguousarray(geo.n, dtype=float),
            "length": np.ascontiguousarray(geo.length, dtype=float),
            "Z1": op.Z1, "Z2": op.Z2,
        }
        self.p = {k: ffi.from_buffer(("int64_t *" if v.dtype == np.int64 else "double *"), v)
                  for k, v in self.keep.items()}
        self.nc_owned, self.nb, self.nq, self.nf = geo.nc_owned, ref.nb, ref.nq, geo.fc.shape[0]
        if self.nb > 15 or self.nq > 8:
            raise ValueError("C bulk kernel supports degree <= 4")

    def apply(self, y: np.ndarray, b: np.ndarray) -> None:
        """b += bulk residual of y (both float64, contiguous)."""
        ffi, lib, p = self.mod.ffi, self.mod.lib, self.p
        yp = ffi.from_buffer("double *", y)
        bp = ffi.from_buffer("double *", b)
        lib.bulk_volume(self.nc_owned, self.nb, yp, bp, p["dofs"], p["D"], p["detJ"], p["Jinv"])
        lib.bulk_facets(self.nf, self.nc_owned, self.nb, self.nq, yp, bp, p["dofs"], p["T"],
                        p["qw"], p["fc"], p["flf"], p["fo"], p["n"], p["length"], p["Z1"],
                        p["Z2"])
