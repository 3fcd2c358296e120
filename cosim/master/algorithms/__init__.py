"""The co-simulation algorithms: how the connections are transferred at each communication point
and how the components step, one module each, found by name.

An algorithm gives the transfer order of the connections (``order``) and cuts the ordered links
into groups (``groups``): within a group every read comes before every write, groups follow one
another; from them the master builds the plan of batched FMI calls (plan.py).  It owns each
communication point: ``exchange`` makes the transfers at t (by default the plan's, in order) and
``step`` takes every component from t to t + h (by default each in turn), both on a Point
(loops.py) that offers the plan's reads and writes and the components' steps.  An algorithm that
keeps both defaults only orders the transfers, and declares ``native``: the C loop (native/),
which makes exactly those calls, may run it.  One that overrides either runs in the Python loop.

A module of this package that defines ``ALGORITHM`` (a subclass of FixedStep with its ``name``,
whose keyword arguments are its options and whose docstring's first paragraph says what it does)
is an algorithm: a new one is a new file here, and ``--algorithm NAME[:OPTION=VALUE...]``,
``simulate(algorithm=)``, the sweeps and docs/cli.md's list take it.  An object of one's own,
passed to Master, needs no file here.
"""
from __future__ import annotations

import inspect
from functools import cache

from ..errors import UsageError
from ..plugins import defined

DEFAULT = "ordered-jacobi"
"""The algorithm of a system that names none."""


class FixedStep:
    """The base of the fixed-step algorithms: every connection in the given order, one group; the
    plan's transfers, then every component's step.  ``native`` is True unless a subclass
    overrides ``exchange`` or ``step`` (and does not say otherwise)."""

    name = "fixed-step"
    native = True

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "native" not in cls.__dict__ and ("exchange" in cls.__dict__ or "step" in cls.__dict__):
            cls.native = False

    def order(self, components: dict, connections: list) -> list:
        return list(connections)

    def groups(self, links: list) -> list[list]:
        return [list(links)] if links else []

    def exchange(self, point) -> None:
        """The transfers at ``point.t``."""
        point.transfer_all()

    def step(self, point) -> None:
        """Every component from ``point.t`` to ``point.t + point.h``."""
        point.step_all()


def native(algorithm) -> bool:
    """Whether the C loop may run ``algorithm``: it says so, or, an object of its own, it has
    neither ``exchange`` nor ``step``."""
    return getattr(algorithm, "native", not (hasattr(algorithm, "exchange") or hasattr(algorithm, "step")))


@cache
def registry() -> dict[str, type[FixedStep]]:
    """{name: the algorithm's class} of every module of this package that defines ALGORITHM."""
    found = {made.name: made for made in defined(__name__, __path__, "ALGORITHM")}
    return dict(sorted(found.items(), key=lambda item: (item[0] != DEFAULT, item[0])))


def options(factory) -> list[str]:
    """The options an algorithm takes: its keyword arguments."""
    return [p.name for p in inspect.signature(factory).parameters.values() if p.kind is p.KEYWORD_ONLY or p.default is not p.empty]


def described(factory) -> str:
    """What an algorithm does: its docstring's first paragraph, on one line."""
    return " ".join(inspect.getdoc(factory).split("\n\n")[0].split())


def summary(factory) -> str:
    """What an algorithm does, in its docstring's first sentence."""
    return described(factory).split(". ")[0].rstrip(".")


def make(spec: str, what: str = "algorithm") -> FixedStep:
    """A new algorithm from ``spec``: its name, then any options as ``:OPTION=VALUE`` ("jacobi",
    "gauss-seidel:order=plant,controller"); a UsageError naming ``what``, the value and the rule."""
    name, *given = spec.split(":")
    known = registry()
    if name not in known:
        said = f"{what} {name!r}" if spec == name else f"{what} {spec!r}: {name!r}"
        raise UsageError(f"{said} is not one of {', '.join(known)}")
    factory, allowed, chosen = known[name], options(known[name]), {}
    for item in given:
        option, equals, value = item.partition("=")
        if not allowed:
            raise UsageError(f"{what} {spec!r}: {name} takes no options")
        if not equals or option not in allowed:
            raise UsageError(f"{what} {spec!r}: {item!r} is not OPTION=VALUE of an option of {name} (its options: {', '.join(allowed)})")
        chosen[option] = value
    return factory(**chosen)
