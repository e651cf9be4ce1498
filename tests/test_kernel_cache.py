"""The kernel cache loads only the exact library built for a source, from a folder of the
user's own (issue 15.9)."""

import os
import stat
import sysconfig

import pytest

from fenics_rockfrac.kernels._cbulk import (
    KernelBuildError,
    KernelCacheError,
    cache_dir,
    compile_cached,
)

CDEF = "int answer(void);"
SRC = "int answer(void) { return 42; }"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("ROCKFRAC_CACHE", str(d))
    assert cache_dir() == d
    return d


def test_only_the_exact_library_is_loaded_from_a_private_cache(cache):
    name = "_rockfrac_test_answer_0123456789abcdef"
    # a file planted where the old glob (name*.so, sorted) would have found it first
    cache.mkdir(mode=0o700)
    (cache / f"{name}.a.so").write_bytes(b"not a library")
    mod = compile_cached(name, CDEF, SRC, [])
    assert mod.lib.answer() == 42
    exact = cache / f"{name}{sysconfig.get_config_var('EXT_SUFFIX')}"
    assert exact.is_file() and mod.__file__ == str(exact)
    assert compile_cached(name, CDEF, SRC, []).lib.answer() == 42  # from the cache


def test_cache_is_created_private(cache):
    compile_cached("_rockfrac_test_answer_fedcba9876543210", CDEF, SRC, [])
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700


@pytest.mark.parametrize("mode", [0o777, 0o770, 0o722])
def test_own_cache_writable_by_others_is_closed(cache, mode):
    cache.mkdir()
    os.chmod(cache, mode)
    assert compile_cached("_rockfrac_test_answer_1111", CDEF, SRC, []).lib.answer() == 42
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700


def test_own_library_writable_by_others_is_rebuilt(cache):
    name = "_rockfrac_test_answer_2222"
    lib = cache / f"{name}{sysconfig.get_config_var('EXT_SUFFIX')}"
    cache.mkdir(mode=0o700)
    lib.write_bytes(b"changed by someone else")
    os.chmod(lib, 0o666)
    assert compile_cached(name, CDEF, SRC, []).lib.answer() == 42
    assert not stat.S_IMODE(lib.stat().st_mode) & 0o022


@pytest.mark.skipif(os.getuid() != 0, reason="changing a file's owner needs root")
def test_cache_or_library_of_another_owner_is_refused(cache):
    name = "_rockfrac_test_answer_3333"
    compile_cached(name, CDEF, SRC, [])
    lib = cache / f"{name}{sysconfig.get_config_var('EXT_SUFFIX')}"
    os.chown(lib, 65534, 65534)  # planted by another user under the exact name
    with pytest.raises(KernelCacheError, match="kernel library .* is owned by uid 65534"):
        compile_cached(name, CDEF, SRC, [])
    os.chown(cache, 65534, 65534)
    with pytest.raises(KernelCacheError, match="kernel cache .* is owned by uid 65534, not by "
                                               "you"):
        compile_cached("_rockfrac_test_answer_5555", CDEF, SRC, [])


def test_missing_compiler_is_one_line(cache, monkeypatch):
    monkeypatch.setenv("CC", str(cache / "no-such-cc"))
    with pytest.raises(KernelBuildError, match="cannot compile the C kernels") as e:
        compile_cached("_rockfrac_test_answer_4444", CDEF, SRC, [])
    assert "\n" not in str(e.value)
