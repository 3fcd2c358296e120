"""Someone's model on NumPy (a compiled package, taken from the building machine's site-packages:
cosim build-fmu --site-packages) and on a pure-Python package of their own (tinyunits, carried
in the FMU: --requirements): y = |(u, 2u, 2u)| in millimetres."""
import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from tinyunits import MILLI


class Norm(Fmi2Slave):
    author = "dave"
    description = "y = |(u, 2u, 2u)| / 1e-3"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 1.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = float(np.linalg.norm(np.array([1.0, 2.0, 2.0]) * self.u)) / MILLI
        return True
