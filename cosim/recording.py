"""Recorded results as CSV: a ``time`` column and one column per "instance.variable"."""
from __future__ import annotations

import csv
import io

from .report import write_atomically


def to_csv(columns: list[str], rows: list[list], interval_steps: int = 1) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for k, row in enumerate(rows):
        if k % interval_steps == 0 or k == len(rows) - 1:
            writer.writerow([repr(float(x)) if isinstance(x, float) else x for x in row])
    return buffer.getvalue()


def write_csv(path, columns, rows, interval_steps: int = 1) -> None:
    write_atomically(path, to_csv(columns, rows, interval_steps))
