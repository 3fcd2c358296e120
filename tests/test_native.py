"""cosim/master/native/__init__.py in process: which prebuilt C loop this machine takes (named as
the package's folders are), the reason when it has none or it does not load, the loaded
function's prototype, and the adapter that lets a Python stand-in take a C function's place.  Each
test starts with nothing loaded (tests/conftest.py's c_loop_loaded_anew)."""
import ctypes

import pytest

from cosim.master import native


@pytest.mark.parametrize("machine, named", [("x86_64", "x86_64"), ("AMD64", "x86_64"), ("amd64", "x86_64"), ("aarch64", "aarch64"),
                                            ("arm64", "aarch64"), ("ARM64", "aarch64"), ("riscv64", "riscv64"), ("i686", "i686")])
def test_the_machines_processor_is_named_as_the_libraries_folders_are(monkeypatch, machine, named):
    import platform

    monkeypatch.setattr(platform, "machine", lambda: machine)
    assert native.architecture() == named


@pytest.mark.parametrize("system, machine, folder", [("linux", "x86_64", "x86_64-linux"), ("linux", "aarch64", "aarch64-linux"),
                                                     ("win32", "AMD64", "x86_64-windows"), ("darwin", "arm64", ""), ("cygwin", "x86_64", "")])
def test_each_system_has_its_folder_or_none(monkeypatch, system, machine, folder):
    import platform
    import sys

    monkeypatch.setattr(sys, "platform", system)
    monkeypatch.setattr(platform, "machine", lambda: machine)
    assert native._machine() == folder


def test_without_a_library_for_this_machine_the_reason_names_the_machine(monkeypatch):
    import platform
    import sys

    monkeypatch.setattr(sys, "platform", "darwin")
    monkeypatch.setattr(platform, "machine", lambda: "arm64")
    assert native.library() == (None, "the package has no C loop for this machine (darwin arm64)")
    assert native.csv_rows() is None
    assert native.library() is native._loaded  # once per process


def test_a_library_that_does_not_load_is_said_so(tmp_path, monkeypatch):
    (tmp_path / "x86_64-linux").mkdir()
    (tmp_path / "x86_64-linux" / "loop.so").write_bytes(b"not an ELF file")
    monkeypatch.setattr(native, "LIBRARY_FOLDER", tmp_path)
    monkeypatch.setattr(native, "_machine", lambda: "x86_64-linux")
    run, why = native.library()
    assert run is None and why.startswith("the C loop does not load: ") and "loop.so" in why
    monkeypatch.setattr(native, "_machine", lambda: "aarch64-windows")  # a folder the package does not hold
    monkeypatch.setattr(native, "_loaded", None)
    assert native.library()[0] is None and native.library()[1].startswith("the package has no C loop for this machine")


def test_the_loaded_loop_takes_one_run_and_returns_a_count():
    run, why = native.library()
    if run is None:
        pytest.skip(why)
    assert run.restype is ctypes.c_long and run.argtypes == [ctypes.POINTER(native.Loop)]
    assert run._library_path == str(native.LIBRARY_FOLDER / native._machine() / "loop.so")
    assert native.csv_rows() is native.csv_rows() is not None


def test_a_python_stand_in_gets_the_raw_functions_arguments_as_ctypes_objects():
    got = []

    def spy(component, vr, n, values):
        got.append((type(component), component.value, vr[0], n.value, values[0]))
        return 7

    keep = []
    address = native.address(spy, native.TRANSFER, keep)
    assert len(keep) == 1 and isinstance(address, int)
    call = native.TRANSFER(address)
    refs, values = (ctypes.c_uint * 1)(42), (ctypes.c_double * 1)(2.5)
    assert call(ctypes.c_void_p(1234), refs, 1, values) == 7
    assert got == [(ctypes.c_void_p, 1234, 42, 1, 2.5)]
    real = ctypes.CDLL(None).abs
    assert native.address(real, native.TRANSFER, keep) == ctypes.cast(real, ctypes.c_void_p).value and len(keep) == 1
