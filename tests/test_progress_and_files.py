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


class Clock:
    """time.perf_counter as a test sets it."""

    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


@pytest.mark.parametrize("steps, elapsed, rows, said", [
    (1_000_000, 1.0, 2048, "about 8 minutes more"),       # 487 s left
    (100_000_000, 2.0, 1024, "about 2 days more"),         # 195,000 s
    (10**15, 1.5, 4096, "about 11607 years more"),          # 3.7e11 s
    (200_000, 1.0, 4096, "about 48 s more"),                # under a minute: nothing said
])
def test_a_long_run_without_a_bar_says_once_how_long_it_will_take(monkeypatch, steps, elapsed, rows, said):
    import cosim.master.progress as progress

    clock = Clock()
    monkeypatch.setattr(progress.time, "perf_counter", clock)
    stream = io.StringIO()  # no terminal: no bar
    bar = Progress(stream=stream)
    bar.started(["time"], steps, 0.0, 0.001)
    bar.rows([(0.0,)] * 1024)  # at once: too early to judge
    assert stream.getvalue() == ""
    clock.now += elapsed
    bar.rows([(0.0,)] * (rows - 1024))
    bar.rows([(0.0,)] * 1024)  # said once at most
    text = stream.getvalue()
    if said == "about 48 s more":
        assert text == ""
        return
    stop = steps * 0.001
    assert text == (f"note: this run has {steps:,} steps to t = {stop:g} s; at the pace of its first {elapsed:.0f} s it needs {said} "
                    "(no progress bar: --quiet or no terminal; Ctrl-C stops it and keeps what it recorded)\n")


def test_with_a_bar_no_note_is_said_and_the_durations_have_their_units(monkeypatch):
    import cosim.master.progress as progress

    clock = Clock()
    monkeypatch.setattr(progress.time, "perf_counter", clock)
    term = Terminal()
    bar = Progress(stream=term, delay=3600.0)  # a bar, not yet drawn
    bar.started(["time"], 10**9, 0.0, 0.001)
    clock.now += 2.0
    bar.rows([(0.0,)] * 1024)
    assert term.getvalue() == ""
    assert [progress._duration(s) for s in (30, 119, 120, 7199, 7200, 172799, 172800, 2 * 365.25 * 86400)] == [
        "30 s", "119 s", "2 minutes", "120 minutes", "2 hours", "48 hours", "2 days", "2 years"]


def test_the_simulation_result_keeps_how_the_run_ended_through_slices_and_fields():
    import numpy as np

    from cosim.master.api import SimulationResult

    plain = np.zeros(3, dtype=[("time", float), ("x", float)]).view(SimulationResult)
    assert plain.stopped is None and plain.terminated is False
    plain.stopped, plain.terminated = "asked to terminate", True
    for part in (plain[:2], plain["x"], plain[1:]):
        assert isinstance(part, SimulationResult) and part.stopped == "asked to terminate" and part.terminated is True


class FullDisk(io.StringIO):
    def __init__(self, after: int = 0):
        super().__init__()
        self.after = after

    def write(self, text):
        if self.after <= 0:
            raise OSError(28, "No space left on device")
        self.after -= 1
        return super().write(text)


def test_a_stream_that_cannot_be_written_is_one_error_naming_it():
    from cosim.master.recording import CsvWriter, OutputError

    writer = CsvWriter(FullDisk(after=1))  # the header goes, the first block does not
    writer.started(["time", "x"], 3, 0.0, 0.1)
    with pytest.raises(OutputError) as info:
        writer.rows([(0.0, 1.0), (0.1, 2.0)])
    assert str(info.value) == "cannot write standard output: No space left on device (after 0 rows)"  # none reached it
    assert writer.failed and writer.written == 0
    writer.rows([(0.2, 3.0)])  # nothing more is tried
    writer.close()


@pytest.mark.parametrize("existing", [False, True])
def test_a_file_that_cannot_be_written_leaves_nothing_and_says_what_it_is_now(tmp_path, monkeypatch, existing):
    from cosim.master import files
    from cosim.master.recording import CsvWriter, OutputError

    path = tmp_path / "x.csv"
    if existing:
        path.write_text("old content\n")
    real = files.AtomicFile.__init__

    def failing(self, *args, **kwargs):
        real(self, *args, **kwargs)
        self.file = FullDisk(after=1)
        self.file.name = self.temporary

    monkeypatch.setattr(files.AtomicFile, "__init__", failing)
    writer = CsvWriter(path)
    writer.started(["time", "x"], 3, 0.0, 0.1)
    with pytest.raises(OutputError) as info:
        writer.rows([(0.0, 1.0)])
    fate = "is as it was before the run" if existing else "was not created"
    assert str(info.value) == f"cannot write {str(path)!r}: No space left on device (after 0 rows); nothing was kept: {str(path)!r} {fate}"
    assert sorted(p.name for p in tmp_path.iterdir()) == (["x.csv"] if existing else [])
    if existing:
        assert path.read_text() == "old content\n"


def test_where_the_system_denies_writing_the_checks_name_the_path_and_the_rule(tmp_path, monkeypatch):
    """What a user whom permissions stop meets (the suite runs as root, whom they do not stop:
    the system's answer, os.access, is given here): the folder, then an existing file, each named
    in full; and the access each check asks for is writing (and entering, for a folder)."""
    import cosim.master.files as files

    denied, asked = set(), []

    def access(path, mode):
        asked.append((str(path), mode))
        return str(path) not in denied

    monkeypatch.setattr(files.os, "access", access)
    target = tmp_path / "out.csv"
    denied.add(str(tmp_path))
    with pytest.raises(UsageError) as info:
        check_writable(target, "--output")
    assert str(info.value) == f"--output {str(target)!r}: the folder {str(tmp_path)!r} is not writable"
    assert asked == [(str(tmp_path), os.W_OK | os.X_OK)]
    denied.clear()
    target.write_text("old")
    denied.add(str(target))
    asked.clear()
    with pytest.raises(UsageError) as info:
        check_writable(target, "--output")
    assert str(info.value) == f"--output {str(target)!r} exists and is not writable"
    assert asked == [(str(tmp_path), os.W_OK | os.X_OK), (str(target), os.W_OK)]
    denied.clear()
    assert check_writable(target, "--output") == target  # a file that may be written over
    denied.add(str(tmp_path))
    asked.clear()
    with pytest.raises(UsageError) as info:
        check_folder(tmp_path / "plots", "--plots")
    assert str(info.value) == f"--plots {str(tmp_path / 'plots')!r}: {str(tmp_path)!r} is not a writable folder"
    assert asked == [(str(tmp_path), os.W_OK | os.X_OK)]
    denied.clear()
    assert check_folder(tmp_path / "plots", "--plots") == tmp_path / "plots"


def test_discarding_twice_or_after_the_temporary_file_went_is_harmless(tmp_path):
    target = tmp_path / "x.csv"
    first = AtomicFile(target)
    first.file.write("a")
    os.unlink(first.temporary)  # gone already (a cleaner, another process)
    first.discard()
    second = AtomicFile(target)
    second.discard()
    second.discard()
    assert list(tmp_path.iterdir()) == []
