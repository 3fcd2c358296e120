"""The actuators both sides share: each joint's torque is limited to [-tau_max, tau_max]."""
from __future__ import annotations

from .arm import Vec2

TAU_MAX = 150.0
"""N m, the paper's actuator limit (Section 5)."""


def clip_torque(tau: Vec2, tau_max: float) -> Vec2:
    """Clip each torque to [-tau_max, tau_max]."""
    return (min(max(tau[0], -tau_max), tau_max), min(max(tau[1], -tau_max), tau_max))
