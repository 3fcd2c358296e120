"""CSV: a ``time`` column and one column per "instance.variable", a header line of their names,
a line per row; floats as Python reads them back exactly, the time as the grid's shortest decimal."""
from __future__ import annotations

import csv
import ctypes
import io
from array import array
from itertools import chain

from . import Format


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


class Csv(Format):
    suffix, streams = ".csv", True

    def __init__(self, out, columns, grid, every):
        super().__init__(out, columns, grid, every)
        self._formats = None  # each column's formatter, and _floats (every column a float), from the first block
        self._fast = None  # loop.c's row formatter, when every column is a float and every row is written
        self._buffer = None

    def begin(self) -> None:
        header = io.StringIO()
        csv.writer(header, lineterminator="\n").writerow([c.name for c in self.columns])
        self.out.write(header.getvalue())

    def rows(self, k0: int, rows: list) -> None:
        if self._formats is None:
            self._formats = [_formatter(v) for v in rows[0][1:]]
            self._floats = all(f is float.__repr__ for f in self._formats)  # the common case: one join of reprs a line
            if self.every == 1 and self._formats and self._floats:
                from .. import native

                self._fast = native.csv_rows()
        if self._fast is not None and len(rows) > 1 and self._fast_rows(k0, rows):
            return
        every = self.every
        self.out.write("".join(self._line(k0 + i * every, row) for i, row in enumerate(rows)))

    def _fast_rows(self, k0: int, rows: list) -> bool:
        """The rows written by loop.c's formatter (the same bytes, four times faster): False when
        a row is off the grid, and the Python lines write them."""
        width = len(rows[0])
        values = array("d", chain.from_iterable(rows))
        capacity = len(rows) * (width * 26 + 32)
        if self._buffer is None or len(self._buffer) < capacity:
            self._buffer = ctypes.create_string_buffer(capacity)
        grid = self.grid
        n = self._fast(values.buffer_info()[0], len(rows), width, k0, grid.t0, grid.h, grid.start, grid.step,
                       grid.places, self._buffer, capacity)
        if n < 0:
            return False
        self.out.write(self._buffer.raw[:n].decode("ascii"))
        return True

    def _line(self, k: int, row) -> str:
        text = self.grid.text_of(k, row[0])
        formats = self._formats
        if self._floats:
            return f"{text},{','.join(map(float.__repr__, row[1:]))}\n" if formats else f"{text}\n"
        return ",".join([text, *(f(v) for f, v in zip(formats, row[1:]))]) + "\n"


FORMAT = Csv
