"""What each parameter is, said once, on its dataclass field: unit, description, domain and the
name the FMU gives it.  The FMUs' variables, their documentation and the parameter checks are all
read from here.

    k1: Vec2 = parameter((12.0, 12.0), "proportional gain ...", "1/s", POSITIVE, entries=JOINTS)

Names.  A scalar field is its own name (``fmi_name`` renames it: ``lam`` is ``lambda``); a pair
per joint is ``name[1]``, ``name[2]`` (joints count from 1, as in the paper); a triple of
coefficients is ``name[0]`` .. ``name[2]`` (the paper's a0, a1, a2); a nested parameter dataclass
is a prefix (``nominal.m1``), or no prefix at all when its field is ``inline``.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

from . import checks

# The small records below are plain classes, not dataclasses: each FMU imports this module when it
# is instantiated, and a dataclass costs about half a millisecond to create.

# -- domains -------------------------------------------------------------------------------------
class Domain:
    """The values a parameter may take.  ``rule`` is the text a violation reports;
    ``minimum``/``maximum`` are the closed bounds an FMU can declare (FMI's min and max are
    inclusive, so an open bound is left to the check)."""

    __slots__ = ("check", "maximum", "minimum", "rule")

    def __init__(self, rule: str, check: Callable[[str, object], None], minimum: float | None = None,
                 maximum: float | None = None):
        self.rule, self.check, self.minimum, self.maximum = rule, check, minimum, maximum

    def __call__(self, name: str, value) -> None:
        self.check(name, value)


FINITE = Domain(checks.FINITE_RULE, checks.finite)
POSITIVE = Domain(checks.POSITIVE_RULE, checks.positive)
NONNEGATIVE = Domain(checks.NONNEGATIVE_RULE, checks.nonnegative, minimum=0.0)
FLAG = Domain("", lambda name, value: None)  # a Boolean: both values are meaningful


def between(low: float, high: float) -> Domain:
    """The open interval (low, high)."""
    return Domain(checks.open_interval_rule(low, high), lambda name, value: checks.open_interval(name, value, low, high))


def whole(least: int, most: int) -> Domain:
    """A whole number in [least, most]."""
    return Domain(checks.whole_rule(least, most), lambda name, value: checks.whole_in_range(name, value, least, most),
                  minimum=least, maximum=most)


# -- entries of a tuple-valued parameter or state ------------------------------------------------
class Entries:
    """How a tuple is laid out: its length, the first index, the word for one entry ("joint":
    "(joint 1)") and the rule a tuple of another length violates."""

    __slots__ = ("first", "length", "word", "wrong_length")

    def __init__(self, length: int, first: int, word: str, wrong_length: str):
        self.length, self.first, self.word, self.wrong_length = length, first, word, wrong_length

    def names(self, name: str) -> tuple[str, ...]:
        return tuple(f"{name}[{i}]" for i in range(self.first, self.first + self.length))

    def label(self, index: int) -> str:
        return f" ({self.word} {index})"


JOINTS = Entries(2, 1, "joint", "must have one value per joint (2)")
COEFFICIENTS = Entries(3, 0, "coefficient", "must have three entries")


# -- declaring fields ----------------------------------------------------------------------------
def parameter(default, text: str, unit: str | None = None, domain: Domain = FINITE, *,
              entries: Entries | None = None, fmi_name: str | None = None):
    """A dataclass field for one parameter (a scalar, or a tuple laid out as ``entries``)."""
    assert (entries is None) == (not isinstance(default, tuple)), "a tuple parameter says how its entries are named"
    assert entries is None or len(default) == entries.length, "the default has as many entries as its layout"
    return dataclasses.field(default=default, metadata={
        "text": text, "unit": unit, "domain": domain, "entries": entries, "fmi_name": fmi_name})


def group(factory, qualifier: str = "", *, inline: bool = False):
    """A dataclass field holding a nested parameter dataclass; ``qualifier`` is added to its
    descriptions ("true plant"), ``inline`` names its parameters without a prefix."""
    return dataclasses.field(default_factory=factory, metadata={"qualifier": qualifier, "inline": inline})


class State:
    """One (vector) state of a control law, published as outputs ``name[i]``."""

    __slots__ = ("entries", "name", "text", "unit")

    def __init__(self, name: str, entries: Entries, unit: str | None, text: str):
        self.name, self.entries, self.unit, self.text = name, entries, unit, text

    @property
    def names(self) -> tuple[str, ...]:
        return self.entries.names(self.name)

    def descriptions(self) -> tuple[str, ...]:
        first = self.entries.first
        return tuple(self.text + self.entries.label(first + i) for i in range(self.entries.length))


def state_names(states) -> tuple[str, ...]:
    return tuple(name for state in states for name in state.names)


# -- reading them --------------------------------------------------------------------------------
class Variable:
    """One scalar parameter as an FMU declares it."""

    __slots__ = ("default", "description", "domain", "name", "unit")

    def __init__(self, name: str, default, unit: str | None, description: str, domain: Domain):
        self.name, self.default, self.unit, self.description, self.domain = name, default, unit, description, domain

    def __repr__(self) -> str:
        return f"Variable({self.name!r}, {self.default!r}, {self.unit!r}, {self.description!r})"


def _name(f: dataclasses.Field) -> str:
    return f.metadata.get("fmi_name") or f.name


def _prefix(f: dataclasses.Field, prefix: str) -> str:
    return prefix if f.metadata.get("inline") else f"{prefix}{_name(f)}."


def _join(qualifier: str, more: str) -> str:
    return ", ".join(q for q in (qualifier, more) if q)


def variables(obj, prefix: str = "", qualifier: str = "") -> list[Variable]:
    """Every scalar of the parameter dataclass instance ``obj``, in field order, with the value
    ``obj`` holds as its default; ``qualifier`` is added to every description."""
    found = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            found += variables(value, _prefix(f, prefix), _join(qualifier, f.metadata.get("qualifier", "")))
            continue
        meta = f.metadata
        domain = meta["domain"]
        tail = (f" ({qualifier})" if qualifier else "") + (f"; {domain.rule}" if domain not in (FINITE, FLAG) else "")
        name = prefix + _name(f)
        entries = meta["entries"]
        if entries is None:
            found.append(Variable(name, value, meta["unit"], meta["text"] + tail, domain))
        else:
            for i, (entry, v) in enumerate(zip(entries.names(name), value)):
                found.append(Variable(entry, v, meta["unit"], meta["text"] + entries.label(entries.first + i) + tail, domain))
    return found


def flatten(obj, prefix: str = "") -> dict:
    """{FMI name: value} for every scalar in the parameter dataclass instance ``obj``."""
    return {v.name: v.default for v in variables(obj, prefix)}


def build(cls, values: dict, prefix: str = "", template=None):
    """An instance of parameter dataclass ``cls`` read from ``values`` ({FMI name: value}, as
    ``flatten`` gives); Booleans and counts are taken as the type of their default."""
    template = template if template is not None else cls()
    kwargs = {}
    for f in dataclasses.fields(cls):
        current = getattr(template, f.name)
        if dataclasses.is_dataclass(current):
            kwargs[f.name] = build(type(current), values, _prefix(f, prefix), current)
        elif f.metadata["entries"] is not None:
            kwargs[f.name] = tuple(values[name] for name in f.metadata["entries"].names(prefix + _name(f)))
        elif isinstance(current, (bool, int)) and not isinstance(current, float):
            kwargs[f.name] = type(current)(values[prefix + _name(f)])
        else:
            kwargs[f.name] = values[prefix + _name(f)]
    return cls(**kwargs)


def validate(obj, prefix: str = "") -> None:
    """Check every parameter of ``obj`` against its domain; the first violation raises a
    ParameterError naming the parameter as the FMU calls it."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            validate(value, _prefix(f, prefix))
            continue
        name, domain, entries = prefix + _name(f), f.metadata["domain"], f.metadata["entries"]
        if entries is None:
            domain(name, value)
            continue
        if not isinstance(value, (tuple, list)) or len(value) != entries.length:
            raise checks.ParameterError(name, value, entries.wrong_length)
        for entry, v in zip(entries.names(name), value):
            domain(entry, v)


class Parameters:
    """Base of the parameter dataclasses: ``validate`` checks every field against its domain."""

    def validate(self, prefix: str = "") -> None:
        validate(self, prefix)
