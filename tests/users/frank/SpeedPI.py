"""frank's speed controller: V = kp e + ki x, e = omega_ref - omega, x the integral of e (taken
at each step's start).  V follows omega at the same instant (direct feedthrough), which
output_dependencies says; pythonfmu's own build ignores the attribute."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class SpeedPI(Fmi2Slave):
    author = "frank"
    description = "a PI speed controller"
    output_dependencies = {"V": ("omega_ref", "omega")}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.kp, self.ki = 100.0, 200.0
        self.omega_ref, self.omega, self.x = 1.0, 0.0, 0.0
        for name, what in (("kp", "proportional gain, V s/rad"), ("ki", "integral gain, V/rad")):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable,
                                        description=what))
        self.register_variable(Real("omega_ref", causality=Fmi2Causality.input, description="speed wanted, rad/s"))
        self.register_variable(Real("omega", causality=Fmi2Causality.input, description="speed measured, rad/s"))
        self.register_variable(Real("V", causality=Fmi2Causality.output, getter=self.voltage, description="voltage, V"))

    def voltage(self):
        return self.kp * (self.omega_ref - self.omega) + self.ki * self.x

    def do_step(self, current_time, step_size):
        self.x += (self.omega_ref - self.omega) * step_size
        return True
