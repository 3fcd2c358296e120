"""gina's marker: a clock x' = 1 that asks for event mode from its completed integrator step each
time x passes a mark (one every ``spacing``: a step event, which no state event indicator and no
time event announces) and counts the marks in its event iteration; it asks to end the simulation,
from the completed integrator step too, once x reaches ``last``.  A model exchange model
(cosim build-fmu); its co-simulation do_step counts the same marks, and refuses the step that
would take x to ``last`` (pythonfmu's way of ending a simulation)."""
import math
from types import SimpleNamespace

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial


class Marker(Fmi2Slave):
    author = "gina"
    description = "counts the marks a clock passes"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.125)
    output_dependencies = {"marks": (), "x": ()}
    continuous_states = {"x": "der(x)"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.spacing, self.last, self.marks, self.x, self.time = 0.25, 0.875, 0, 0.0, 0.0
        self.register_variable(Real("spacing", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    description="clock time between marks, s"))
        self.register_variable(Real("last", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    description="the clock's time at which the simulation should end, s"))
        self.register_variable(Integer("marks", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact, description="marks passed"))
        self.register_variable(Real("x", causality=Fmi2Causality.output, initial=Fmi2Initial.exact, description="the clock, s"))
        self.register_variable(Real("der(x)", causality=Fmi2Causality.local, description="its rate", getter=lambda: 1.0))

    def do_step(self, current_time, step_size):
        self.x += step_size
        self.marks = math.floor(self.x / self.spacing)
        return self.x < self.last

    def get_continuous_states(self):
        return [self.x]

    def set_continuous_states(self, values):
        self.x = values[0]

    def get_continuous_state_derivatives(self):
        return [1.0]

    def completed_integrator_step(self):
        return self.x >= (self.marks + 1) * self.spacing, self.x >= self.last

    def update_discrete_states(self):
        self.marks = math.floor(self.x / self.spacing)
        return SimpleNamespace()
