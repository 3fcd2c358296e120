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
        self._written = False

    def _refresh(self) -> None:
        """No work at all: the constant outputs are computed once; a refresh after that only
        says they are fresh."""
        if not self._written:
            super()._refresh()
            self._written = True
        self.stale[0] = 0
