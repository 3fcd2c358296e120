"""A study's table: one CSV row per point, in the points' order, the varied values under their own
names, then the results, then ``error`` (empty, or why the point has no results).

Every cell is written as Python writes the value (``repr`` of a float: it reads back exactly), so
the same study gives the same bytes however it was distributed.  The file is replaced whole, at
most once a second while the study runs and at its end, so an interrupted study leaves the rows
finished by then.  ``resume`` reads such a file: its rows are kept as they are, and the points
they hold are not run again; the completed file is the one an uninterrupted run writes.
"""
from __future__ import annotations

import csv
import io
import json
import math
import time
from pathlib import Path

from ..master.errors import UsageError
from ..master.files import AtomicFile


def cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).hex()
    return str(value)  # a float as repr writes it (a NumPy float too: not its repr)


def row_cells(varied: list[str], result: dict) -> list[str]:
    return [*(cell(result["values"][name]) for name in varied), *(cell(v) for v in result["results"]), result["error"]]


def key_of(varied: list[str], values: dict) -> tuple[str, ...]:
    """A point as the table writes its varied values: how a row finds its point again."""
    return tuple(cell(values[name]) for name in varied)


def _line(cells: list[str]) -> str:
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerow(cells)
    return out.getvalue()


class Table:
    """The rows of a study of ``columns`` whose points are ``points``, written to ``path``
    (None: kept only); ``kept``: rows read back from a partial file, {point index: cells}."""

    INTERVAL = 1.0  # s between two writes while the study runs

    def __init__(self, path: Path | None, columns: list[str], varied: list[str], points: list[dict], kept: dict | None = None):
        self.path, self.columns, self.varied, self.points = path, columns, varied, points
        self.rows: dict[int, list[str]] = dict(kept or {})
        self._written = -math.inf  # the first row is written at once

    def add(self, result: dict) -> None:
        self.rows[result["index"]] = row_cells(self.varied, result)
        if self.path is not None and time.monotonic() - self._written >= self.INTERVAL:
            self.write()

    @property
    def complete(self) -> bool:
        return len(self.rows) == len(self.points)

    def text(self) -> str:
        return _line(self.columns) + "".join(_line(self.rows[i]) for i in sorted(self.rows))

    def write(self) -> None:
        if self.path is None:
            return
        with AtomicFile(self.path) as partial:
            partial.file.write(self.text())
        self._written = time.monotonic()

    def write_json(self, path: Path, complete: bool) -> None:
        rows = [dict(zip(self.columns, self.rows[i])) for i in sorted(self.rows)]
        with AtomicFile(path) as partial:
            json.dump({"columns": self.columns, "rows": rows, "points": len(self.points), "complete": complete}, partial.file, indent=1)
            partial.file.write("\n")


def resume(path: Path, columns: list[str], varied: list[str], points: list[dict]) -> dict[int, list[str]]:
    """{point index: cells} of the rows ``path`` already holds for this study's points; a file of
    another study (other columns, a row that is no point of this one) is refused by name."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        return {}
    except OSError as exc:
        raise UsageError(f"--resume: cannot read {str(path)!r}: {exc.strerror or exc}") from None
    lines = list(csv.reader(io.StringIO(text)))
    if not lines:
        return {}
    if lines[0] != columns:
        raise UsageError(f"--resume: {str(path)!r} has the columns {', '.join(lines[0][:4])}{', ...' if len(lines[0]) > 4 else ''}, "
                         f"not this sweep's ({', '.join(columns[:4])}{', ...' if len(columns) > 4 else ''}): give the file of the same sweep")
    index = {key_of(varied, point): i for i, point in enumerate(points)}
    kept = {}
    for number, cells in enumerate(lines[1:], start=2):
        if len(cells) != len(columns):
            continue  # a row cut short (the file was written whole, so only by hand): run it again
        found = index.get(tuple(cells[:len(varied)]))
        if found is None:
            raise UsageError(f"--resume: row {number} of {str(path)!r} ({', '.join(cells[:len(varied)])}) is no point of this sweep")
        kept[found] = cells
    return kept
