"""Test slave that takes its process down in its fifth fmi2DoStep, as a broken foreign FMU would:
how is read from the environment variable CRASHING_MODE (inherited by the process that runs it):
"segfault" (a read at address 0), "abort", "hang" (never returns), "exit" (two lines on stderr, then
os._exit(3)); anything
else, or unset: it behaves (y = the number of steps taken)."""
import ctypes
import os
import time

from fmu_glue.slave import Slave


class Crashing(Slave):
    description = "takes its process down in its fifth step (CRASHING_MODE)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.output("y", lambda: float(self._steps), "steps taken so far")
        self._steps = 0

    def _step(self, current_time, step_size):
        self._steps += 1
        if self._steps == 5:
            mode = os.environ.get("CRASHING_MODE", "")
            if mode == "segfault":
                ctypes.string_at(0)
            elif mode == "abort":
                os.abort()
            elif mode == "hang":
                time.sleep(3600)
            elif mode == "exit":
                os.write(2, b"a last line\nleaving now\n")
                os._exit(3)
        self.stale[0] = 1

    def _internal_state(self):
        return {"steps": self._steps}

    def _restore_internal(self, state):
        self._steps = state["steps"]
