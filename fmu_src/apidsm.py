"""APIDSM: the paper's adaptive chattering-free PID sliding-mode controller (Sections 3, 5.1).

    phi(e)  = |e|^alpha atan(e)
    s       = edot + k1 e + k2 integral_0^t phi(e) dt                        (6)
    N(s, y) = eps + (1 + 1/|y| - eps) exp(-delta |s|),  y = q_i            (10)
    R(s)    = k3 |s| asinh(b s) / N(s, y),  b = k2 / k1
    d_hat   = a0_hat + a1_hat ||q|| + a2_hat ||qdot||^2                     (22)
    v       = qddot_ref - k1 edot - k2 phi(e) - R(s) - d_hat sat(s)         (25), Remark 6
    tau     = M0(q) v + C0(q, qdot) qdot + G0(q)
    a_hat'  = ||s|| (1, ||q||, ||qdot||^2)  while ||s|| >= eps, else 0       (28), Remark 5

On the nominal model this gives sdot = -R(s) - d_hat sat(s).  The integral starts at 0.
|y| is floored at ``y_min`` so that N stays finite when a joint angle passes through 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .arm import Vec2
from .control import ControlLaw, LawOutput, boundary_layer, norm
from .fields import COEFFICIENTS, JOINTS, NONNEGATIVE, POSITIVE, Parameters, State, between, parameter, state_names
from .trajectory import Reference


@dataclass(frozen=True)
class APIDSMParams(Parameters):
    """Gains of Section 5.1 (per joint where the paper gives two values)."""

    k1: Vec2 = parameter((12.0, 12.0), "proportional gain of the sliding surface s = edot + k1 e + k2 int(phi(e))", "1/s",
                         POSITIVE, entries=JOINTS)
    k2: Vec2 = parameter((25.0, 15.0), "integral terminal gain of the sliding surface", "1/s2", POSITIVE, entries=JOINTS)
    alpha: float = parameter(4.0, "exponent of phi(e) = |e|^alpha atan(e)", domain=NONNEGATIVE)
    k3: Vec2 = parameter((15.0, 10.0), "gain of the reaching law R(s) = k3 |s| asinh(b s) / N(s, y)", domain=POSITIVE,
                         entries=JOINTS)
    eps: float = parameter(0.1, "floor of the variable gain N and dead zone of the adaptation (||s|| < eps)",
                           domain=between(0.0, 1.0))
    delta: float = parameter(12.0, "decay rate of the variable gain N in |s|", domain=POSITIVE)
    zeta: float = parameter(0.2, "boundary layer of sat(s)", domain=POSITIVE)
    a_hat0: tuple[float, float, float] = parameter(
        (10.0, 5.0, 0.0), "initial adaptive estimate a_hat of d_hat = a0 + a1 ||q|| + a2 ||qdot||^2", domain=NONNEGATIVE,
        entries=COEFFICIENTS)
    y_min: float = parameter(1e-6, "floor of |q_i| in 1/|y| of the variable gain", "rad", POSITIVE)


class APIDSM(ControlLaw):
    """State: (integral[1], integral[2], a_hat[0], a_hat[1], a_hat[2])."""

    name = "APIDSM"
    states = (State("integral", JOINTS, None, "integral of phi(e) in the sliding surface"),
              State("a_hat", COEFFICIENTS, None, "adaptive estimate a_hat of the disturbance bound"))
    state_names = state_names(states)

    def initial_state(self) -> tuple:
        return (0.0, 0.0) + tuple(self.params.a_hat0)

    def evaluate(self, state: tuple, q: Vec2, qdot: Vec2, ref: Reference) -> LawOutput:
        p = self.params
        integral = state[0:2]
        a0, a1, a2 = state[2:5]
        e = (q[0] - ref.q[0], q[1] - ref.q[1])
        ed = (qdot[0] - ref.qdot[0], qdot[1] - ref.qdot[1])
        phi = tuple(abs(ei) ** p.alpha * math.atan(ei) for ei in e)
        s = tuple(ed[i] + p.k1[i] * e[i] + p.k2[i] * integral[i] for i in range(2))
        q_norm = norm(q)
        qd_sq = qdot[0] ** 2 + qdot[1] ** 2
        d_hat = a0 + a1 * q_norm + a2 * qd_sq
        v = []
        for i in range(2):
            gain = p.eps + (1.0 + 1.0 / max(abs(q[i]), p.y_min) - p.eps) * math.exp(-p.delta * abs(s[i]))
            reach = p.k3[i] * abs(s[i]) * math.asinh(p.k2[i] / p.k1[i] * s[i]) / gain
            v.append(ref.qddot[i] - p.k1[i] * ed[i] - p.k2[i] * phi[i] - reach - d_hat * boundary_layer(s[i], p.zeta))
        tau, tau_cmd = self._torque(q, qdot, (v[0], v[1]))
        s_norm = norm(s)
        if s_norm >= p.eps:
            a_rate = (s_norm, s_norm * q_norm, s_norm * qd_sq)
        else:
            a_rate = (0.0, 0.0, 0.0)
        return LawOutput(tau, tau_cmd, s, e, phi + a_rate)
