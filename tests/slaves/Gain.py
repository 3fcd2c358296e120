"""Test slave: y = k u (direct feedthrough)."""
from fmu_glue.slave import Stateless


class Gain(Stateless):
    description = "y = k u"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("k", 1.0, "gain")
        self.input("u", 0.0, "input", "m")
        self.output("y", lambda: self.value("k") * self.value("u"), "output", "m", depends_on=("u",))
