"""ITSM: the integral terminal sliding-mode law the paper compares with (Section 5.2, Table 2).

    w      = K1 sig(e, a) + K2 sig(edot, beta),  beta = 2a / (a + 1)
    s      = edot + integral_0^t w dt
    tau_eq = M0(q) (qddot_ref - w) + C0(q, qdot) qdot + G0(q)
    tau_sw = -(s / (||s|| + smoothing)) (k0 + a0 + a2 ||qdot||^2 + d ||tau_eq||) / (1 - d)
    tau    = tau_eq + tau_sw

The printed bound reads ``d ||tau||``, the torque itself, where the derivation bounds by the
equivalent torque: ``switching_bound = 1`` takes it as printed, ``||tau||`` of the torque being
computed (tau = tau_eq + tau_sw(||tau||), solved exactly: a quadratic in ||tau||, whose positive
root is unique because d / (1 - d) < 1); the default 0 is ``||tau_eq||``.

With ``smoothing = 0`` this is the law as printed, whose unit vector s/||s|| is
discontinuous at s = 0 and chatters; the paper shows no chattering, so it was
presumably smoothed.  The default boundary of 0.01 (units of s, rad/s) is our choice: the
smallest we tried that removes the chatter (torque total variation from about 24000 to
about 60 N m/s) while it moves IAE and ITAE by less than 0.05 %.
"""
from __future__ import annotations

from dataclasses import dataclass

from .arm import Vec2, inverse_dynamics
from .control import ControlLaw, LawOutput, norm, sig
from .fields import JOINTS, NONNEGATIVE, POSITIVE, Parameters, State, between, parameter, state_names, whole
from .trajectory import Reference


@dataclass(frozen=True)
class ITSMParams(Parameters):
    a: float = parameter(0.5, "terminal exponent a; beta = 2a / (a + 1)", domain=between(0.0, 1.0))
    K1: Vec2 = parameter((9.0, 10.0), "gain on sig(e, a) in the integral of the sliding surface", domain=POSITIVE,
                         entries=JOINTS)
    K2: Vec2 = parameter((6.0, 7.0), "gain on sig(edot, beta) in the integral of the sliding surface", domain=POSITIVE,
                         entries=JOINTS)
    k0: float = parameter(1.0, "constant of the switching gain", "N.m", NONNEGATIVE)
    a0: float = parameter(12.0, "bound coefficient a0 of the switching gain", "N.m", NONNEGATIVE)
    a2: float = parameter(2.8, "bound coefficient a2 on ||qdot||^2 of the switching gain", domain=NONNEGATIVE)
    d: float = parameter(0.3793, "relative bound d on ||tau_eq|| of the switching gain", domain=between(0.0, 1.0))
    smoothing: float = parameter(0.01, "boundary of s / (||s|| + smoothing); 0 is the law as printed", "rad/s",
                                 NONNEGATIVE)
    switching_bound: int = parameter(0, "the switching gain's d-term: 0 bounds by ||tau_eq||, 1 by ||tau|| (as printed)",
                                     domain=whole(0, 1))

    @property
    def beta(self) -> float:
        return 2.0 * self.a / (self.a + 1.0)


class ITSM(ControlLaw):
    """State: (integral[1], integral[2]), the integral of w."""

    name = "ITSM"
    states = (State("integral", JOINTS, "rad/s", "integral part of the sliding surface"),)
    state_names = state_names(states)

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
        denominator = norm(s) + p.smoothing
        unit = (s[0] / denominator, s[1] / denominator) if denominator > 0.0 else (0.0, 0.0)
        constant = p.k0 + p.a0 + p.a2 * (qdot[0] ** 2 + qdot[1] ** 2)
        bound = norm(tau_eq) if p.switching_bound == 0 else torque_norm(tau_eq, unit, constant / (1.0 - p.d), p.d / (1.0 - p.d))
        magnitude = (constant + p.d * bound) / (1.0 - p.d)
        tau_cmd = (tau_eq[0] - unit[0] * magnitude, tau_eq[1] - unit[1] * magnitude)
        return LawOutput(self._clip_torque(tau_cmd), tau_cmd, s, e, w)


def torque_norm(tau_eq: Vec2, unit: Vec2, a: float, b: float) -> float:
    """r = ||tau_eq - unit (a + b r)||, for 0 <= b < 1 and ||unit|| <= 1: the positive root of
    (1 - b^2 u^2) r^2 + 2 b (p - a u^2) r - (T^2 - 2 a p + a^2 u^2) = 0, with T = ||tau_eq||,
    p = unit . tau_eq, u = ||unit|| (the right side is a contraction in r, so there is one)."""
    u2 = unit[0] ** 2 + unit[1] ** 2
    p = unit[0] * tau_eq[0] + unit[1] * tau_eq[1]
    t2 = tau_eq[0] ** 2 + tau_eq[1] ** 2
    qa, qb, qc = 1.0 - b * b * u2, 2.0 * b * (p - a * u2), -(t2 - 2.0 * a * p + a * a * u2)
    root = max(0.0, qb * qb - 4.0 * qa * qc) ** 0.5
    return (-qb + root) / (2.0 * qa)
