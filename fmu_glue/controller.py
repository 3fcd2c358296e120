"""The FMI glue every controller slave shares; a law's slave names its law.  The parameters, the
law's states and their units and descriptions come from the law's own fields (fmu_src.fields).

Sampled-data semantics: at a communication point t_k the controller reads q, qdot (and the
reference, when external) and its torque tau_k for the coming step is available at once
(direct feedthrough: tau depends on the inputs at the same instant).  fmi2DoStep(t_k, h) then
advances the internal states (integrals, adaptive estimates) over the step:
z_k+1 = z_k + h * rate(z_k, inputs_k, t_k).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from fmu_src import checks, fields
from fmu_src.actuator import TAU_MAX
from fmu_src.arm import NOMINAL, ArmParams
from fmu_src.control import advance
from fmu_src.trajectory import Reference, paper_reference

from .slave import Slave, SlaveError

NOMINAL_PREFIX, NOMINAL_QUALIFIER = "nominal.", "nominal model the controller assumes"


@dataclass(frozen=True)
class Settings(fields.Parameters):
    """What every controller FMU has beside its law's gains and nominal model."""

    tau_max: float = fields.parameter(TAU_MAX, "torque limit: the output tau is clipped to [-tau_max, tau_max]", "N.m",
                                      fields.POSITIVE)
    external_reference: bool = fields.parameter(
        False, "false: track the paper's q_ref(t); true: track the q_ref, qdot_ref, qddot_ref inputs", domain=fields.FLAG)

MEASURED = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")
REFERENCE = ("q_ref[1]", "q_ref[2]", "qdot_ref[1]", "qdot_ref[2]", "qddot_ref[1]", "qddot_ref[2]")
ALL_INPUTS = MEASURED + REFERENCE


class ControllerSlave(Slave):
    """Subclasses set ``law_class`` and ``params_class``."""

    law_class = None
    params_class = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for variable in (fields.variables(self.params_class()) + fields.variables(NOMINAL, NOMINAL_PREFIX, NOMINAL_QUALIFIER)
                         + fields.variables(Settings())):
            self.parameter_of(variable)
        start = paper_reference(0.0)
        for i in (1, 2):
            self.input(f"q[{i}]", (0.5, 1.5)[i - 1], f"measured angle of joint {i}", "rad")
        for i in (1, 2):
            self.input(f"qdot[{i}]", 0.0, f"measured velocity of joint {i}", "rad/s")
        for label, values, unit in (("q_ref", start.q, "rad"), ("qdot_ref", start.qdot, "rad/s"), ("qddot_ref", start.qddot, "rad/s2")):
            for i in (1, 2):
                self.input(f"{label}[{i}]", values[i - 1], f"reference {label} of joint {i} (used when external_reference)", unit)
        # computed all at once by _refresh, in this order: tau, s, e, the law's states
        for i in (1, 2):
            self.output(f"tau[{i}]", None, f"applied (saturated) torque of joint {i}, held over the coming step", "N.m", ALL_INPUTS)
        for i in (1, 2):
            self.output(f"s[{i}]", None, f"sliding variable of joint {i}", None, ALL_INPUTS)
        for i in (1, 2):
            self.output(f"e[{i}]", None, f"tracking error q - q_ref of joint {i}", "rad", (f"q[{i}]", f"q_ref[{i}]"))
        for state in self.law_class.states:
            for name, text in zip(state.names, state.descriptions()):
                self.output(name, None, text, state.unit)
        self._law = None
        self._z = ()
        self._start = 0.0
        self._time = 0.0
        self._clock = (0, None)
        self._cached = None
        self._measured = tuple(self._inputs[name] for name in MEASURED)
        first, last = self._outputs[0][0], self._outputs[-1][0]
        assert [vr for vr, _ in self._outputs] == list(range(first, last + 1)), "the outputs are declared in one run"
        self._pack, self._offset = struct.Struct(f"{last + 1 - first}d").pack_into, first * 8  # the outputs' bytes in reals
        self._reference_at = paper_reference

    def _setup(self, start_time):
        self._start = start_time
        self._time = start_time
        self._clock = (0, None)
        self._cached = None

    def _next_time(self, current_time: float, step_size: float) -> float:
        """The next communication point, as t0 + k*h from a step counter while the step size
        is constant (so it equals the master's t0 + k*h to the bit), else current_time + h."""
        count, h = self._clock
        if h is None or (step_size == h and current_time == self._time):
            self._clock = (count + 1, step_size)
            return self._start + (count + 1) * step_size
        self._clock = (0, None)
        self._start = current_time + step_size
        return self._start

    def _build_law(self):
        v = self.values
        try:
            params = fields.build(self.params_class, v)
            nominal = fields.build(ArmParams, v, NOMINAL_PREFIX)
            return self.law_class(params, nominal=nominal, tau_max=v["tau_max"])
        except checks.ParameterError as exc:
            raise SlaveError(str(exc)) from None

    def _initialize(self):
        self._law = self._build_law()
        self._z = self._law.initial_state()
        self._bind_reference()

    def _reference_source(self):
        """The reference function external_reference chooses: the inputs, or the paper's q_ref(t)."""
        return self._inputs_reference if self.values["external_reference"] else paper_reference

    def _bind_reference(self) -> None:
        """The hot path's reference, chosen once: external_reference is fixed from initialization on."""
        self._reference_at = self._reference_source()

    def _inputs_reference(self, t: float) -> Reference:
        v = self.value
        return Reference(q=(v("q_ref[1]"), v("q_ref[2]")), qdot=(v("qdot_ref[1]"), v("qdot_ref[2]")),
                         qddot=(v("qddot_ref[1]"), v("qddot_ref[2]")))

    def _refresh(self) -> None:
        """One evaluation of the law for every output; in initialization mode the outputs follow
        the current parameters (the law built from them, at its initial state)."""
        reals, (q1, q2, qd1, qd2) = self.reals, self._measured
        q, qdot = (reals[q1], reals[q2]), (reals[qd1], reals[qd2])
        if self.initializing:
            law = self._build_law()
            z, reference = law.initial_state(), self._reference_source()(self._time)
        else:
            law, z, reference = self._law, self._z, self._reference_at(self._time)
        try:
            out = law.evaluate(z, q, qdot, reference)
        except (ValueError, OverflowError, ZeroDivisionError) as exc:  # an input or parameter beyond any meaningful range
            raise SlaveError(f"at t = {self._time:.9g} s: the control law cannot be evaluated for q = {q!r}, qdot = {qdot!r} "
                             f"({type(exc).__name__}: {exc})") from None
        values = (*out.tau, *out.s, *out.e, *z)
        total = sum(values)  # inf or nan when any is (the exact check only then): the hot path
        if total - total != 0.0 and not all(map(math.isfinite, values)):
            raise SlaveError(f"at t = {self._time:.9g} s: the control law gave non-finite outputs {values!r} for "
                             f"q = {q!r}, qdot = {qdot!r}: a parameter or input lies far outside any physical range")
        self._pack(reals, self._offset, *values)
        self._cached = out
        self.stale[0] = 0

    def _step(self, current_time: float, step_size: float) -> None:
        if current_time != self._time:
            self._time = current_time
            self.stale[0] = 1
        if self.stale[0]:
            self._refresh()
        self._z = advance(self._z, self._cached.rate, step_size)
        self._time = self._next_time(current_time, step_size)
        self.stale[0] = 1

    def _internal_state(self) -> dict:
        return {"z": list(self._z), "time": self._time, "start": self._start, "clock": list(self._clock)}

    def _restore_internal(self, state: dict) -> None:
        self._z = tuple(state["z"])
        self._time = state["time"]
        self._start = state["start"]
        self._clock = tuple(state["clock"])
        if self._law is None:  # restored into an instance that was never initialized
            self._law = self._build_law()
        self._bind_reference()

