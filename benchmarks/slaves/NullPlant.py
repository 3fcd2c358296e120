"""Benchmark slave: the plant's interface (2 inputs, 4 outputs) and no work at all."""
from fmu_glue.slave import Slave


class NullPlant(Slave):
    description = "does nothing, fast"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for i in (1, 2):
            self.input(f"tau[{i}]", 0.0, "ignored")
        for name in ("q[1]", "q[2]", "qdot[1]", "qdot[2]"):
            self.output(name, lambda: 0.5, "constant")

    def _step(self, current_time, step_size):
        pass

    def _internal_state(self):
        return {}

    def _restore_internal(self, state):
        pass
