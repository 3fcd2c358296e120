"""TwoLinkArm: the paper's two-link planar arm as an FMI 2.0 co-simulation slave, and as a model
exchange one: its host's solver integrates q and qdot (the outputs are the states), the
disturbance is evaluated at the time the host sets, and the payload's pick-up is a time event
(the arm's coefficients change at the event, not within a solver's step).

Inputs tau[1], tau[2] (N.m, saturated at tau_max inside, as an actuator does); outputs q[i]
(rad) and qdot[i] (rad/s).  Over each communication step the input torque is held and the
state is integrated with ``substeps`` RK4 steps; the disturbance and the payload pick-up are
functions of time inside the step.  The outputs are the state at the communication point and
depend on no input at the same instant (ModelStructure declares dependencies="").
"""
from __future__ import annotations

import math

from fmu_glue.exchange import ModelExchange
from fmu_glue.slave import SlaveError
from fmu_src import checks, fields
from fmu_src.plant import Plant, PlantParams

INITIAL_STATE = ("q0[1]", "q0[2]", "qdot0[1]", "qdot0[2]")  # what q[1], q[2], qdot[1], qdot[2] start from


class TwoLinkArm(ModelExchange):
    description = "Two-link planar arm of Liang et al. (2022), Section 5, with disturbance, payload and saturation"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for variable in fields.variables(PlantParams()):
            self.parameter_of(variable)
        for i in (1, 2):
            self.input(f"tau[{i}]", 0.0, f"commanded torque of joint {i}", "N.m")
        for (name, unit, text), start in zip(
            (("q[1]", "rad", "angle of joint 1"), ("q[2]", "rad", "angle of joint 2"),
             ("qdot[1]", "rad/s", "velocity of joint 1"), ("qdot[2]", "rad/s", "velocity of joint 2")), INITIAL_STATE
        ):
            self.output(name, None, text, unit, initial_depends_on=(start,))  # written by _publish
        for i in (1, 2):
            self.continuous_state(f"q[{i}]", f"angular velocity of joint {i} (the derivative of q[{i}])", "rad/s", (f"qdot[{i}]",))
        for i in (1, 2):
            self.continuous_state(f"qdot[{i}]", f"angular acceleration of joint {i} (the derivative of qdot[{i}])", "rad/s2",
                                  ("q[1]", "q[2]", "qdot[1]", "qdot[2]", "tau[1]", "tau[2]"))
        self._plant = None
        self._x = (0.0, 0.0, 0.0, 0.0)
        self._payload = False  # model exchange: the payload's on (the pick-up's event handled)
        self._tau = tuple(self._inputs[f"tau[{i}]"] for i in (1, 2))
        self._out = tuple(vr for vr, _ in self._outputs)

    def _refresh(self) -> None:
        """q and qdot; in initialization mode (importers such as libcosim read outputs there)
        they are the initial values given by the parameters."""
        if self.initializing:
            self._publish(tuple(self.values[name] for name in INITIAL_STATE))
        else:
            self._publish(self._x)

    def _publish(self, x) -> None:
        reals, (a, b, c, d) = self.reals, self._out
        reals[a], reals[b], reals[c], reals[d] = x
        self.stale[0] = 0

    def _params(self) -> PlantParams:
        return fields.build(PlantParams, self.values)

    def _initialize(self):
        try:
            params = self._params()
            self._plant = Plant(params)
        except checks.ParameterError as exc:
            raise SlaveError(str(exc)) from None
        self._x = params.initial_state

    def _step(self, current_time: float, step_size: float) -> None:
        reals, (i, j) = self.reals, self._tau
        try:
            x = self._plant.step(self._x, current_time, step_size, (reals[i], reals[j]))
        except (ValueError, OverflowError, ZeroDivisionError):  # math.cos(inf) and the like: the state ran away
            x = (math.nan,) * 4
        total = x[0] + x[1] + x[2] + x[3]  # inf or nan when any is (exact check only then): the hot path
        if total - total != 0.0 and not all(map(math.isfinite, x)):
            raise SlaveError(f"at t = {current_time:.9g} s: the state became non-finite {x!r} over a step of {step_size!r} s")
        self._x = x
        reals, (a, b, c, d) = self.reals, self._out  # _publish, written out: the hot path
        reals[a], reals[b], reals[c], reals[d] = x
        self.stale[0] = 0

    # -- model exchange ---------------------------------------------------------------------
    def _continuous_states(self) -> list[float]:
        return list(self._x)

    def _set_continuous_states(self, values: list[float]) -> None:
        if len(values) != 4 or not all(map(math.isfinite, values)):
            raise SlaveError(f"continuous states {values!r} violate the rule: four finite numbers (q[1], q[2], qdot[1], qdot[2])")
        self._x = tuple(values)
        self._publish(self._x)

    def _state_derivatives(self, time: float) -> list[float]:
        reals, (i, j) = self.reals, self._tau
        return list(self._plant.derivative(time, self._x, (reals[i], reals[j]), self._payload))

    def _next_event(self, time: float) -> tuple[float | None, bool]:
        """The pick-up: the payload is on from payload_time; before it, that is the next time event.
        At the pick-up the accelerations jump (the mass matrix changes), so the event says the
        states changed: their values do not, but a host then restarts its integrator instead of
        stepping on with a history from before the jump (fmusim's CVODE does only then: without
        it, qdot[1] is 4.5e-4 rad/s off a millisecond after the pick-up, measured)."""
        picked = self._plant.params.payload_time
        was, self._payload = self._payload, time >= picked - 1e-12 * max(1.0, abs(picked))
        return (None if self._payload else picked), self._payload != was

    def _internal_state(self) -> dict:
        return {"x": list(self._x), "payload": self._payload, "time": self.time}

    def _restore_internal(self, state: dict) -> None:
        self._x = tuple(state["x"])
        self._payload, self.time = state["payload"], state["time"]
        if self._plant is None:
            self._plant = Plant(self._params())
