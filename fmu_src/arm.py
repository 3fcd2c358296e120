"""Rigid-body dynamics of the two-link planar arm (paper Section 5, Table 1).

    M(q) qddot + C(q, qdot) qdot + G(q) = tau + tau_d

with q = (q1, q2) in rad, qdot in rad/s, tau in N m, masses in kg, lengths in m,
inertias in kg m^2 and g in m/s^2.  Everything is written on plain floats: the
matrices are 2x2 and numpy's per-call overhead would dominate the arithmetic.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .fields import NONNEGATIVE, POSITIVE, Parameters, parameter

Vec2 = tuple[float, float]
Mat2 = tuple[tuple[float, float], tuple[float, float]]


@dataclass(frozen=True)
class ArmParams(Parameters):
    """Physical parameters of the arm; the defaults are the paper's true values."""

    m1: float = parameter(0.5, "mass of link 1", "kg", POSITIVE)
    m2: float = parameter(1.5, "mass of link 2 without payload", "kg", POSITIVE)
    l1: float = parameter(1.0, "length of link 1", "m", POSITIVE)
    l2: float = parameter(0.8, "length of link 2", "m", POSITIVE)
    J1: float = parameter(5.0, "inertia of link 1", "kg.m2", POSITIVE)
    J2: float = parameter(5.0, "inertia of link 2", "kg.m2", POSITIVE)
    g: float = parameter(9.81, "gravitational acceleration", "m/s2", NONNEGATIVE)

    def with_payload(self, payload_mass: float) -> ArmParams:
        """The arm carrying ``payload_mass`` kg lumped into link 2."""
        return replace(self, m2=self.m2 + payload_mass)


NOMINAL = ArmParams(m1=0.4, m2=1.2)
"""The model the controllers know (paper Section 5: m1_hat = 0.4 kg, m2_hat = 1.2 kg)."""


class Coefficients:
    """The lumped coefficients f1..f6 of the paper's M, C and G (a plain class: the FMUs import
    this module at instantiation, and a frozen dataclass takes half a millisecond to create)."""

    __slots__ = ("f1", "f2", "f3", "f4", "f5", "f6")

    def __init__(self, f1: float, f2: float, f3: float, f4: float, f5: float, f6: float):
        self.f1, self.f2, self.f3, self.f4, self.f5, self.f6 = f1, f2, f3, f4, f5, f6

    def __eq__(self, other) -> bool:
        return isinstance(other, Coefficients) and all(getattr(self, k) == getattr(other, k) for k in self.__slots__)

    def __repr__(self) -> str:
        return "Coefficients(" + ", ".join(f"{k}={getattr(self, k)!r}" for k in self.__slots__) + ")"

    @classmethod
    def of(cls, p: ArmParams) -> Coefficients:
        f3 = p.m2 * p.l2**2
        return cls(
            f1=(p.m1 + p.m2) * p.l1**2 + p.m2 * p.l2**2 + p.J1,
            f2=p.m2 * p.l1 * p.l2,
            f3=f3,
            f4=f3 + p.J2,
            f5=(p.m1 + p.m2) * p.l1 * p.g,
            f6=p.m2 * p.l2 * p.g,
        )


def mass_matrix(c: Coefficients, q: Vec2) -> Mat2:
    """M(q) = [[f1 + 2 f2 cos q2, f3 + f2 cos q2], [f3 + f2 cos q2, f4]]."""
    c2 = math.cos(q[1])
    m12 = c.f3 + c.f2 * c2
    return ((c.f1 + 2.0 * c.f2 * c2, m12), (m12, c.f4))


def coriolis_matrix(c: Coefficients, q: Vec2, qdot: Vec2) -> Mat2:
    """C(q, qdot) = [[-h qdot2, -h (qdot1 + qdot2)], [h qdot1, 0]] with h = f2 sin q2."""
    h = c.f2 * math.sin(q[1])
    return ((-h * qdot[1], -h * (qdot[0] + qdot[1])), (h * qdot[0], 0.0))


def coriolis_torque(c: Coefficients, q: Vec2, qdot: Vec2) -> Vec2:
    """C(q, qdot) qdot, expanded."""
    h = c.f2 * math.sin(q[1])
    return (-h * qdot[1] * (2.0 * qdot[0] + qdot[1]), h * qdot[0] * qdot[0])


def gravity(c: Coefficients, q: Vec2) -> Vec2:
    """G(q) = [f5 cos q1 + f6 cos(q1 + q2), f6 cos(q1 + q2)]."""
    g12 = c.f6 * math.cos(q[0] + q[1])
    return (c.f5 * math.cos(q[0]) + g12, g12)


def potential_energy(c: Coefficients, q: Vec2) -> float:
    """P(q) = f5 sin q1 + f6 sin(q1 + q2), so that G = dP/dq."""
    return c.f5 * math.sin(q[0]) + c.f6 * math.sin(q[0] + q[1])


def total_energy(c: Coefficients, q: Vec2, qdot: Vec2) -> float:
    """0.5 qdot' M qdot + P(q)."""
    (a, b), (_, d) = mass_matrix(c, q)
    kinetic = 0.5 * (a * qdot[0] ** 2 + 2.0 * b * qdot[0] * qdot[1] + d * qdot[1] ** 2)
    return kinetic + potential_energy(c, q)


def inverse_dynamics(c: Coefficients, q: Vec2, qdot: Vec2, qddot: Vec2) -> Vec2:
    """tau = M qddot + C qdot + G (the torque that produces ``qddot``)."""
    (a, b), (_, d) = mass_matrix(c, q)
    cq = coriolis_torque(c, q, qdot)
    gq = gravity(c, q)
    return (
        a * qddot[0] + b * qddot[1] + cq[0] + gq[0],
        b * qddot[0] + d * qddot[1] + cq[1] + gq[1],
    )


def forward_dynamics(c: Coefficients, q: Vec2, qdot: Vec2, tau: Vec2) -> Vec2:
    """qddot = M^-1 (tau - C qdot - G), with the 2x2 inverse written out."""
    c2 = math.cos(q[1])
    s2 = math.sin(q[1])
    a = c.f1 + 2.0 * c.f2 * c2
    b = c.f3 + c.f2 * c2
    d = c.f4
    h = c.f2 * s2
    g12 = c.f6 * math.cos(q[0] + q[1])
    r1 = tau[0] + h * qdot[1] * (2.0 * qdot[0] + qdot[1]) - c.f5 * math.cos(q[0]) - g12
    r2 = tau[1] - h * qdot[0] * qdot[0] - g12
    det = a * d - b * b
    return ((d * r1 - b * r2) / det, (a * r2 - b * r1) / det)
