"""The one compiler rule (eme_cosim/cbuild.py): a corrupt cached library is built again."""

import os
import shutil

import pytest

from eme_cosim import cbuild
from eme_cosim.errors import CompilerError

needs_cc = pytest.mark.skipif(not (os.environ.get("CC") or shutil.which("cc")
                                   or shutil.which("gcc")), reason="no C compiler")

SOURCE = '__attribute__((visibility("default"))) int answer(void) { return 42; }\n'


def _answer(path):
    lib = cbuild.load_shared(path, label="test")
    return lib, lib.answer()


@needs_cc
def test_a_truncated_cached_library_is_rebuilt_once(monkeypatch, tmp_path):
    monkeypatch.setenv(cbuild.CACHE_ENV, str(tmp_path))
    cc = cbuild.find_compiler()
    # built but not loaded here: truncating a library this process maps would kill it
    path, compiled, _ = cbuild.cached_library("t", SOURCE, cc, load=lambda path: None)
    assert compiled
    size = path.stat().st_size
    with open(path, "r+b") as fh:       # a killed copy / full disk: a cut-off file
        fh.truncate(64)
    again, compiled, (_, value) = cbuild.cached_library("t", SOURCE, cc, load=_answer)
    assert (again, compiled, value) == (path, True, 42)
    assert path.stat().st_size == size
    assert not list(tmp_path.rglob("*.part"))
    # a sound cached library is loaded, not compiled again
    assert cbuild.cached_library("t", SOURCE, cc, load=_answer)[1] is False


@needs_cc
def test_a_library_that_does_not_load_after_the_rebuild_is_an_error(monkeypatch, tmp_path):
    monkeypatch.setenv(cbuild.CACHE_ENV, str(tmp_path))
    calls = []

    def refuse(path):
        calls.append(path)
        raise CompilerError(f"test: cannot load {path}")
    cc = cbuild.find_compiler()
    cbuild.cached_library("t", SOURCE, cc, load=lambda path: None)
    with pytest.raises(CompilerError, match="cannot load"):
        cbuild.cached_library("t", SOURCE, cc, load=refuse)
    assert len(calls) == 2          # the cached file, then the one rebuild


def test_load_shared_names_the_file(tmp_path):
    bad = tmp_path / "bad.so"
    bad.write_bytes(b"not a library")
    with pytest.raises(CompilerError, match=f"test: cannot load {bad}"):
        cbuild.load_shared(bad, label="test")
