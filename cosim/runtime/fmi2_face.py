"""A PythonFMU3 ``Fmi3Slave`` as the slave library drives a slave (cosim/runtime/shim/python_slave.c,
which calls pythonfmu's ``Fmi2Slave`` methods): every FMU built from a PythonFMU3 model carries
this file (as ``<package>/_fmi2_face.py``, beside its own copy of pythonfmu3) and runs it there;
the slave script's model class is rebound to ``face(model)`` at its end.

What the face translates, method by method:

- ``get_real``/``set_real`` are the model's ``get_float64``/``set_float64``, ``get_integer``/
  ``set_integer`` its ``get_int32``/``set_int32``; Booleans and Strings are the same calls.  (The
  FMU's description holds only those four types: the build refuses the others by name.)
- ``setup_experiment(start, stop, tolerance)`` is the model's ``setup_experiment(start)``.
- ``do_step`` takes what the model's returns as PythonFMU3's own library does: a truth value (False
  refuses the step: fmi3Discard, the simulation ended), or an ``Fmi3StepResult``: its fmi3OK or
  fmi3Warning (with a warning) takes the step, and its ``terminateSimulation`` then ends the
  simulation with the step taken; its fmi3Discard refuses the step; its fmi3Error or fmi3Fatal is
  an exception (fmi3Error, with the traceback).
- The model's log queue, FMU state and its serialization, initialization and termination: its
  own.
"""
from __future__ import annotations


def face(model: type) -> type:
    """The class the slave library instantiates for the PythonFMU3 model class ``model``."""

    class Fmi2Face:
        __slots__ = ("slave",)
        wrapped = model

        def __init__(self, **kwargs):
            self.slave = model(**kwargs)

        @property
        def vars(self):
            return self.slave.vars

        def _get_log_queue(self):
            return self.slave._get_log_queue()

        def setup_experiment(self, start_time, stop_time=None, tolerance=None):
            return self.slave.setup_experiment(start_time)

        def enter_initialization_mode(self):
            return self.slave.enter_initialization_mode()

        def exit_initialization_mode(self):
            return self.slave.exit_initialization_mode()

        def terminate(self):
            return self.slave.terminate()

        def do_step(self, current_time, step_size):
            return accepted(self.slave, self.slave.do_step(current_time, step_size))

        def get_real(self, vrs):
            return self.slave.get_float64(vrs)

        def set_real(self, vrs, values):
            return self.slave.set_float64(vrs, values)

        def get_integer(self, vrs):
            return self.slave.get_int32(vrs)

        def set_integer(self, vrs, values):
            return self.slave.set_int32(vrs, values)

        def get_boolean(self, vrs):
            return self.slave.get_boolean(vrs)

        def set_boolean(self, vrs, values):
            return self.slave.set_boolean(vrs, values)

        def get_string(self, vrs):
            return self.slave.get_string(vrs)

        def set_string(self, vrs, values):
            return self.slave.set_string(vrs, values)

        def _get_fmu_state(self):
            return self.slave._get_fmu_state()

        def _set_fmu_state(self, state):
            return self.slave._set_fmu_state(state)

        @staticmethod
        def _fmu_state_to_bytes(state):
            return model._fmu_state_to_bytes(state)

        @staticmethod
        def _fmu_state_from_bytes(data):
            return model._fmu_state_from_bytes(data)

    Fmi2Face.__name__ = Fmi2Face.__qualname__ = model.__name__
    Fmi2Face.__doc__ = model.__doc__
    return Fmi2Face


class StepFailed(RuntimeError):
    """A step the model ended with fmi3Error or fmi3Fatal."""


def accepted(slave, result):
    """What the slave library takes from the step ``slave.do_step`` answered with ``result``: a
    truth value as it is; an Fmi3StepResult of fmi3OK or fmi3Warning (with a warning) as it is,
    the step taken (the slave library reads its terminateSimulation), of fmi3Discard False, of
    fmi3Error or fmi3Fatal an exception."""
    status = getattr(result, "status", None)
    if status is None:
        return bool(result)
    if int(status) >= 3:  # fmi3Error, fmi3Fatal
        raise StepFailed(f"do_step returned {result!r}")
    if int(status) == 1:  # fmi3Warning
        slave.log(f"do_step returned {result!r}", status=status)
    return result if int(status) != 2 else False
