"""Benchmark slave: the plant's interface (2 inputs, 4 outputs) and no work at all."""
from fmu_glue.slave import Stateless


class NullPlant(Stateless):
    description = "does nothing, fast"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for i in (1, 2):
            self.input(f"tau[{i}]", 0.0, "ignored")
        for name in ("q[1]", "q[2]", "qdot[1]", "qdot[2]"):
            self.output(name, lambda: 0.5, "constant")
