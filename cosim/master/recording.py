"""Recorded results as CSV: a ``time`` column and one column per "instance.variable".

``CsvWriter`` is a master observer that streams the rows to the file as the run goes, so memory
stays flat in the stop time, under a hidden temporary name that ``close()`` renames onto the
file: a reader never sees half a file, and an interrupted run still leaves every row it reports.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .files import AtomicFile
from .execution import Observer

if TYPE_CHECKING:  # imported where it is used: a run without a CSV never needs decimal
    from decimal import Decimal


def grid_time(start: Decimal, step: Decimal, k: int) -> str:
    """The communication point t0 + k*h as the shortest decimal the step implies: "0.009", not
    "0.009000000000000001" (float(text) is then the float nearest to that decimal)."""
    return format((start + k * step).normalize(), "f")


def _text(value) -> str:
    """A float as Python reads it back exactly, a Boolean as 1 or 0 (fmpy.util.read_csv reads
    every column as a number), anything else as it is."""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, bool):
        return "1" if value else "0"
    return str(value)


class CsvWriter(Observer):
    """Writes every ``interval``-th row from the first, and the last row in any case, to ``path``.

    ``written`` counts the data rows in the file and ``last_time`` is the time of its last row,
    for a message that says exactly what the file holds."""

    def __init__(self, path, interval: int = 1):
        self.path = path
        self.interval = interval
        self.written = 0
        self.last_time: str | None = None
        self._file: AtomicFile | None = None
        self._k = 0
        self._last = None  # the last row seen, while it is not in the file

    def started(self, columns, steps, start_time, step) -> None:
        import csv
        from decimal import Decimal

        self._start, self._step = Decimal(repr(float(start_time))), Decimal(repr(float(step)))
        self._file = AtomicFile(self.path)
        self._writer = csv.writer(self._file.file, lineterminator="\n")
        self._writer.writerow(columns)

    def rows(self, block) -> None:
        interval, k = self.interval, self._k
        for row in block:
            if k % interval == 0:
                self._write(k, row)
                self._last = None
            else:
                self._last = (k, row)
            k += 1
        self._k = k

    def _write(self, k: int, row) -> None:
        self.last_time = grid_time(self._start, self._step, k)
        self._writer.writerow([self.last_time, *map(_text, row[1:])])
        self.written += 1

    def finished(self, result) -> None:
        self.close()

    def close(self) -> None:
        """Write the last row if it is not in yet and put the file in place (once; a run with
        no row leaves no file)."""
        if self._file is None:
            return
        if self._last is not None:
            self._write(*self._last)
            self._last = None
        file, self._file = self._file, None
        if self.written:
            file.commit()
        else:
            file.discard()

