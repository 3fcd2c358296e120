"""gina's bouncing ball: height h and speed v under gravity g, bouncing with restitution e, as a
pythonfmu model with both interfaces.  ``continuous_states`` and ``event_indicators`` say which
variables a host's solver integrates (pythonfmu ignores them; cosim build-fmu writes the model
exchange interface), the methods below are PythonFMU3's model exchange names, and its own
do_step (co-simulation) takes 100 explicit Euler steps a communication step.  A bounce slower
than V_MIN leaves it at rest on the ground (else its bounces, ever shorter, would pile up at
2.56 s and a solver would step through the floor)."""
from types import SimpleNamespace

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial

V_MIN = 0.1  # m/s: a bounce slower than this leaves the ball at rest


class Ball(Fmi2Slave):
    author = "gina"
    description = "a bouncing ball"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=3.0, step_size=1e-2)
    output_dependencies = {"h": (), "v": ()}
    continuous_states = {"h": "der(h)", "v": "der(v)"}
    event_indicators = ("h",)  # the variable each event indicator is (FMI 3.0 names it)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.h, self.v, self.g, self.e, self.time, self.resting = 1.0, 0.0, -9.81, 0.7, 0.0, False
        self.register_variable(Real("g", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    description="gravity, m/s2"))
        self.register_variable(Real("e", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    description="coefficient of restitution"))
        self.register_variable(Real("h", causality=Fmi2Causality.output, initial=Fmi2Initial.exact, description="height, m"))
        self.register_variable(Real("v", causality=Fmi2Causality.output, initial=Fmi2Initial.exact, description="speed, m/s"))
        self.register_variable(Real("der(h)", causality=Fmi2Causality.local, description="the height's derivative, m/s",
                                    getter=lambda: self.v))
        self.register_variable(Real("der(v)", causality=Fmi2Causality.local, description="the speed's derivative, m/s2",
                                    getter=lambda: 0.0 if self.resting else self.g))

    def do_step(self, current_time, step_size):
        dt = step_size / 100
        for _ in range(100):
            if not self.resting:
                self.h, self.v = self.h + dt * self.v, self.v + dt * self.g
                self.bounce()
        return True

    def bounce(self) -> bool:
        """At the ground going down: up again at e times the speed, or at rest; whether it bounced."""
        bounced = not self.resting and self.h <= 0 and self.v < 0
        if bounced:
            self.h, self.v = 0.0, -self.e * self.v
            if self.v < V_MIN:
                self.v, self.resting = 0.0, True
        return bounced

    # -- model exchange --------------------------------------------------------------------------
    def get_continuous_states(self):
        return [self.h, self.v]

    def set_continuous_states(self, values):
        self.h, self.v = values

    def get_continuous_state_derivatives(self):
        return [0.0, 0.0] if self.resting else [self.v, self.g]

    def get_event_indicators(self):
        return [1.0 if self.resting else self.h]  # at rest: no more events

    def update_discrete_states(self):
        return SimpleNamespace(valuesOfContinuousStatesChanged=self.bounce())
