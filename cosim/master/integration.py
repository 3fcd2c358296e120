"""A model exchange FMU stepped like a co-simulation one: between two communication points a
solver of its own (cosim/master/solvers/) integrates its continuous states, and its events are
handled as the standard defines them, so that the rest of the master (the plan, the algorithms,
both loops, the recording, the faults) sees one more component with a DoStep.

``Integration.do_step`` has the prototype of the standard's DoStep (FMI 2.0's or 3.0's), so the
Python loops call it and the C loop calls it through a callback, as they call a co-simulation
FMU's.  From t to t + h it:

- ends the event mode the FMU was left in (after initialization; after a communication point
  whose inputs the master sets: a changed input is a discontinuity, and a discrete input may be
  set in event mode only) by the event iteration, then enters continuous-time mode and (re)starts
  the solver;
- integrates towards t + h, stopping at the FMU's next time event (nextEventTime) and at a state
  event (an event indicator changing sign, located by the solver); after each solver return it
  calls CompletedIntegratorStep where the FMU needs it, which may ask for event mode (a step event);
- at an event: enters event mode and iterates the discrete states (NewDiscreteStates in FMI 2.0,
  UpdateDiscreteStates in 3.0) until no update is needed, reads the next time event, and restarts
  the solver (the states and their nominals may have changed);
- a request to terminate (from the iteration or CompletedIntegratorStep) ends the run at that
  time, as a co-simulation FMU's fmi2Discard with fmi2Terminated (FMI 3.0: terminateSimulation)
  ends it, with a last row there.

The inputs the master set at t hold through the step (a zero-order hold, as a co-simulation
FMU holds them).  A failure (an FMU call, a derivative that is not finite, the solver unable to
proceed) is kept as the FMUError naming the call and the time, and the step returns fmi2Error,
which the loops raise as that error.
"""
from __future__ import annotations

import ctypes
import math

from .errors import FMUError
from .status import Status

EVENT_ITERATIONS = 1000  # updates of the discrete states at one event before the FMU is said not to converge


def close(a: float, b: float) -> bool:
    """Two times are one: FMPy's test (math.isclose, relative 1e-9), so events fall where FMPy puts them."""
    return math.isclose(a, b)


VECTOR = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t]  # (component, values[], count), in both standards


class Continuous:
    """The FMU's continuous part, as a solver reads and writes it: ``nx`` states, ``nz`` event
    indicators, through the FMU's own C functions (their prototypes are the same in FMI 2.0 and
    3.0), each failure an FMUError naming the call: a raw call costs less than half of FMPy's wrapper."""

    def __init__(self, comp):
        self.comp, self.instance = comp, comp.instance
        md = comp.md
        self.nx, self.nz = int(md.numberOfContinuousStates or 0), int(md.numberOfEventIndicators or 0)
        self.names = [d.variable.name for d in md.derivatives]
        self.z = (ctypes.c_double * max(1, self.nz))()
        self.pointer = None  # the instance, once there is one (start() comes after instantiation)
        self.functions = {}
        for call in ("setTime", "setContinuousStates", "getContinuousStates", "getNominalsOfContinuousStates", "getEventIndicators",
                     comp.standard.derivatives):
            name = comp.function_name(call)
            function = comp.raw_function(name)
            function.argtypes = [ctypes.c_void_p, ctypes.c_double] if call == "setTime" else VECTOR
            self.functions[call] = (function, name)

    def _call(self, call: str, *args) -> None:
        function, name = self.functions[call]
        if self.pointer is None:
            self.pointer = self.comp.pointer()
        status = function(self.pointer, *args)
        if status > Status.WARNING:
            raise self.comp.status_error(name, status)

    def set_time(self, t: float) -> None:
        self.comp.time = t
        self._call("setTime", t)

    def states(self, x) -> None:
        self._call("getContinuousStates", x, self.nx)

    def set_states(self, x) -> None:
        self._call("setContinuousStates", x, self.nx)

    def nominals(self, x) -> None:
        self._call("getNominalsOfContinuousStates", x, self.nx)

    def derivatives(self, t: float, x, dx) -> None:
        """The derivatives at ``t`` and the states ``x`` into ``dx``; one that is not finite is a fault."""
        self.set_time(t)
        self.set_states(x)
        call = self.comp.standard.derivatives
        self._call(call, dx, self.nx)
        for i in range(self.nx):
            if not math.isfinite(dx[i]):
                name = self.names[i] if i < len(self.names) else f"derivative {i + 1}"
                raise FMUError(self.instance, self.functions[call][1], t, Status.OK.label_in(self.comp.fmi_version),
                               f"but {name} = {dx[i]!r} is not finite")

    def indicators(self) -> list[float]:
        """The event indicators at the FMU's time and states."""
        if not self.nz:
            return []
        self._call("getEventIndicators", self.z, self.nz)
        return self.z[:self.nz]

    def indicators_into(self, z) -> None:
        if self.nz:
            self._call("getEventIndicators", z, self.nz)


class Integration:
    """The event loop of one model exchange component ``comp`` with ``solver``.  ``fed``: the
    master sets inputs of it at every communication point (then each point is an event)."""

    def __init__(self, comp, solver):
        self.comp, self.solver = comp, solver
        self.model = Continuous(comp)
        self.fed = False
        self.needs_completed = bool(getattr(comp.md.modelExchange, "needsCompletedIntegratorStep", False))
        self.event_mode = False  # the FMU is in event mode (after initialization, or left so for the master's inputs)
        self.started = False
        self.next_event: float | None = None  # the FMU's next time event
        self.fault: FMUError | None = None  # why the last step failed
        self.terminated_at: float | None = None  # where the FMU asked to end the run
        self.events: list[tuple[float, str]] | None = None  # given a list: (time, "time", "state" or "step") of each event handled
        # (asked for, not kept by default: a model with a time event every sample would grow it without bound)
        self.horizon = 0.0

    def initialized(self, start: float, stop: float) -> None:
        """After ExitInitializationMode (the FMU is in event mode): the initial event iteration,
        then continuous-time mode, unless the master's inputs at the first point come first."""
        self.horizon = stop - start
        self.event_mode = True
        if self._update(start):
            raise FMUError(self.comp.instance, self.comp.function_name(self.comp.standard.update), start, Status.OK.label_in(self.comp.fmi_version),
                           "but it asked to terminate in its initial event iteration")
        if not self.fed:
            self._continuous(start)

    def _update(self, t: float) -> bool:
        """The event iteration at ``t`` (the FMU in event mode); True when the FMU asks to terminate."""
        comp = self.comp
        for _ in range(EVENT_ITERATIONS):
            needed, terminate, _nominals, _values, defined, next_time = comp.call(comp.standard.update)
            if terminate:
                return True
            if not needed:
                self.next_event = next_time if defined else None
                return False
        raise FMUError(comp.instance, comp.function_name(comp.standard.update), t, Status.OK.label_in(comp.fmi_version),
                       f"but its discrete states still need an update after {EVENT_ITERATIONS} iterations (the event iteration does not converge)")

    def _continuous(self, t: float) -> None:
        """Continuous-time mode at ``t``, the solver started or restarted there."""
        self.comp.call("enterContinuousTimeMode")
        self.event_mode = False
        if self.started:
            self.solver.reset(t)
        else:
            self.solver.start(self.model, t, self.horizon)
            self.started = True

    def do_step(self, component, now, size, no_set_prior, *outputs) -> int:
        """DoStep's stand-in (its C arguments, as ctypes objects or numbers): from ``now`` to
        ``now + size``; the standard's status."""
        t = getattr(now, "value", now)
        try:
            return self._step(t, t + getattr(size, "value", size))
        except FMUError as exc:
            self.fault = exc
        except Exception as exc:
            self.fault = FMUError(self.comp.instance, "the integration", self.comp.time, type(exc).__name__, str(exc))
        return Status.ERROR

    def _step(self, t: float, end: float) -> int:
        comp, solver = self.comp, self.solver
        if self.event_mode:
            if self._update(t):
                return self._terminate(t)
            self._continuous(t)
        time, immediate = t, 0
        while time < end and not close(time, end):
            due = self.next_event
            if due is not None and (due <= time or close(due, time)):  # a time event now (at the start time, say): no integration first
                immediate += 1
                if immediate > EVENT_ITERATIONS:
                    raise FMUError(comp.instance, comp.function_name(comp.standard.update), time, Status.OK.label_in(comp.fmi_version),
                                   f"but its next time event is still {due!r} s, not after t = {time!r} s, after {EVENT_ITERATIONS} "
                                   "events there")
                state_event, time_event, step_event = False, True, False
            else:
                immediate = 0
                target = due if due is not None and due < end and not close(due, end) else end
                time, state_event = solver.advance(time, target)
                time_event = due is not None and close(time, due)
                step_event = False
                if self.needs_completed:
                    step_event, terminate = comp.call("completedIntegratorStep", True)
                    if terminate:
                        return self._terminate(time)
            if state_event or time_event or step_event:
                if self.events is not None:
                    self.events.append((time, "state" if state_event else "time" if time_event else "step"))
                comp.call("enterEventMode")
                if self._update(time):
                    return self._terminate(time)
                self._continuous(time)
        if self.fed:  # the master's inputs at the next point come in event mode
            comp.call("enterEventMode")
            self.event_mode = True
        return Status.OK

    def _terminate(self, t: float) -> int:
        """The FMU asked to end the run at ``t``: fmi2Discard with fmi2Terminated, or fmi3OK with terminateSimulation."""
        self.terminated_at = t
        return self.comp.standard.ending(self.comp.step_outputs, t)

    def close(self) -> None:
        close_solver = getattr(self.solver, "close", None)
        if close_solver is not None:
            close_solver()
