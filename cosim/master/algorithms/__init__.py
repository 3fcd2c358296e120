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

from functools import cache

from .. import plugins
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


def make(spec: str, what: str = "algorithm") -> FixedStep:
    """A new algorithm from ``spec``: its name, then any options as ``:OPTION=VALUE`` ("jacobi",
    "gauss-seidel:order=plant,controller"); a UsageError naming ``what``, the value and the rule."""
    return plugins.make(spec, registry(), what)
