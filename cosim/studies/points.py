"""The points of a parameter study: what ``--vary`` says, as a full grid or a Latin hypercube.

    plant.m2=1.2,1.5,1.8           the values given, in that order (each read as --set reads one:
                                   a number, true or false, "quoted" or other text)
    controller.k3[1]=10:20:3       3 values evenly from 10 to 20, both ends included (a grid)
    controller.k3[1]=10:20         the range from 10 to 20 (a Latin hypercube's)

A grid is every combination, the first --vary varying slowest (as nested loops written in the
order given).  A Latin hypercube (``samples``) draws its points from each varied range
(scipy.stats.qmc, reproducible by seed); it needs ranges START:STOP, not lists.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

from ..master.errors import UsageError
from ..master.typed import value_of


@dataclass(frozen=True)
class Vary:
    """One varied variable, ``instance.variable``: its ``values`` (a list), or a ``span`` (start,
    stop, count) of evenly spaced values (count None: a Latin hypercube's range)."""

    name: str
    values: tuple | None = None
    span: tuple[float, float, int | None] | None = None

    def grid_values(self) -> tuple:
        if self.values is not None:
            return self.values
        start, stop, count = self.span
        if count is None:
            raise UsageError(f"--vary {self.name}={start!r}:{stop!r} is a range for --samples; a grid takes START:STOP:N "
                             "(N values, both ends included)")
        if count == 1:
            return (start,)
        return tuple(start + (stop - start) * i / (count - 1) for i in range(count))


def _number(text: str, where: str):
    """A range's end: a finite number."""
    value = value_of(text, where)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UsageError(f"{where}: a range needs numbers at both ends, got {text.strip()!r}")
    return value


def parse_vary(text: str) -> Vary:
    """``NAME=V1,V2,...`` or ``NAME=START:STOP:N``; a mistake is one UsageError naming the rule."""
    where = f"--vary {text!r}"
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or "." not in name or not spec.strip():
        raise UsageError(f"{where} must look like instance.variable=V1,V2,... or instance.variable=START:STOP:N")
    if ":" in spec and not spec.strip().startswith('"'):
        parts = spec.split(":")
        if len(parts) not in (2, 3):
            raise UsageError(f"{where}: a range is START:STOP:N (a grid's) or START:STOP (a Latin hypercube's)")
        start, stop = (_number(p, where) for p in parts[:2])
        if len(parts) == 2:
            return Vary(name, span=(float(start), float(stop), None))
        count = value_of(parts[2], where)
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise UsageError(f"{where}: N must be a whole number >= 1, got {parts[2].strip()!r}")
        return Vary(name, span=(float(start), float(stop), count))
    values = tuple(value_of(v, where) for v in spec.split(","))
    if len(set(map(repr, values))) != len(values):
        raise UsageError(f"{where}: a value is given twice")
    return Vary(name, values=values)


def check_names(varies: list[Vary]) -> None:
    names = [v.name for v in varies]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise UsageError(f"--vary {twice[0]!r} is given twice")


def grid(varies: list[Vary]) -> list[dict]:
    """Every combination of the varied values, the first varying slowest."""
    check_names(varies)
    return [dict(zip((v.name for v in varies), combination)) for combination in itertools.product(*(v.grid_values() for v in varies))]


def latin_hypercube(varies: list[Vary], samples: int, seed: int) -> list[dict]:
    """``samples`` points drawn from the varied ranges by a Latin hypercube of ``seed``."""
    from scipy.stats import qmc

    check_names(varies)
    listed = [v.name for v in varies if v.span is None]
    if listed:
        raise UsageError(f"--samples draws from ranges: give --vary {listed[0]}=START:STOP, not a list")
    counted = [v for v in varies if v.span[2] is not None]
    if counted:
        v = counted[0]
        raise UsageError(f"--vary {v.name}={v.span[0]!r}:{v.span[1]!r}:{v.span[2]}: --samples draws its points from a range, "
                         f"START:STOP; a count N belongs to a grid")
    if samples < 1:
        raise UsageError(f"--samples {samples} must be at least 1")
    unit = qmc.LatinHypercube(d=len(varies), seed=seed).random(samples)
    return [{v.name: float(v.span[0] + (v.span[1] - v.span[0]) * row[j]) for j, v in enumerate(varies)} for row in unit]


def make_points(vary: dict | list, samples: int | None = None, seed: int = 0) -> tuple[list[Vary], list[dict]]:
    """The study's points from ``vary``: {name: [values] or (start, stop, count)} (the API) or
    parsed --vary items; a grid, or a Latin hypercube of ``samples`` points."""
    varies = [_vary(name, spec) for name, spec in vary.items()] if isinstance(vary, dict) else list(vary)
    if not varies:
        raise UsageError("a sweep varies at least one variable (--vary NAME=V1,V2,..., NAME=START:STOP:N or, with --samples, NAME=START:STOP)")
    points = latin_hypercube(varies, samples, seed) if samples is not None else grid(varies)
    return varies, points


def _vary(name: str, spec) -> Vary:
    if isinstance(spec, tuple) and len(spec) == 3 and isinstance(spec[2], int) and not isinstance(spec[2], bool):
        return Vary(name, span=(float(spec[0]), float(spec[1]), spec[2]))
    if isinstance(spec, tuple) and len(spec) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in spec):
        return Vary(name, span=(float(spec[0]), float(spec[1]), None))  # a Latin hypercube's range
    if hasattr(spec, "__iter__") and not isinstance(spec, str):
        values = tuple(v.item() if hasattr(v, "item") else v for v in spec)
        if not values:
            raise UsageError(f"vary {name!r}: no values given")
        return Vary(name, values=values)
    raise UsageError(f"vary {name!r}: give a list of values or a (start, stop, count) range, not {spec!r}")
