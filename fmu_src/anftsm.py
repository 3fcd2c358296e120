"""ANFTSM: the adaptive nonsingular fast terminal sliding-mode law the paper compares with
(Section 5.2, Table 2).

    s      = e + k1 sig(e, a) + k2 sig(edot, beta)
    v_eq   = qddot_ref - (1 / (beta k2)) |edot|^(2 - beta) (1 + a k1 |e|^(a - 1)) sign(edot)
    tau    = M0(q) (v_eq - k s - (d_hat + xi) sign(s)) + C0(q, qdot) qdot + G0(q)
    d_hat  = a0_hat + a1_hat ||q|| + a2_hat ||qdot||^2
    a_hat' = lambda ||s|| ||edot||^(beta - 1) (1, ||q||, ||qdot||^2)

On the nominal model sdot = -k2 beta |edot|^(beta - 1) (k s + (d_hat + xi) sign(s)).
The paper does not give a_hat(0); zeros fit its results.  sign(s) is the discontinuous
switching term of the original law, so its torque chatters at the sampling rate.
"""
from __future__ import annotations

from dataclasses import dataclass

from .arm import Vec2
from .control import ControlLaw, LawOutput, norm, sig, sign
from .fields import COEFFICIENTS, NONNEGATIVE, POSITIVE, Parameters, State, between, parameter, state_names
from .trajectory import Reference


@dataclass(frozen=True)
class ANFTSMParams(Parameters):
    a: float = parameter(2.0, "exponent a of sig(e, a) in the sliding surface", domain=POSITIVE)
    beta: float = parameter(5.0 / 3.0, "exponent beta of sig(edot, beta)", domain=between(1.0, 2.0))
    k1: float = parameter(1.0, "gain on sig(e, a) in the sliding surface", domain=NONNEGATIVE)
    k2: float = parameter(1.0, "gain on sig(edot, beta) in the sliding surface", domain=POSITIVE)
    k: float = parameter(50.0, "linear reaching gain", "1/s2", POSITIVE)
    xi: float = parameter(0.5, "margin added to the adaptive bound in the switching term", "rad/s2", NONNEGATIVE)
    lam: tuple[float, float, float] = parameter((1.0, 1.0, 1.0), "adaptation rate of a_hat", domain=NONNEGATIVE,
                                                entries=COEFFICIENTS, fmi_name="lambda")
    a_hat0: tuple[float, float, float] = parameter(
        (0.0, 0.0, 0.0), "initial adaptive estimate a_hat of d_hat = a0 + a1 ||q|| + a2 ||qdot||^2", domain=NONNEGATIVE,
        entries=COEFFICIENTS)


class ANFTSM(ControlLaw):
    """State: (a_hat[0], a_hat[1], a_hat[2])."""

    name = "ANFTSM"
    states = (State("a_hat", COEFFICIENTS, None, "adaptive estimate a_hat of the disturbance bound"),)
    state_names = state_names(states)

    def initial_state(self) -> tuple:
        return tuple(self.params.a_hat0)

    def evaluate(self, state: tuple, q: Vec2, qdot: Vec2, ref: Reference) -> LawOutput:
        p = self.params
        e = (q[0] - ref.q[0], q[1] - ref.q[1])
        ed = (qdot[0] - ref.qdot[0], qdot[1] - ref.qdot[1])
        s = tuple(e[i] + p.k1 * sig(e[i], p.a) + p.k2 * sig(ed[i], p.beta) for i in range(2))
        q_norm = norm(q)
        qd_sq = qdot[0] ** 2 + qdot[1] ** 2
        d_hat = state[0] + state[1] * q_norm + state[2] * qd_sq
        v = tuple(
            ref.qddot[i]
            - abs(ed[i]) ** (2.0 - p.beta) * (1.0 + p.a * p.k1 * abs(e[i]) ** (p.a - 1.0)) * sign(ed[i]) / (p.beta * p.k2)
            - p.k * s[i]
            - (d_hat + p.xi) * sign(s[i])
            for i in range(2)
        )
        tau, tau_cmd = self._torque(q, qdot, v)
        drive = norm(s) * norm(ed) ** (p.beta - 1.0)
        rate = (p.lam[0] * drive, p.lam[1] * drive * q_norm, p.lam[2] * drive * qd_sq)
        return LawOutput(tau, tau_cmd, s, e, rate)
