"""What a study reports of each run: its metrics.

A new metric of one recorded signal is one function, made a metric by ``per_output``:

    def rms(values):                          # the values of one output at every communication point
        return float(np.sqrt(np.mean(values ** 2)))

    cosim.sweep(system, vary={...}, metrics=[per_output(rms)])

and it is reported for every (numeric) output the study records, as ``rms(instance.variable)``.
A metric of the whole run, reading several signals at once (the paper's IAE and ITAE of both
joints), is a ``Metric`` subclass naming the variables it needs and its results.  Metrics travel
to the worker processes by value (``studies.distribute``): a function, a lambda or a class defined
in a notebook's cell or a script's ``__main__`` works on any number of workers.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np


class Metric:
    """``name``; ``record``: the variables the run must record for it (None: the study's
    outputs); ``columns(recorded)``: the names of its results; ``compute(time, signals)``: their
    values, given the time and {column: values} of what it reads."""

    name: str = ""
    record: tuple[str, ...] | None = None

    def columns(self, recorded: list[str]) -> list[str]:
        raise NotImplementedError

    def compute(self, time: np.ndarray, signals: dict[str, np.ndarray]) -> list:
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<metric {self.name}>"


class PerOutput(Metric):
    """``function`` of each recorded output, reported as ``name(instance.variable)``."""

    def __init__(self, function: Callable[[np.ndarray], object], name: str | None = None):
        self.function = function
        self.name = name or function.__name__

    def columns(self, recorded: list[str]) -> list[str]:
        return [f"{self.name}({column})" for column in recorded]

    def compute(self, time, signals) -> list:
        return [self.function(values) for values in signals.values()]


def per_output(function: Callable[[np.ndarray], object], name: str | None = None) -> PerOutput:
    """The metric ``name`` (default: the function's name) of each recorded output.

    Parameters
    ----------
    function : callable
        Takes one output's values at every communication point (a NumPy array) and returns the
        point's figure for it.
    name : str or None
        The figure's name in the table's columns, ``name(instance.variable)``; None: the
        function's ``__name__``.
    """
    return PerOutput(function, name)


def final_value(values: np.ndarray):
    """The value at the last communication point."""
    value = values[-1]
    return value.item() if hasattr(value, "item") else value


def largest_absolute_value(values: np.ndarray) -> float:
    """The largest absolute value over the run."""
    return float(np.max(np.abs(values)))


final = PerOutput(final_value, "final")
max_abs = PerOutput(largest_absolute_value, "max_abs")
METRICS = {m.name: m for m in (final, max_abs)}
"""The metrics of any system, by the name ``--metric`` gives."""
DEFAULT = (final, max_abs)
