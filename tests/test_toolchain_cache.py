"""cosim/toolchain/cache.py: the folder of the FMUs the command line builds for itself is keyed by
the content of every build input; the content's digest is kept under a key of the inputs' sizes
and modification times, so an unchanged tree is not read again, and any change is."""
import os

import pytest

from cosim.toolchain import cache


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """A source tree of two inputs (a folder and a file), a cache of its own, no pythonfmu files."""
    root = tmp_path / "src"
    (root / "pkg" / "sub").mkdir(parents=True)
    (root / "pkg" / "__pycache__").mkdir()
    (root / "pkg" / "a.py").write_text("a = 1\n")
    (root / "pkg" / "sub" / "b.so").write_bytes(b"\x7fELF" + bytes(100))
    (root / "pkg" / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"ignored")
    (root / "top.py").write_text("x = 2\n")
    monkeypatch.setattr(cache, "ROOT", root)
    monkeypatch.setattr(cache, "INPUTS", ("pkg", "top.py"))
    monkeypatch.setattr(cache.importlib.util, "find_spec", lambda name: None)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return root


def reads(monkeypatch) -> list:
    """The input files whose bytes are read from now on."""
    read = []
    original = cache.Path.read_bytes

    def counted(self):
        read.append(self.name)
        return original(self)

    monkeypatch.setattr(cache.Path, "read_bytes", counted)
    return read


def test_an_unchanged_tree_is_digested_once_and_a_change_of_content_is_seen(tree, monkeypatch):
    first = cache.build_digest()
    read = reads(monkeypatch)
    assert cache.build_digest() == first and read == []  # the memo: nothing read
    (tree / "pkg" / "a.py").write_text("a = 3\n")  # same size, another content (and time)
    changed = cache.build_digest()
    assert changed != first and sorted(read) == ["a.py", "b.so", "top.py"]
    os.utime(tree / "pkg" / "a.py", ns=(1, 1))  # a time of its own, the same content: read again, the same digest
    assert cache.build_digest() == changed
    (tree / "pkg" / "a.py").write_text("a = 1\n")
    os.utime(tree / "pkg" / "a.py", ns=(2, 2))
    assert cache.build_digest() == first  # the content decides, not the times


def test_the_digest_covers_names_new_files_and_the_python_but_not_bytecode(tree, monkeypatch):
    first = cache.build_digest()
    (tree / "pkg" / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"other")
    assert cache.build_digest() == first
    (tree / "pkg" / "sub" / "b.so").rename(tree / "pkg" / "sub" / "c.so")
    renamed = cache.build_digest()
    assert renamed != first
    (tree / "pkg" / "new.py").write_text("")
    added = cache.build_digest()
    assert added not in (first, renamed)
    monkeypatch.setattr(cache.sys, "version", "3.99.0 (another)")
    assert cache.build_digest() not in (first, renamed, added)
    assert cache.fmu_cache().name == f"fmus-{cache.build_digest()}"  # the folder's name carries it


def test_a_cache_that_cannot_be_written_costs_a_reading_not_the_digest(tree, tmp_path, monkeypatch):
    expected = cache.build_digest()
    blocked = tmp_path / "blocked"
    blocked.write_text("a file where the cache's folder would be")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))
    read = reads(monkeypatch)
    assert cache.build_digest() == expected and read
    assert cache.build_digest() == expected


def test_a_damaged_memo_is_not_believed(tree):
    expected = cache.build_digest()
    for memo in (cache.cache_root() / "digests").iterdir():
        memo.write_text("truncated")
    assert cache.build_digest() == expected


def test_every_file_an_fmu_is_made_of_is_an_input():
    """What an FMU carries (the libraries' binaries and sources, the Python beside the model:
    cosim/runtime/) and what builds it (cosim/toolchain/): a change to any of them gets new FMUs,
    a cached one is never stale."""
    from cosim import runtime
    from cosim.toolchain import shim

    inputs = set(cache._build_inputs())
    carried = [shim.PREBUILT / "x86_64-linux" / "front2.so", shim.SLAVE_SOURCE, runtime.FMI_LOGGING, runtime.FMI2_FACE,
               shim.HERE / "include" / "slave_api.h", cache.ROOT / "cosim" / "toolchain" / "bundle.py", cache.ROOT / "fmu_glue" / "slave.py"]
    assert [p for p in carried if p not in inputs] == []
