"""frank's DC motor: armature current i and speed omega driven by the voltage V,
L di/dt = V - R i - K omega, J domega/dt = K i - b omega, one classical Runge-Kutta step per
communication step.  omega and i are states: no input reaches them at the same instant, which
output_dependencies says (pythonfmu ignores the attribute; cosim build-fmu writes it into the
modelDescription)."""
from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class DCMotor(Fmi2Slave):
    author = "frank"
    description = "a DC motor: voltage in, speed out"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.4, step_size=1e-3)
    output_dependencies = {"omega": (), "i": ()}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.R, self.L, self.K, self.J, self.b = 1.0, 0.5, 0.01, 0.01, 0.1
        self.V, self.i, self.omega = 0.0, 0.0, 0.0
        for name, what in (("R", "resistance, ohm"), ("L", "inductance, H"), ("K", "motor constant, N m/A"),
                           ("J", "rotor inertia, kg m2"), ("b", "viscous friction, N m s")):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable,
                                        description=what))
        self.register_variable(Real("V", causality=Fmi2Causality.input, description="armature voltage, V"))
        self.register_variable(Real("i", causality=Fmi2Causality.output, description="armature current, A"))
        self.register_variable(Real("omega", causality=Fmi2Causality.output, description="speed, rad/s"))

    def derivative(self, i, omega):
        return (self.V - self.R * i - self.K * omega) / self.L, (self.K * i - self.b * omega) / self.J

    def do_step(self, current_time, step_size):
        h, (i, w) = step_size, (self.i, self.omega)
        k1 = self.derivative(i, w)
        k2 = self.derivative(i + h / 2 * k1[0], w + h / 2 * k1[1])
        k3 = self.derivative(i + h / 2 * k2[0], w + h / 2 * k2[1])
        k4 = self.derivative(i + h * k3[0], w + h * k3[1])
        self.i = i + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        self.omega = w + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        return True
