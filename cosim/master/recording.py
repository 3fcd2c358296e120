"""Recorded results as CSV: a ``time`` column and one column per "instance.variable".

``CsvWriter`` is a master observer that streams the rows to the file as the run goes, so memory
stays flat in the stop time, under a hidden temporary name that ``close()`` renames onto the
file: a reader never sees half a file, and an interrupted run still leaves every row it reports.
A write that fails (a full disk) removes the temporary file and raises OutputError: the file
asked for is then as it was before the run.  It can also write to a stream (standard output).
"""
from __future__ import annotations

import csv
import ctypes
import io
import os
from array import array
from itertools import chain

from .errors import CosimError
from .execution import EveryNth, Observer
from .files import AtomicFile


class OutputError(CosimError):
    """The result file could not be written; the message names it and says what was kept."""


def _decimal(number: float) -> tuple[int, int]:
    """``number`` as (digits, places): the shortest decimal that reads back as it, 0.009 -> (9, 3)."""
    text = repr(float(number))  # the shortest: no trailing zero, but for the ".0" of a whole number
    mantissa, _, exponent = text.partition("e")
    whole, fraction = mantissa.split(".") if "." in mantissa else (mantissa, "")
    if fraction == "0":
        fraction = ""
    places = len(fraction) - int(exponent or 0)
    return int(whole + fraction) * 10 ** max(-places, 0), max(places, 0)


class GridTimes:
    """The communication points t0 + k*h as the shortest decimals the start and step imply:
    "0.009", not "0.009000000000000001" (float(text) is then the float nearest to that decimal).
    Exact, in integers: no decimal arithmetic per row."""

    def __init__(self, start: float, step: float):
        (s, sp), (h, hp) = _decimal(start), _decimal(step)
        self.places = max(sp, hp)
        self.start = s * 10 ** (self.places - sp)
        self.step = h * 10 ** (self.places - hp)
        self.scale = 10 ** self.places

    def text(self, k: int) -> str:
        value = self.start + k * self.step
        if not self.places:
            return str(value)
        sign = "-" if value < 0 else ""
        whole, fraction = divmod(abs(value), self.scale)
        fraction = f"{fraction:0{self.places}d}".rstrip("0")
        return f"{sign}{whole}.{fraction}" if fraction else f"{sign}{whole}"


def grid_time(start: float, step: float, k: int) -> str:
    """The communication point t0 + k*h as GridTimes writes it."""
    return GridTimes(start, step).text(k)


def _bool_text(value) -> str:
    return "1" if value else "0"


def _string_text(value) -> str:
    """A text field, always in double quotes (the csv module's QUOTE_ALL), so that a String that
    looks like a number ("3") is not read as one (fmpy.util.read_csv reads numbers only)."""
    out = io.StringIO()
    csv.writer(out, lineterminator="", quoting=csv.QUOTE_ALL).writerow([value])
    return out.getvalue()


def _hex_text(value) -> str:
    return bytes(value).hex()


def _formatter(value):
    """How a column whose values are like ``value`` is written: a float as Python reads it back
    exactly, a Boolean as 1 or 0 (fmpy.util.read_csv reads every column as a number), an
    integer as it is, a text always quoted, an FMI 3.0 Binary as its bytes in hexadecimal."""
    if isinstance(value, (bytes, bytearray)):
        return _hex_text
    if isinstance(value, float):
        return float.__repr__
    if isinstance(value, bool):
        return _bool_text
    if isinstance(value, int):
        return int.__repr__
    return _string_text


class CsvWriter(Observer):
    """Writes every ``interval``-th row from the first, and the last row in any case, to ``path``
    (a file, put in place whole when the run ends, or a text stream such as sys.stdout).

    ``written`` counts the data rows in the file and ``last_time`` is the time of its last row,
    for a message that says exactly what the file holds."""

    def __init__(self, path, interval: int = 1):
        self.path = path
        self.interval = interval
        self.written = 0
        self.last_time: str | None = None
        self._file: AtomicFile | None = None
        self._out = None
        self._kept = EveryNth(interval)  # which rows go in; its held row, the last seen, while it is not in the file
        self._formats = None  # each column's formatter, and _floats (every column a float), from the first block
        self._fast = None  # loop.c's row formatter, when every column is a float and every row is written
        self._buffer = None
        self.failed = False  # a write failed (OutputError): the file holds nothing of this run

    @property
    def streaming(self) -> bool:
        return hasattr(self.path, "write")

    def started(self, columns, steps, start_time, step) -> None:
        self._grid = GridTimes(start_time, step)
        self._grid_start, self._grid_step = float(start_time), float(step)
        if self.streaming:
            self._out = self.path
        else:
            self._existed = os.path.exists(self.path)
            try:
                self._file = AtomicFile(self.path)
            except OSError as exc:
                self.failed = True  # its error says what became of the file: nothing more is said of it
                raise OutputError(f"cannot write {str(self.path)!r}: {exc.strerror or exc}") from None
            self._out = self._file.file
        header = io.StringIO()
        csv.writer(header, lineterminator="\n").writerow(columns)
        self._emit(header.getvalue())

    def rows(self, block) -> None:
        if self._out is None:
            return
        if self._formats is None and block:
            self._formats = [_formatter(v) for v in block[0][1:]]
            self._floats = all(f is float.__repr__ for f in self._formats)  # the common case: one join of reprs a line
            if self.interval == 1 and self._formats and self._floats:
                from . import native

                self._fast = native.csv_rows()
        if self._fast is not None and block and self._fast_rows(block):
            return
        start, kept = self._kept.take(block)
        if kept:
            lines = [self._line(start + i * self.interval, row) for i, row in enumerate(kept)]
            self._emit("".join(line for line, _ in lines))
            self.written += len(lines)
            self.last_time = lines[-1][1]

    def _fast_rows(self, block) -> bool:
        """The block written by loop.c's formatter (the same bytes, four times faster): False
        when a row is off the grid, and the Python lines write it."""
        width = len(block[0])
        values = array("d", chain.from_iterable(block))
        capacity = len(block) * (width * 26 + 32)
        if self._buffer is None or len(self._buffer) < capacity:
            self._buffer = ctypes.create_string_buffer(capacity)
        grid = self._grid
        address = values.buffer_info()[0]
        n = self._fast(address, len(block), width, self._kept.seen, self._grid_start, self._grid_step, grid.start, grid.step,
                       grid.places, self._buffer, capacity)
        if n < 0:
            return False
        self._emit(self._buffer.raw[:n].decode("ascii"))
        self._kept.take(block)  # every row (the fast path runs only then)
        self.written += len(block)  # once they are in the file
        self.last_time = grid.text(self._kept.seen - 1)
        return True

    def _line(self, k: int, row) -> tuple[str, str]:
        """(the row's line, its time as written)."""
        t = row[0]
        text = self._grid.text(k)
        if t != self._grid_start + k * self._grid_step and abs(float(text) - t) > 1e-9 * max(1.0, abs(t)):
            text = repr(t)  # off the grid: the last successful time of an FMU that asked to terminate
        formats = self._formats
        if self._floats:
            return (f"{text},{','.join(map(float.__repr__, row[1:]))}\n" if formats else f"{text}\n"), text
        return ",".join([text, *(f(v) for f, v in zip(formats, row[1:]))]) + "\n", text

    def _emit(self, text: str) -> None:
        try:
            self._out.write(text)
        except OSError as exc:
            self._fail(exc)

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
        where = "standard output" if self.streaming else repr(str(self.path))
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
        """Write the last row if it is not in yet and put the file in place (once; a run with
        no row leaves no file)."""
        if self._out is None:
            return
        if self._kept.held is not None:
            line, last = self._line(*self._kept.held)
            self._kept.held = None
            self._emit(line)
            self.written += 1
            self.last_time = last
        if self.streaming:
            self._out = None
            try:
                self.path.flush()
            except OSError as exc:
                self._fail(exc)
            return
        file = self._file
        if not self.written:
            self._out, self._file = None, None
            file.discard()
            return
        try:
            file.commit()
        except OSError as exc:
            self._fail(exc)
        self._out, self._file = None, None
