"""Result files: ``ResultFile`` is a master observer that streams the recorded rows to a file as
the run goes, in the format its suffix names (cosim/master/formats: .csv, .mat), so memory stays
flat in the stop time.  The file is written under a hidden temporary name that ``close()`` renames
onto it: a reader never sees half a file, and an interrupted run still leaves every row it
reports.  A write that fails (a full disk) removes the temporary file and raises OutputError: the
file asked for is then as it was before the run.  A CSV can also go to a stream (standard output).
"""
from __future__ import annotations

import os

from . import formats
from .errors import CosimError, UsageError
from .execution import EveryNth, Observer
from .files import AtomicFile
from .formats import GridTimes
from .formats.csvfile import Csv
from .run import Column


class OutputError(CosimError):
    """The result file could not be written; the message names it and says what was kept."""


class ResultFile(Observer):
    """Writes every ``interval``-th row from the first, and the last row in any case, to ``path``
    (a file, put in place whole when the run ends, or a text stream such as sys.stdout), in
    ``format`` (a cosim.master.formats.Format; default: the one the file's suffix names, CSV for
    a stream).

    ``written`` counts the data rows in the file and ``last_time`` is the time of its last row,
    for a message that says exactly what the file holds."""

    def __init__(self, path, interval: int = 1, format: type[formats.Format] | None = None):
        self.path = path
        self.interval = interval
        self.format = format or (Csv if hasattr(path, "write") else formats.for_path(path))
        if self.streaming and not self.format.streams:
            raise UsageError(f"a {self.format.suffix} result cannot go to a stream (it is completed at the end): give a file")
        self.written = 0
        self.columns: list[Column] | None = None  # what the master says of the columns, before the run
        self._file: AtomicFile | None = None
        self._out = None  # the format writing, while the file is open
        self._kept = EveryNth(interval)  # which rows go in; its held row, the last seen, while it is not in the file
        self._last = None  # (index, time) of the last row in the file
        self.failed = False  # a write failed (OutputError): the file holds nothing of this run

    @property
    def last_time(self) -> str | None:
        """The time of the file's last row, as the file writes it."""
        return self._grid.text_of(*self._last) if self._last is not None else None

    @property
    def streaming(self) -> bool:
        return hasattr(self.path, "write")

    def described(self, columns: list[Column]) -> None:
        why = self.format.refuses(columns)
        if why:
            raise UsageError(f"{self._where()}: {why}")
        self.columns = columns

    def started(self, columns, steps, start_time, step) -> None:
        about = self.columns or [Column(name, None, "", None, False) for name in columns]
        if self.streaming:
            out = self.path
        else:
            self._existed = os.path.exists(self.path)
            try:
                self._file = AtomicFile(self.path, binary=self.format.binary)
            except OSError as exc:
                self.failed = True  # its error says what became of the file: nothing more is said of it
                raise OutputError(f"cannot write {str(self.path)!r}: {exc.strerror or exc}") from None
            out = self._file.file
        self._grid = GridTimes(start_time, step)
        self._out = self.format(out, about, self._grid, self.interval)
        self._guarded(self._out.begin)

    def rows(self, block) -> None:
        if self._out is None:
            return
        start, kept = self._kept.take(block)
        if kept:
            self._put(start, kept)

    def _put(self, start: int, rows: list) -> None:
        self._guarded(self._out.rows, start, rows)
        self.written += len(rows)
        self._last = (start + (len(rows) - 1) * self.interval, rows[-1][0])

    def _guarded(self, write, *args) -> None:
        try:
            write(*args)
        except OSError as exc:
            self._fail(exc)

    def _where(self) -> str:
        return "standard output" if self.streaming else repr(str(self.path))

    def _fail(self, exc: OSError):
        """A write failed: the temporary file goes, and the error says what the file is now."""
        written, self.written = self.written, 0
        self._out, self.failed = None, True
        if self._file is not None:
            file, self._file = self._file, None
            try:
                file.discard()
            except OSError:
                pass
        where = self._where()
        kept = "" if self.streaming else (f"; nothing was kept: {where} is as it was before the run" if self._existed
                                          else f"; nothing was kept: {where} was not created")
        raise OutputError(f"cannot write {where}: {exc.strerror or exc} (after {written} rows){kept}") from None

    def finished(self, result) -> None:
        self.close()

    def summary(self) -> str | None:
        """What the file holds, in one sentence; None after a failed write (its error said it)."""
        if self.failed:
            return None
        where = "standard output" if self.streaming else str(self.path)
        if not self.written:
            return f"wrote nothing to {where}: no row was recorded"
        return f"wrote {self.written} row{'' if self.written == 1 else 's'} up to t = {self.last_time} s to {where}"

    def close(self) -> None:
        """Write the last row if it is not in yet and complete the file and put it in place (once;
        a run with no row leaves no file)."""
        if self._out is None:
            return
        if self._kept.held is not None:
            k, row = self._kept.held
            self._kept.held = None
            self._put(k, [row])
        if self.written:
            self._guarded(self._out.end)
        self._out = None
        if self.streaming:
            try:
                self.path.flush()
            except OSError as exc:
                self._fail(exc)
            return
        if not self.written:
            file, self._file = self._file, None
            file.discard()
            return
        try:
            self._file.commit()
        except OSError as exc:
            self._fail(exc)
        self._file = None


class CsvWriter(ResultFile):
    """A ResultFile in CSV whatever the file's name."""

    def __init__(self, path, interval: int = 1):
        super().__init__(path, interval, Csv)

