"""Explicit Euler."""
from __future__ import annotations

from .fixed import FixedStep


class Euler(FixedStep):
    """Explicit Euler, x(t + dt) = x(t) + dt x'(t): steps of ``step`` seconds (default: one per
    communication step, cut at time events, as FMPy's Euler); state events at the end of the step
    in which they occur; reproducible to the bit."""

    name = "euler"

    def increment(self, t: float, dt: float) -> None:
        x, dx = self.x, self.work
        self.model.derivatives(t, x, dx)
        for i in range(self.model.nx):
            x[i] += dt * dx[i]


SOLVER = Euler
