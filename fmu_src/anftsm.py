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

from . import checks
from .arm import Vec2
from .control import ControlLaw, LawOutput, norm, sig, sign
from .trajectory import Reference


@dataclass(frozen=True)
class ANFTSMParams:
    a: float = 2.0
    beta: float = 5.0 / 3.0
    k1: float = 1.0
    k2: float = 1.0
    k: float = 50.0
    xi: float = 0.5
    lam: tuple[float, float, float] = (1.0, 1.0, 1.0)
    a_hat0: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def validate(self) -> None:
        checks.positive("a", self.a)
        checks.open_interval("beta", self.beta, 1.0, 2.0)
        checks.nonnegative("k1", self.k1)
        checks.positive("k2", self.k2)
        checks.positive("k", self.k)
        checks.nonnegative("xi", self.xi)
        for name, triple in (("lambda", self.lam), ("a_hat0", self.a_hat0)):
            if len(triple) != 3:
                raise checks.ParameterError(name, triple, "must have three entries")
            for i, x in enumerate(triple):
                checks.nonnegative(f"{name}[{i}]", x)


class ANFTSM(ControlLaw):
    """State: (a_hat[0], a_hat[1], a_hat[2])."""

    name = "ANFTSM"
    state_names = ("a_hat[0]", "a_hat[1]", "a_hat[2]")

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
