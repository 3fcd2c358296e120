"""Someone's model on a pure-Python package of their own (tinyunits, carried in the FMU:
cosim build-fmu --requirements): y = u in millimetres."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from tinyunits import MILLI


class Scale(Fmi2Slave):
    author = "dave"
    description = "y = u / 1e-3"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 1.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = self.u / MILLI
        return True
