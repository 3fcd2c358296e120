"""erin's thermostat, a PythonFMU3 model (its Fmi3Slave, FMI 3.0): heat = gain * (setpoint -
temperature) from her helper module, heating while heat > 0, a count of the steps, a warning
through Python's logging when the room is below 10 degrees, an exception for a temperature that
is not a number, and the end of the simulation asked for once the time reaches stop_after."""
import logging
import math

from control import proportional
from pythonfmu3 import Boolean, Float64, Fmi3Causality, Fmi3Slave, Fmi3StepResult, Fmi3Variability, Int32, String

log = logging.getLogger(__name__)


class Thermostat3(Fmi3Slave):
    author = "erin"
    description = "a proportional thermostat"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.temperature = 20.0
        self.setpoint = 21.0
        self.gain = 2
        self.stop_after = 1e9
        self.label = "room"
        self.heat = 0.0
        self.heating = False
        self.steps = 0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous))
        self.register_variable(Float64("temperature", causality=Fmi3Causality.input, variability=Fmi3Variability.continuous, start=20.0))
        for name, kind in (("setpoint", Float64), ("gain", Int32), ("stop_after", Float64), ("label", String)):
            self.register_variable(kind(name, causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable,
                                        start=getattr(self, name)))
        self.register_variable(Float64("heat", causality=Fmi3Causality.output, variability=Fmi3Variability.continuous))
        self.register_variable(Boolean("heating", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))
        self.register_variable(Int32("steps", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))

    def do_step(self, current_time, step_size):
        if math.isnan(self.temperature):
            raise ValueError("the temperature is not a number")
        if self.temperature < 10.0:
            log.warning("%s: %.1f degrees is below 10", self.label, self.temperature)
        self.heat = proportional(self.gain, self.setpoint - self.temperature)
        self.heating = self.heat > 0.0
        self.steps += 1
        self.time = current_time + step_size
        return Fmi3StepResult(terminateSimulation=self.time >= self.stop_after - 1e-12)
