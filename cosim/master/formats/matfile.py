"""The result file of Dymola and OpenModelica: MATLAB level 4, the "binTrans" layout, as
OpenModelica writes it (tests/test_formats.py reads it back with DyMat, buildingspy and
scipy.io.loadmat).

Six matrices: ``Aclass`` (the file's kind), ``name`` and ``description`` (one column of text per
variable), ``dataInfo`` (per variable: its data matrix, its row there, interpolation,
extrapolation), ``data_1`` (the constant columns: parameters, at the start and the stop time) and
``data_2`` (the time and every other column, one matrix column per row of the run).  The rows
stream into data_2 as the run goes; the stop time in data_1 and data_2's count of columns are
completed at the end, as OpenModelica completes them.  Numbers are float64, the time the CSV's
own (its grid decimal), so that the two files hold the same numbers to the bit.
"""
from __future__ import annotations

import struct
import sys
from array import array

from . import Format

_TEXT, _INT32, _DOUBLE = 51, 20, 0  # MAT v4 types: little-endian, uint8 text; int32; float64


def _header(name: str, kind: int, rows: int, columns: int) -> bytes:
    label = name.encode("ascii") + b"\0"
    return struct.pack("<5i", kind, rows, columns, 0, len(label)) + label


def _text(name: str, lines: list[str]) -> bytes:
    """A text matrix of one column per line (binTrans), blank-padded, stored column by column."""
    encoded = [line.encode("latin-1", "replace") for line in lines]
    width = max([1, *map(len, encoded)])
    return _header(name, _TEXT, width, len(lines)) + b"".join(e.ljust(width) for e in encoded)


def _doubles(values) -> bytes:
    data = array("d", values)
    if sys.byteorder == "big":
        data.byteswap()
    return data.tobytes()


class Mat(Format):
    suffix, binary = ".mat", True

    @classmethod
    def refuses(cls, columns) -> str | None:
        texts = [c.name for c in columns[1:] if c.kind is not None and c.kind.python in (str, bytes)]
        if not texts:
            return None
        one = len(texts) == 1
        return (f"a .mat result holds numbers, and {', '.join(texts[:3])}{' ...' if len(texts) > 3 else ''} "
                f"{'is a String or Binary' if one else 'are Strings or Binaries'}: write a .csv, or leave "
                f"{'it' if one else 'them'} out of what is recorded")

    def __init__(self, out, columns, grid, every):
        super().__init__(out, columns, grid, every)
        self.constant = [j for j, c in enumerate(columns) if j and c.constant]
        self.varying = [j for j, c in enumerate(columns) if j and not c.constant]
        self.count = 0  # data_2's columns written: rows of the run
        self.stop_at = None  # the file offset of data_1's stop time
        self.count_at = None  # the file offset of data_2's column count
        self.last = None  # the time of the last row

    def _start(self, first: tuple) -> None:
        columns = self.columns
        info = [(0, 1, 0, -1)] + [None] * (len(columns) - 1)  # the time: the abscissa of every data matrix
        for i, j in enumerate(self.constant):
            info[j] = (1, i + 2, 0, 0)
        for i, j in enumerate(self.varying):
            info[j] = (2, i + 2, 0, -1)
        out = self.out
        out.write(self._aclass())
        out.write(_text("name", [c.name for c in columns]))
        out.write(_text("description", [self._description(c) for c in columns]))
        out.write(_header("dataInfo", _INT32, 4, len(columns)) + struct.pack(f"<{4 * len(columns)}i", *(n for i in info for n in i)))
        constants = [first[j] for j in self.constant]
        out.write(_header("data_1", _DOUBLE, 1 + len(constants), 2) + _doubles([self.grid.value_of(0, first[0]), *constants]))
        self.stop_at = out.tell()
        out.write(_doubles([first[0], *constants]))  # the stop time completed at the end
        self.count_at = out.tell() + 8  # data_2's header: type, rows, then its count of columns
        out.write(_header("data_2", _DOUBLE, 1 + len(self.varying), 0))

    @staticmethod
    def _aclass() -> bytes:
        """Aclass as OpenModelica writes it: four lines, one row each (the only text matrix not transposed)."""
        lines = [line.encode("ascii").ljust(11) for line in ("Atrajectory", "1.1", "", "binTrans")]
        return _header("Aclass", _TEXT, 4, 11) + bytes(lines[i][j] for j in range(11) for i in range(4))

    @staticmethod
    def _description(column) -> str:
        """As OpenModelica writes it: the unit in brackets after the text."""
        return f"{column.description} [{column.unit}]".lstrip() if column.unit else column.description

    def rows(self, k0: int, rows: list) -> None:
        if self.stop_at is None:
            self._start(rows[0])
        every, value_of, varying = self.every, self.grid.value_of, self.varying
        data = []
        for i, row in enumerate(rows):
            data.append(value_of(k0 + i * every, row[0]))
            data.extend(row[j] for j in varying)
        self.out.write(_doubles(data))
        self.count += len(rows)
        self.last = data[-1 - len(varying)]

    def end(self) -> None:
        if self.stop_at is None:
            return
        out = self.out
        out.seek(self.stop_at)
        out.write(_doubles([self.last]))
        out.seek(self.count_at)
        out.write(struct.pack("<i", self.count))
        out.seek(0, 2)


FORMAT = Mat
