"""Test slave that says something at every step, at the status its parameter names (0 OK,
1 Warning, 3 Error), with a '%' in the text, then "done" at OK; y = the steps taken.  For the front libraries' log
filtering: what reaches the host with logging on and off, and the status each call returns."""
from pythonfmu.enums import Fmi2Status

from fmu_glue.slave import Slave

STATUSES = {0: Fmi2Status.ok, 1: Fmi2Status.warning, 3: Fmi2Status.error}


class Chatty(Slave):
    description = "says something at every step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("level", 0, "the status of what each step says: 0 OK, 1 Warning, 3 Error")
        self.output("y", lambda: float(self._steps), "the steps taken")
        self._steps = 0

    def _step(self, current_time, step_size):
        self.log(f"step {self._steps} at t = {current_time:g} s: 100% said", STATUSES[self.values["level"]])
        self.log(f"step {self._steps} done", Fmi2Status.ok)  # after it, a lesser status: the call's stays the worst
        self._steps += 1
        self.stale[0] = 1

    def _internal_state(self):
        return {"steps": self._steps}

    def _restore_internal(self, state):
        self._steps = state["steps"]
