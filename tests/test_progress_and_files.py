"""Small parts of the library, in-process: the progress bar as an observer, the checks of result
paths, the atomic writer, the lazy names of cosim.master and cosim."""
import io
import os
import stat

import pytest

import cosim
import cosim.master
from cosim.master.errors import FMUError, UsageError
from cosim.master.files import AtomicFile, check_folder, check_writable, write_text
from cosim.master.progress import Progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_bar_follows_the_blocks_on_a_terminal_and_clears_its_line():
    term = Terminal()
    with Progress(stream=term, delay=0.0) as bar:
        bar.started(["time"], 3000, 0.0, 0.001)
        for _ in range(3):
            bar.rows([(0.0,)] * 1000)
        bar.rows([(0.0,)])  # the last row: 3001 rows for 3000 steps
        assert "100.0%" in term.getvalue() and "[" + "#" * 30 + "]" in term.getvalue()
    assert term.getvalue().endswith("\r" + " " * 79 + "\r")


def test_the_bar_stays_silent_in_a_pipe_when_disabled_and_before_its_delay():
    for stream, enabled, delay in ((io.StringIO(), True, 0.0), (Terminal(), False, 0.0), (Terminal(), True, 3600.0)):
        with Progress(enabled=enabled, stream=stream, delay=delay) as bar:
            bar.started(["time"], 10, 0.0, 1.0)
            bar.rows([(0.0,)] * 11)
            bar.finished(None)
        assert stream.getvalue() == ""


def test_a_result_path_is_checked_and_named_in_full(tmp_path):
    assert check_writable(tmp_path / "a.csv", "--output") == tmp_path / "a.csv"
    with pytest.raises(UsageError) as info:
        check_writable(tmp_path / "no" / "a.csv", "--output")
    assert str(info.value) == f"--output '{tmp_path}/no/a.csv': the folder '{tmp_path}/no' does not exist"
    with pytest.raises(UsageError) as info:
        check_writable(tmp_path, "--json")
    assert str(info.value) == f"--json '{tmp_path}' is a folder; it must name a file"
    locked = tmp_path / "locked"
    locked.mkdir()
    (locked / "old.csv").write_text("x")
    os.chmod(locked / "old.csv", 0o444)
    os.chmod(locked, 0o555)
    try:
        if os.access(locked, os.W_OK):
            pytest.skip("running as a user whom permissions do not stop (root)")
        with pytest.raises(UsageError, match="is not writable"):
            check_writable(locked / "new.csv", "--output")
    finally:
        os.chmod(locked, 0o755)


def test_a_folder_for_figures_may_be_made_but_not_be_a_file(tmp_path):
    assert check_folder(tmp_path / "figs" / "deep", "--plots") == tmp_path / "figs" / "deep"
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(UsageError) as info:
        check_folder(tmp_path / "notes.txt", "--plots")
    assert str(info.value) == f"--plots '{tmp_path}/notes.txt' exists and is not a folder"
    with pytest.raises(UsageError) as info:
        check_folder(tmp_path / "notes.txt" / "below", "--plots")
    assert str(info.value) == f"--plots '{tmp_path}/notes.txt/below': '{tmp_path}/notes.txt' is not a writable folder"


def test_the_atomic_file_replaces_whole_or_leaves_the_old_one(tmp_path):
    target = tmp_path / "r.json"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with AtomicFile(target) as f:
            f.file.write("half")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old" and sorted(tmp_path.iterdir()) == [target]
    old = os.umask(0o077)
    try:
        write_text(target, "new")
    finally:
        os.umask(old)
    assert target.read_text() == "new" and stat.S_IMODE(target.stat().st_mode) == 0o600
    with AtomicFile(tmp_path / "b.bin", binary=True) as f:
        f.file.write(b"\x00\x01")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"


def test_the_lazy_names_are_the_modules_objects_and_others_are_refused():
    from cosim.master import api, execution, ssp, system

    assert cosim.master.Master is execution.Master and cosim.master.simulate is api.simulate
    assert cosim.master.open_system is ssp.open_system and cosim.master.Connection is system.Connection
    assert cosim.simulate is api.simulate and cosim.Master is execution.Master and cosim.System is system.System
    assert set(cosim.master.__all__) >= {"simulate", "Master", "Observer", "System", "Connection", "FMUError", "CsvWriter"}
    for module in (cosim, cosim.master):
        with pytest.raises(AttributeError) as info:
            getattr(module, "nothing_here")  # noqa: B009 (the attribute access is the test)
        assert str(info.value) == f"module {module.__name__!r} has no attribute 'nothing_here'"


def test_an_fmu_error_keeps_its_parts():
    exc = FMUError("plant", "fmi2DoStep", 0.25, "fmi2Error", "the reason")
    assert str(exc) == "instance 'plant': fmi2DoStep returned fmi2Error at t = 0.25 s: the reason"
    assert (exc.instance, exc.function, exc.time, exc.status, exc.detail) == ("plant", "fmi2DoStep", 0.25, "fmi2Error", "the reason")
    assert str(FMUError("c", "fmi2GetReal", 1.0, "fmi2Fatal")) == "instance 'c': fmi2GetReal returned fmi2Fatal at t = 1 s"
