"""Domain checks for parameters: each failure names the parameter, the value and the rule."""
from __future__ import annotations

import math


class ParameterError(ValueError):
    """A parameter lies outside its domain."""

    def __init__(self, name: str, value: object, rule: str):
        super().__init__(f"parameter {name} = {value!r} violates the rule: {rule}")
        self.name = name
        self.value = value
        self.rule = rule


def finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ParameterError(name, value, "must be a finite real number")


def positive(name: str, value: float) -> None:
    finite(name, value)
    if value <= 0.0:
        raise ParameterError(name, value, "must be > 0")


def nonnegative(name: str, value: float) -> None:
    finite(name, value)
    if value < 0.0:
        raise ParameterError(name, value, "must be >= 0")


def open_interval(name: str, value: float, low: float, high: float) -> None:
    finite(name, value)
    if not low < value < high:
        raise ParameterError(name, value, f"must lie in ({low:g}, {high:g})")


def whole_in_range(name: str, value: int, least: int, most: int) -> None:
    """A whole number in [least, most]."""
    if isinstance(value, bool) or not isinstance(value, int) or not least <= value <= most:
        raise ParameterError(name, value, f"must be an integer in [{least}, {most}]")


def per_joint(check, name: str, values: tuple, *args) -> None:
    """Apply ``check`` to each entry of a two-joint parameter, naming it ``name[i]`` (1-based)."""
    if len(values) != 2:
        raise ParameterError(name, values, "must have one value per joint (2)")
    for i, v in enumerate(values, start=1):
        check(f"{name}[{i}]", v, *args)
