"""The classical fourth-order Runge-Kutta method."""
from __future__ import annotations

import ctypes

from .fixed import FixedStep


class RungeKutta4(FixedStep):
    """The classical Runge-Kutta method of order 4: steps of ``step`` seconds (default: one per
    communication step, cut at time events); state events at the end of the step in which they
    occur; reproducible to the bit."""

    name = "rk4"

    def start(self, model, t: float, horizon: float) -> None:
        super().start(model, t, horizon)
        n = max(1, model.nx)
        self.stage, self.k = (ctypes.c_double * n)(), [(ctypes.c_double * n)() for _ in range(4)]  # once, not at every step

    def increment(self, t: float, dt: float) -> None:
        model, x, nx, stage, k = self.model, self.x, self.model.nx, self.stage, self.k
        for j, c in enumerate((0.0, 0.5, 0.5, 1.0)):  # each stage at t + c dt, from x + c dt k[j - 1]
            for i in range(nx):
                stage[i] = x[i] + c * dt * k[j - 1][i] if j else x[i]
            model.derivatives(t + c * dt, stage, k[j])
        for i in range(nx):
            x[i] += dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i])

SOLVER = RungeKutta4
