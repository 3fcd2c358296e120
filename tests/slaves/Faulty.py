"""Test slave that misbehaves on purpose from t >= fault_time: y = t (a clock), input u unused.

mode: 0 behaves; 1 raises in do_step without logging (an unannounced exception); 2 outputs NaN;
3 refuses the step (do_step returns False: fmi2Discard); 4 never returns from do_step (sleeps);
5 reports an error the way our slaves do (logged, and answered: fmi2Error); 6 logs a warning while
computing y and answers it (fmi2Warning from fmi2GetReal, the value still delivered); 7 logs a
fatal error in do_step and answers it (fmi2Fatal); 8 refuses any step
longer than fault_time, whenever it comes (a step size it cannot take, as a master that retries
smaller meets).
It overrides pythonfmu's do_step itself, past the guard of fmu_glue.slave, to misbehave as a
foreign FMU would.
"""
import time

from pythonfmu.enums import Fmi2Status

from fmu_glue.slave import Slave


class Faulty(Slave):
    description = "misbehaves on purpose"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("mode", 0, "0 ok, 1 raise, 2 NaN output, 3 discard, 4 hang, 5 announced error, 6 warning from y, 7 fatal, "
                       "8 discard steps longer than fault_time")
        self.parameter("fault_time", 0.0, "time from which the fault happens", "s")
        self.input("u", 0.0, "unused input")
        self.output("y", self._y, "the time, or NaN in mode 2", "s")
        self._t = 0.0

    def _faulty(self, t):
        return t >= self.values["fault_time"]

    def _y(self):
        if self.values["mode"] == 6 and self._faulty(self._t):
            self.log(f"y at t = {self._t:.9g} s is only approximate", Fmi2Status.warning)
        return float("nan") if self.values["mode"] == 2 and self._faulty(self._t) else self._t

    def _fmi_refresh(self):
        status = super()._fmi_refresh()
        return Fmi2Status.warning if status is None and self.values["mode"] == 6 and self._faulty(self._t) else status

    def _setup(self, start_time):
        self._t = start_time

    def do_step(self, current_time, step_size):
        mode = self.values["mode"]
        if mode == 8 and step_size > self.values["fault_time"] + 1e-12:
            return False
        if self._faulty(current_time) and mode != 8:
            if mode == 1:
                raise RuntimeError("unannounced")
            if mode == 3:
                return False
            if mode == 4:
                time.sleep(3600)
            if mode == 5:
                self._record_error(f"at t = {current_time:.9g} s: announced error")
                return Fmi2Status.error
            if mode == 7:
                self.log(f"at t = {current_time:.9g} s: beyond repair", Fmi2Status.fatal)
                return Fmi2Status.fatal
        self._t = current_time + step_size
        self.stale[0] = 1  # y follows the time
        return True

    def _internal_state(self):
        return {"t": self._t}

    def _restore_internal(self, state):
        self._t = state["t"]
