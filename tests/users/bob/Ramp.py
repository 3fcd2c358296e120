"""Someone else's model, also with a module named model.py: y = model.slope() * t."""
from model import slope
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Ramp(Fmi2Slave):
    author = "bob"
    description = "y = slope t"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = slope() * (current_time + step_size)
        return True
