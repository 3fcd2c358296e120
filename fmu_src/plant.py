"""The paper's plant: the two-link arm with disturbance, payload pick-up and actuator saturation.

    M(q) qddot + C(q, qdot) qdot + G(q) = sat(tau) + tau_d(t)
    tau_d(t) = [2 sin t + 0.5 sin(200 pi t + phase), cos 2t + 0.5 sin(200 pi t + phase)]   (N m; phase 0 in the paper)
    sat(tau)_i = clip(tau_i, -tau_max, tau_max)

From ``payload_time`` on, the link-2 mass is ``m2 + payload_mass``.  The state is
x = (q1, q2, qdot1, qdot2) in rad and rad/s.  Over a communication step the input
torque is held constant and the state is integrated with RK4 sub-steps; a step that
straddles the payload time is split there, so the mass change is never smeared.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .actuator import TAU_MAX, clip_torque
from .arm import ArmParams, Coefficients, Vec2, forward_dynamics
from .fields import FLAG, JOINTS, NONNEGATIVE, POSITIVE, Parameters, group, parameter, whole
from .integrators import integrate

TWO_HUNDRED_PI = 200.0 * math.pi
DEFAULT_SUBSTEPS = 2
MAX_SUBSTEPS = 10_000  # 0.1 us sub-steps at the paper's 1 ms: beyond it only the run time grows
"""RK4 sub-steps per 1 ms communication step, chosen by accuracy per cost (benchmarks/bench_cosim.py, README)."""


def disturbance(t: float, gain: float = 1.0, phase: float = 0.0) -> Vec2:
    """tau_d(t) of the paper (Section 5), scaled by ``gain``; ``phase`` (rad) shifts its 100 Hz
    component against the sampling grid (the paper's reading: 0)."""
    fast = 0.5 * math.sin(TWO_HUNDRED_PI * t + phase)
    return (gain * (2.0 * math.sin(t) + fast), gain * (math.cos(2.0 * t) + fast))


@dataclass(frozen=True)
class PlantParams(Parameters):
    """Everything physical about the simulated arm; defaults are the paper's scenario."""

    arm: ArmParams = group(ArmParams, "true plant", inline=True)
    payload_mass: float = parameter(2.0, "payload added to link 2 from payload_time on", "kg", NONNEGATIVE)
    payload_time: float = parameter(2.0, "time at which the payload is picked up", "s")
    disturbance: bool = parameter(
        True, "true: add tau_d(t) = [2 sin t + 0.5 sin(200 pi t), cos 2t + 0.5 sin(200 pi t)]", domain=FLAG)
    disturbance_gain: float = parameter(1.0, "factor on tau_d (1 = the paper)", domain=NONNEGATIVE)
    disturbance_phase: float = parameter(0.0, "phase of tau_d's 100 Hz component, 0.5 sin(200 pi t + phase) (0 = the paper)", "rad")
    tau_max: float = parameter(TAU_MAX, "actuator limit: each input torque is clipped to [-tau_max, tau_max]", "N.m",
                               POSITIVE)
    substeps: int = parameter(DEFAULT_SUBSTEPS, "RK4 sub-steps per communication step", domain=whole(1, MAX_SUBSTEPS))
    q0: Vec2 = parameter((0.5, 1.5), "initial angle", "rad", entries=JOINTS)
    qdot0: Vec2 = parameter((0.0, 0.0), "initial velocity", "rad/s", entries=JOINTS)

    @property
    def initial_state(self) -> tuple[float, float, float, float]:
        return (self.q0[0], self.q0[1], self.qdot0[0], self.qdot0[1])


class Plant:
    """The arm's equations of motion with a held torque; stateless apart from its parameters."""

    def __init__(self, params: PlantParams):
        params.validate()
        self.params = params
        self._before = Coefficients.of(params.arm)
        self._after = Coefficients.of(params.arm.with_payload(params.payload_mass))
        self._gain = params.disturbance_gain if params.disturbance else 0.0
        self._phase = params.disturbance_phase

    def coefficients(self, t: float) -> Coefficients:
        """The arm's coefficients in force at time t (payload on from payload_time)."""
        return self._after if t >= self.params.payload_time else self._before

    def _rhs(self, coeffs: Coefficients, tau: Vec2):
        gain, phase = self._gain, self._phase

        def f(t: float, x: tuple) -> tuple:
            q = (x[0], x[1])
            qdot = (x[2], x[3])
            if gain:
                d = disturbance(t, gain, phase)
                applied = (tau[0] + d[0], tau[1] + d[1])
            else:
                applied = tau
            qdd = forward_dynamics(coeffs, q, qdot, applied)
            return (x[2], x[3], qdd[0], qdd[1])

        return f

    def derivative(self, t: float, x: tuple, tau: Vec2, payload: bool | None = None) -> tuple:
        """x' at time t for the commanded torque ``tau`` (saturated here, as the actuator does);
        ``payload``: whether the payload is on (None: as the time says, from payload_time on; a
        model exchange host's solver may evaluate past the pick-up before its event is handled)."""
        applied = clip_torque(tau, self.params.tau_max)
        coeffs = self.coefficients(t) if payload is None else self._after if payload else self._before
        return self._rhs(coeffs, applied)(t, x)

    def step(self, x: tuple, t: float, h: float, tau: Vec2) -> tuple:
        """The state at t + h, starting from ``x`` at t with ``tau`` held over the step."""
        applied = clip_torque(tau, self.params.tau_max)
        n = self.params.substeps
        t_end = t + h
        tp = self.params.payload_time
        tol = 1e-12 * max(1.0, abs(t_end))
        if t + tol < tp < t_end - tol:
            first = min(n - 1, max(1, round(n * (tp - t) / h))) if n > 1 else 1
            x = integrate(self._rhs(self._before, applied), t, tp, x, first)
            return integrate(self._rhs(self._after, applied), tp, t_end, x, max(1, n - first))
        return integrate(self._rhs(self.coefficients(t + tol), applied), t, t_end, x, n)
