"""What every control law shares: its output record, the sampled-data update and small helpers.

A law is sampled: at a sampling instant t_k it reads q, qdot and the reference, and returns
the torque to hold until t_k+1 together with the rates of its internal states.  The states
then advance by one forward-Euler step, x_k+1 = x_k + h * rate_k, which is the discrete-time
realisation of the paper's integral and adaptive laws that a digital controller runs.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from . import checks
from .actuator import TAU_MAX, clip_torque
from .arm import NOMINAL, ArmParams, Coefficients, Vec2, inverse_dynamics
from .trajectory import Reference


class LawOutput(NamedTuple):
    """One evaluation of a control law.

    tau: applied torque after saturation (N m); tau_cmd: the law's torque before it;
    s: sliding variable per joint; e: tracking error q - q_ref (rad);
    rate: time derivative of the law's internal state, in the order of ``state_names``.
    """

    tau: Vec2
    tau_cmd: Vec2
    s: Vec2
    e: Vec2
    rate: tuple


def sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def sig(x: float, p: float) -> float:
    """sig(x, p) = |x|^p sign(x)."""
    return math.copysign(abs(x) ** p, x) if x else 0.0


def boundary_layer(x: float, zeta: float) -> float:
    """The paper's sat(x) (Remark 6): x / zeta inside the boundary layer |x| < zeta, sign(x)
    outside; not to be confused with the actuator's clip_torque."""
    return x / zeta if abs(x) < zeta else sign(x)


def norm(v: Sequence[float]) -> float:
    return math.sqrt(sum(x * x for x in v))


def advance(state: tuple, rate: tuple, h: float) -> tuple:
    """One sampling period of the internal states: x + h * rate."""
    return tuple(x + h * r for x, r in zip(state, rate))


class ControlLaw:
    """Base of the three laws: nominal model, torque limit, state bookkeeping.

    Subclasses define ``name``, ``states`` (fields.State: what each state is, its unit and its
    description), ``state_names`` (their entries, in the order of the state tuple),
    ``initial_state()`` and ``evaluate``.
    """

    name: str = ""
    states: tuple = ()
    state_names: tuple[str, ...] = ()

    def __init__(self, params, nominal: ArmParams = NOMINAL, tau_max: float = TAU_MAX):
        params.validate()
        nominal.validate(prefix="nominal.")
        checks.positive("tau_max", tau_max)
        self.params = params
        self.tau_max = tau_max
        self._c0 = Coefficients.of(nominal)

    def initial_state(self) -> tuple:
        raise NotImplementedError

    def evaluate(self, state: tuple, q: Vec2, qdot: Vec2, ref: Reference) -> LawOutput:
        raise NotImplementedError

    def _torque(self, q: Vec2, qdot: Vec2, v: Vec2) -> tuple[Vec2, Vec2]:
        """tau_cmd = M0(q) v + C0(q, qdot) qdot + G0(q), and its saturated value."""
        tau_cmd = inverse_dynamics(self._c0, q, qdot, v)
        return self._clip_torque(tau_cmd), tau_cmd

    def _clip_torque(self, tau_cmd: Vec2) -> Vec2:
        return clip_torque(tau_cmd, self.tau_max)
