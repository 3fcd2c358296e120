"""Domain checks for parameters: each failure names the parameter, the value and the rule."""
from __future__ import annotations

import math

FINITE_RULE = "must be a finite real number"
POSITIVE_RULE = "must be > 0"
NONNEGATIVE_RULE = "must be >= 0"


def open_interval_rule(low: float, high: float) -> str:
    return f"must lie in ({low:g}, {high:g})"


def whole_rule(least: int, most: int) -> str:
    return f"must be an integer in [{least}, {most}]"


class ParameterError(ValueError):
    """A parameter lies outside its domain."""

    def __init__(self, name: str, value: object, rule: str):
        super().__init__(f"parameter {name} = {value!r} violates the rule: {rule}")
        self.name = name
        self.value = value
        self.rule = rule


def finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ParameterError(name, value, FINITE_RULE)


def positive(name: str, value: float) -> None:
    finite(name, value)
    if value <= 0.0:
        raise ParameterError(name, value, POSITIVE_RULE)


def nonnegative(name: str, value: float) -> None:
    finite(name, value)
    if value < 0.0:
        raise ParameterError(name, value, NONNEGATIVE_RULE)


def open_interval(name: str, value: float, low: float, high: float) -> None:
    finite(name, value)
    if not low < value < high:
        raise ParameterError(name, value, open_interval_rule(low, high))


def whole_in_range(name: str, value: int, least: int, most: int) -> None:
    """A whole number in [least, most]."""
    if isinstance(value, bool) or not isinstance(value, int) or not least <= value <= most:
        raise ParameterError(name, value, whole_rule(least, most))
