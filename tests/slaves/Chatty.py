"""Test slave that says something at every step, at the status its parameter ``level`` names (0 OK,
1 Warning, 3 Error), with a '%' in the text, then "done" at OK; y = the steps taken.  It says so too,
at the same status, when it is set up, when its state is saved or restored and when a state is
written to or read from bytes (through the instance made last: the class does both), and, at the status
``reading`` names, whenever its outputs are computed.  What it says is a tag of each message, never
the call's status (pythonfmu's rule): its steps, its set-up, a restored state and a computation of
its outputs answer the status ``answer`` names (0 OK, the default; 1 Warning; 3 Error), as a slave
answers one (python_slave.c).  For the front libraries' log filtering: what reaches the host with
logging on and off, and the status each call returns, also of the FMI 3.0 calls made of several
calls of the slave library."""
from enum import IntEnum

from pythonfmu.enums import Fmi2Status

from fmu_glue.slave import Slave

PENDING = IntEnum("Pending", {"pending": 5}).pending  # fmi2Pending, which pythonfmu's Fmi2Status does not name
STATUSES = {0: Fmi2Status.ok, 1: Fmi2Status.warning, 3: Fmi2Status.error, 5: PENDING}


class Chatty(Slave):
    description = "says something at every step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("level", 0, "the status of what each step says: 0 OK, 1 Warning, 3 Error, 5 Pending")
        self.parameter("reading", 0, "the status of what computing the outputs says: 0 OK, 1 Warning, 3 Error")
        self.parameter("answer", 0, "the status its steps, set-up, restores and output computations answer: 0 OK, 1 Warning, 3 Error")
        self.output("y", self._read_steps, "the steps taken")
        self._steps = 0
        Chatty.current = self

    @classmethod
    def _fmu_state_to_bytes(cls, state: dict) -> bytes:
        cls.current._say("state serialized")
        return super()._fmu_state_to_bytes(state)

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes) -> dict:
        state = super()._fmu_state_from_bytes(data)
        cls.current._say("state read from bytes")
        return state

    def _answered(self, result):
        """``result``, or the status ``answer`` names where the call succeeded and it names one."""
        return STATUSES[self.values["answer"]] if self.values["answer"] and (result is None or result is True) else result

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        return self._answered(super().setup_experiment(start_time, stop_time, tolerance))

    def do_step(self, current_time, step_size):
        return self._answered(super().do_step(current_time, step_size))

    def _fmi_refresh(self):
        return self._answered(super()._fmi_refresh())

    def _set_fmu_state(self, state):
        return self._answered(super()._set_fmu_state(state))

    def _say(self, text: str) -> None:
        self.log(text, STATUSES[self.values["level"]])

    def _read_steps(self) -> float:
        self.log(f"outputs computed after step {self._steps}", STATUSES[self.values["reading"]])
        return float(self._steps)

    def _setup(self, start_time):
        self._say(f"set up at t = {start_time:g} s")

    def enter_initialization_mode(self):
        self.log("entered initialization", Fmi2Status.ok)

    def _step(self, current_time, step_size):
        self._say(f"step {self._steps} at t = {current_time:g} s: 100% said")
        self.log(f"step {self._steps} done", Fmi2Status.ok)  # after it, a lesser tag
        self._steps += 1
        self.stale[0] = 1

    def _internal_state(self):
        self._say(f"state saved at step {self._steps}")
        return {"steps": self._steps}

    def _restore_internal(self, state):
        self._steps = state["steps"]
        self._say(f"state restored at step {self._steps}")
