"""The paper's reference trajectory (Section 5) and its analytic derivatives.

    q_ref(t) = [1.25 - 7/5 e^-t + 7/20 e^-4t,  1.25 + e^-t - 1/4 e^-4t]   (rad)

It starts at rest: q_ref(0) = (0.2, 2.0), qdot_ref(0) = (0, 0).
"""
from __future__ import annotations

import math
from typing import NamedTuple

from .arm import Vec2


class Reference(NamedTuple):
    """Desired position (rad), velocity (rad/s) and acceleration (rad/s^2)."""

    q: Vec2
    qdot: Vec2
    qddot: Vec2


def paper_reference(t: float) -> Reference:
    """q_ref, qdot_ref and qddot_ref at time t (s)."""
    a = math.exp(-t)
    b = math.exp(-4.0 * t)
    return Reference(
        q=(1.25 - 1.4 * a + 0.35 * b, 1.25 + a - 0.25 * b),
        qdot=(1.4 * a - 1.4 * b, -a + b),
        qddot=(-1.4 * a + 5.6 * b, a - 4.0 * b),
    )
