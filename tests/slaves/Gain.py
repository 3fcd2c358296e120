"""Test slave: y = k u (direct feedthrough)."""
from fmu_glue.slave import Slave


class Gain(Slave):
    description = "y = k u"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("k", 1.0, "gain")
        self.input("u", 0.0, "input", "m")
        self.output("y", lambda: self.values["k"] * self.values["u"], "output", "m", depends_on=("u",))

    def _step(self, current_time, step_size):
        pass

    def _internal_state(self):
        return {}

    def _restore_internal(self, state):
        pass
