"""gina's ticker: a counter that counts the time events it has, one every ``period`` seconds from
its start time on, the first at the start time itself; no continuous state a solver could step
over them with.  A model exchange model (cosim build-fmu); its co-simulation do_step counts the
ticks within each step."""
import math
from types import SimpleNamespace

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial


class Ticker(Fmi2Slave):
    author = "gina"
    description = "counts ticks, one every period from the start"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.1)
    output_dependencies = {"ticks": ()}
    continuous_states = {"x": "der(x)"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.period, self.ticks, self.x, self.time, self.start = 0.25, 0, 0.0, 0.0, 0.0
        self.next = None  # the next tick: the start time itself, until the first update
        self.register_variable(Real("period", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    description="time between ticks, s"))
        self.register_variable(Integer("ticks", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact, description="ticks so far"))
        self.register_variable(Real("x", causality=Fmi2Causality.local, initial=Fmi2Initial.exact, description="a clock, s"))
        self.register_variable(Real("der(x)", causality=Fmi2Causality.local, description="its rate", getter=lambda: 1.0))

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start = self.time = start_time

    def do_step(self, current_time, step_size):
        end = current_time + step_size
        self.ticks = math.floor((end - self.start) / self.period + 1e-9) + 1
        return True

    def get_continuous_states(self):
        return [self.x]

    def set_continuous_states(self, values):
        self.x = values[0]

    def get_continuous_state_derivatives(self):
        return [1.0]

    def update_discrete_states(self):
        if self.next is None:  # initialization: the first tick is at the start time itself
            self.next = self.start
            return SimpleNamespace(nextEventTimeDefined=True, nextEventTime=self.next)
        if self.time >= self.next - 1e-9:
            self.ticks += 1
            self.next += self.period
        return SimpleNamespace(nextEventTimeDefined=True, nextEventTime=self.next)
