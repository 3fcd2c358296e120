"""The classical fourth-order Runge-Kutta method."""
from __future__ import annotations

import ctypes

from .fixed import FixedStep


class RungeKutta4(FixedStep):
    """The classical Runge-Kutta method of order 4: steps of ``step`` seconds (default: one per
    communication step, cut at time events); state events at the end of the step in which they
    occur; reproducible to the bit."""

    name = "rk4"

    def increment(self, t: float, dt: float) -> None:
        model, x, nx = self.model, self.x, self.model.nx
        stage, k = (ctypes.c_double * nx)(), [(ctypes.c_double * nx)() for _ in range(4)]
        for j, (c, a) in enumerate(((0.0, 0.0), (0.5, 0.5), (0.5, 0.5), (1.0, 1.0))):
            for i in range(nx):
                stage[i] = x[i] + a * dt * k[j - 1][i] if j else x[i]
            model.derivatives(t + c * dt, stage, k[j])
        for i in range(nx):
            x[i] += dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i])


SOLVER = RungeKutta4
