"""The solvers that integrate a model exchange FMU between two communication points, one module
each, found by name (``--solver NAME[:OPTION=VALUE...]``; a new one is a new file here defining
``SOLVER``, a subclass of Solver whose keyword arguments are its options).

A solver works on a ``Continuous`` (cosim/master/integration.py): the FMU's continuous states
``x``, their derivatives and its event indicators, read and written through the FMU's own calls.
``start`` comes once, in continuous-time mode; ``advance(t, target)`` integrates from ``t`` (the
FMU's time and states are there) towards ``target`` and returns ``(time, state_event)``: the time
reached, with the FMU's time and states set there, and whether an event indicator changed sign
(then ``time`` is where it did, as closely as the solver locates it). ``reset(t)`` follows an
event, whose update may have changed the states and their nominals. The integration calls
``advance`` again until it reaches its target; between two calls it calls the FMU's
CompletedIntegratorStep, so a fixed-step solver returns after each of its steps.
"""
from __future__ import annotations

import math
from functools import cache

from .. import plugins
from ..errors import UsageError

DEFAULT = "cvode"
"""The solver of a model exchange component that names none: FMPy's default, with its settings."""


class Solver:
    """The base: ``name``; ``start``, ``advance``, ``reset`` as the package says."""

    name = "solver"

    def start(self, model, t: float, horizon: float) -> None:
        """Begin at ``t`` for a run that lasts ``horizon`` seconds (what a default maximum step reads)."""
        self.model = model

    def advance(self, t: float, target: float) -> tuple[float, bool]:
        raise NotImplementedError

    def reset(self, t: float) -> None:
        pass


def number(spec_name: str, option: str, value, least: float = 0.0, whole: bool = False):
    """``value`` (as given, text from the command line, or a number) as a finite number > ``least``;
    a UsageError naming the solver, the option, the value and the rule."""
    try:
        made = int(value) if whole else float(value)
    except (TypeError, ValueError):
        made = None
    if made is None or isinstance(value, bool) or not math.isfinite(made) or not made > least:
        kind = "a whole number" if whole else "a finite number"
        raise UsageError(f"solver {spec_name}: {option}={value!r} must be {kind} > {least:g}")
    return made


@cache
def registry() -> dict[str, type[Solver]]:
    """{name: the solver's class} of every module of this package that defines SOLVER."""
    found = {made.name: made for made in plugins.defined(__name__, __path__, "SOLVER")}
    return dict(sorted(found.items(), key=lambda item: (item[0] != DEFAULT, item[0])))


def make(spec: str, what: str = "solver") -> Solver:
    """A new solver from ``spec``: its name, then any options as ``:OPTION=VALUE`` ("cvode:rtol=1e-8",
    "rk4:step=1e-4"); a UsageError naming ``what``, the value and the rule."""
    return plugins.make(spec, registry(), what)
