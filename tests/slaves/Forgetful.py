"""Test slave: an integrator that claims canGetAndSetFMUstate but forgets its state on restore,
as a buggy FMU would: `cosim validate` must notice."""
from fmu_glue.slave import Slave


class Forgetful(Slave):
    description = "x' = 1, y = x; a restored state keeps the current x"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.output("y", lambda: self._x, "state", "s")
        self._x = 0.0

    def _step(self, current_time, step_size):
        self._x += step_size
        self.stale[0] = 1

    def _internal_state(self):
        return {}

    def _restore_internal(self, state):
        pass  # the bug: x is not brought back
