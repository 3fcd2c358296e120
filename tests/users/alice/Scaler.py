"""Someone's model, written for pythonfmu alone (its Fmi2Slave, nothing of this project): y = gain(u),
with the gain from a helper module of its own and an offset read from a data file in its resources."""
import os

from model import gain
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Scaler(Fmi2Slave):
    author = "alice"
    description = "y = gain(u) + offset"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        with open(os.path.join(self.resources, "offset.txt")) as f:
            self.offset = float(f.read())
        self.u = 1.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = gain(self.u) + self.offset
        return True
