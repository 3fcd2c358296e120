"""What the fixed-step solvers share: steps of ``step`` seconds (the last one of a stretch
shortened to its target), or one step per stretch (the default: a communication step, cut at the
FMU's time events, as FMPy's Euler steps), and state events detected at the end of the step in
which an event indicator changes sign, as FMPy and fmusim detect them: the numbers depend on no
tolerance and repeat to the bit, and an event's time is late by less than one step."""
from __future__ import annotations

import ctypes

from . import Solver, number


class FixedStep(Solver):
    """One formula of a step, ``increment``, taken in steps of a fixed size."""

    def __init__(self, step=None):
        self.step = None if step is None else number(self.name, "step", step)

    def start(self, model, t: float, horizon: float) -> None:
        super().start(model, t, horizon)
        n = max(1, model.nx)
        self.x, self.work = (ctypes.c_double * n)(), (ctypes.c_double * n)()
        self.z = model.indicators()

    def advance(self, t: float, target: float) -> tuple[float, bool]:
        model = self.model
        reach = target if self.step is None or t + self.step > target - 1e-9 * self.step else t + self.step
        if model.nx:
            model.states(self.x)
            self.increment(t, reach - t)
            model.set_time(reach)
            model.set_states(self.x)
        else:
            model.set_time(reach)
        before, self.z = self.z, model.indicators()
        return reach, any((a < 0 <= b) or (a > 0 >= b) for a, b in zip(before, self.z))

    def reset(self, t: float) -> None:
        self.z = self.model.indicators()

    def increment(self, t: float, dt: float) -> None:
        """Take ``self.x`` (the states at ``t``) to the states at ``t + dt``."""
        raise NotImplementedError
