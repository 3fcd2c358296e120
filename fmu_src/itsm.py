"""ITSM: the integral terminal sliding-mode law the paper compares with (Section 5.2, Table 2).

    w      = K1 sig(e, a) + K2 sig(edot, beta),  beta = 2a / (a + 1)
    s      = edot + integral_0^t w dt
    tau_eq = M0(q) (qddot_ref - w) + C0(q, qdot) qdot + G0(q)
    tau_sw = -(s / (||s|| + smoothing)) (k0 + a0 + a2 ||qdot||^2 + d ||tau_eq||) / (1 - d)
    tau    = tau_eq + tau_sw

With ``smoothing = 0`` this is the law as printed, whose unit vector s/||s|| is
discontinuous at s = 0 and chatters; the paper shows no chattering, so it was
presumably smoothed.  The default boundary of 0.01 (units of s, rad/s) is our choice: the
smallest we tried that removes the chatter (torque total variation from about 24000 to
about 60 N m/s) while it moves IAE and ITAE by less than 0.05 %.
"""
from __future__ import annotations

from dataclasses import dataclass

from . import checks
from .arm import Vec2, inverse_dynamics
from .control import ControlLaw, LawOutput, norm, sig
from .trajectory import Reference


@dataclass(frozen=True)
class ITSMParams:
    a: float = 0.5
    K1: Vec2 = (9.0, 10.0)
    K2: Vec2 = (6.0, 7.0)
    k0: float = 1.0
    a0: float = 12.0
    a2: float = 2.8
    d: float = 0.3793
    smoothing: float = 0.01

    @property
    def beta(self) -> float:
        return 2.0 * self.a / (self.a + 1.0)

    def validate(self) -> None:
        checks.open_interval("a", self.a, 0.0, 1.0)
        checks.per_joint(checks.positive, "K1", self.K1)
        checks.per_joint(checks.positive, "K2", self.K2)
        checks.nonnegative("k0", self.k0)
        checks.nonnegative("a0", self.a0)
        checks.nonnegative("a2", self.a2)
        checks.open_interval("d", self.d, 0.0, 1.0)
        checks.nonnegative("smoothing", self.smoothing)


class ITSM(ControlLaw):
    """State: (integral[1], integral[2]), the integral of w."""

    name = "ITSM"
    state_names = ("integral[1]", "integral[2]")

    def initial_state(self) -> tuple:
        return (0.0, 0.0)

    def evaluate(self, state: tuple, q: Vec2, qdot: Vec2, ref: Reference) -> LawOutput:
        p = self.params
        beta = p.beta
        e = (q[0] - ref.q[0], q[1] - ref.q[1])
        ed = (qdot[0] - ref.qdot[0], qdot[1] - ref.qdot[1])
        w = tuple(p.K1[i] * sig(e[i], p.a) + p.K2[i] * sig(ed[i], beta) for i in range(2))
        s = (ed[0] + state[0], ed[1] + state[1])
        tau_eq = inverse_dynamics(self._c0, q, qdot, (ref.qddot[0] - w[0], ref.qddot[1] - w[1]))
        magnitude = (p.k0 + p.a0 + p.a2 * (qdot[0] ** 2 + qdot[1] ** 2) + p.d * norm(tau_eq)) / (1.0 - p.d)
        denominator = norm(s) + p.smoothing
        unit = (s[0] / denominator, s[1] / denominator) if denominator > 0.0 else (0.0, 0.0)
        tau_cmd = (tau_eq[0] - unit[0] * magnitude, tau_eq[1] - unit[1] * magnitude)
        return LawOutput(self._clip_torque(tau_cmd), tau_cmd, s, e, w)
