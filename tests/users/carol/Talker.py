"""Someone's model that reports through Python's logging (pythonfmu alone, nothing of this
project): y integrates u; at every step a DEBUG and an INFO record, a WARNING when u is above 1,
and its helper module's checks (an ERROR record above 2, an exception below 0); and a String
parameter, its greeting."""
import logging

from checks import check
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String

log = logging.getLogger(__name__)


class Talker(Fmi2Slave):
    author = "carol"
    description = "y' = u, said aloud"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.5
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.greeting = "hello"
        self.register_variable(String("greeting", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        log.debug("step at t = %g s", current_time)
        log.info("u = %g", self.u)
        if self.u > 1:
            log.warning("u = %g is above 1", self.u)
        check(self.u)
        self.y += self.u * step_size
        return True
