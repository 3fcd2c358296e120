"""The result file formats, one module each, chosen by the file's suffix.

A format writes the lines of one kind of result file; ``cosim.master.recording.ResultFile`` owns
the file (atomic, the output interval, the last row, a failed write, the summary).  A module of
this package that defines ``FORMAT`` (a Format subclass with its ``suffix``) is a format: a new
one is a new file here, and ``--output`` and ``simulate(output=)`` take its suffix.
"""
from __future__ import annotations

import os
from functools import cache

from ..errors import UsageError
from ..plugins import defined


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
    Exact, in integers: no decimal arithmetic per row.  A row off the grid (the last successful
    time of an FMU that asked to terminate) keeps its own time."""

    def __init__(self, start: float, step: float):
        (s, sp), (h, hp) = _decimal(start), _decimal(step)
        self.t0, self.h = float(start), float(step)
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

    def value(self, k: int) -> float:
        """float(text(k)), without the text: a quotient of integers is rounded correctly."""
        return (self.start + k * self.step) / self.scale

    def on_grid(self, k: int, t: float) -> bool:
        """Whether the row of index ``k`` recorded at ``t`` is the grid's point k."""
        return t == self.t0 + k * self.h or abs(self.value(k) - t) <= 1e-9 * max(1.0, abs(t))

    def text_of(self, k: int, t: float) -> str:
        """The time of the row of index ``k`` recorded at ``t``, as a result file writes it."""
        return self.text(k) if self.on_grid(k, t) else repr(t)

    def value_of(self, k: int, t: float) -> float:
        return self.value(k) if self.on_grid(k, t) else t


def grid_time(start: float, step: float, k: int) -> str:
    """The communication point t0 + k*h as GridTimes writes it."""
    return GridTimes(start, step).text(k)


class Format:
    """One kind of result file.  ``suffix``: the file name's (".csv"); ``binary``: the file is
    opened in binary; ``streams``: it can go to a text stream (standard output).

    Made when the run starts, on ``out`` (the open file), ``columns`` (cosim.master.run.Column,
    the time first), ``grid`` (GridTimes) and ``every`` (the output interval in steps).  ``begin``
    writes what comes before the rows, ``rows(k0, rows)`` the rows of indices k0, k0 + every, ...
    (the last row of a run may follow off that spacing, alone), ``end`` what completes the file.
    An OSError they raise is the owner's to report."""

    suffix = ""
    binary = False
    streams = False

    @classmethod
    def refuses(cls, columns: list) -> str | None:
        """Why this format cannot hold ``columns``, or None."""
        return None

    def __init__(self, out, columns: list, grid: GridTimes, every: int):
        self.out, self.columns, self.grid, self.every = out, columns, grid, every

    def begin(self) -> None:
        pass

    def rows(self, k0: int, rows: list) -> None:
        raise NotImplementedError

    def end(self) -> None:
        pass


@cache
def formats() -> dict[str, type[Format]]:
    """{suffix: Format} of every module of this package that defines FORMAT."""
    found = {made.suffix: made for made in defined(__name__, __path__, "FORMAT")}
    return dict(sorted(found.items()))


def for_path(path, what: str = "--output") -> type[Format]:
    """The format a file's suffix names; a UsageError naming the file and the formats there are."""
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    known = formats()
    if suffix not in known:
        said = f"its suffix {suffix!r} names no result format" if suffix else "it has no suffix to choose a result format by"
        raise UsageError(f"{what} {str(path)!r}: {said}; the formats are {', '.join(known)}")
    return known[suffix]
