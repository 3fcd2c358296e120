"""Test slave: x' = u by forward Euler, y = x (no feedthrough)."""
from fmu_glue.slave import Slave


class Integrator(Slave):
    description = "x' = u, y = x"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("x0", 0.0, "initial value")
        self.input("u", 1.0, "rate", "m")
        self.output("y", lambda: self._x, "state", "m")
        self._x = 0.0

    def _initialize(self):
        self._x = self.values["x0"]

    def _step(self, current_time, step_size):
        self._x += step_size * self.value("u")
        self.stale[0] = 1

    def _internal_state(self):
        return {"x": self._x}

    def _restore_internal(self, state):
        self._x = state["x"]
