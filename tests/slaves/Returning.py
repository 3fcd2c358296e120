"""Test slave whose methods that the FMI calls return nothing of use hand back an object anyway
(a user's method may end in ``return self.something``): y = k u, as Gain.  Each object counts
itself while it is alive, so that a test can see whether the slave library let go of it."""
from fmu_glue.slave import Stateless


class Returned:
    made = alive = 0

    def __init__(self):
        Returned.made += 1
        Returned.alive += 1

    def __del__(self):
        Returned.alive -= 1


class Returning(Stateless):
    description = "y = k u; every method returns an object"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("k", 1.0, "gain")
        self.input("u", 0.0, "input")
        self.output("y", lambda: self.value("k") * self.value("u"), "output", depends_on=("u",))

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        super().setup_experiment(start_time, stop_time, tolerance)
        return Returned()

    def enter_initialization_mode(self):
        super().enter_initialization_mode()
        return Returned()

    def exit_initialization_mode(self):
        super().exit_initialization_mode()
        return Returned()

    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        return Returned()

    def terminate(self):
        super().terminate()
        return Returned()
