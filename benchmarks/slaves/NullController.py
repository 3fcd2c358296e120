"""Benchmark slave: the APIDSM controller's interface (4 measured inputs, 11 outputs), no work."""
from fmu_glue.slave import Stateless

OUTPUTS = ("tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]", "integral[1]", "integral[2]", "a_hat[0]", "a_hat[1]", "a_hat[2]")


class NullController(Stateless):
    description = "does nothing, fast"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("q[1]", "q[2]", "qdot[1]", "qdot[2]"):
            self.input(name, 0.0, "ignored")
        for name in OUTPUTS:
            self.output(name, lambda: 1.0, "constant", depends_on=("q[1]",) if name.startswith("tau") else ())
        self._written = False

    def _refresh(self) -> None:
        """No work at all: the constant outputs are computed once; a refresh after that only
        says they are fresh."""
        if not self._written:
            super()._refresh()
            self._written = True
        self.stale[0] = 0
