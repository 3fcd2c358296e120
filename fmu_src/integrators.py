"""Fixed-step explicit integrators on tuples of floats."""
from __future__ import annotations

from collections.abc import Callable, Sequence

Derivative = Callable[[float, tuple], tuple]


def rk4_step(f: Derivative, t: float, x: Sequence[float], h: float) -> tuple:
    """One classical fourth-order Runge-Kutta step of x' = f(t, x) from t to t + h."""
    h2 = 0.5 * h
    k1 = f(t, x)
    k2 = f(t + h2, tuple(xi + h2 * ki for xi, ki in zip(x, k1)))
    k3 = f(t + h2, tuple(xi + h2 * ki for xi, ki in zip(x, k2)))
    k4 = f(t + h, tuple(xi + h * ki for xi, ki in zip(x, k3)))
    h6 = h / 6.0
    return tuple(
        xi + h6 * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)
    )


def integrate(f: Derivative, t0: float, t1: float, x: Sequence[float], steps: int) -> tuple:
    """Integrate from t0 to t1 in ``steps`` equal RK4 steps; the sub-step times are
    t0 + j (t1 - t0) / steps, computed from the counter j so that they land exactly on t1."""
    span = t1 - t0
    x = tuple(x)
    for j in range(steps):
        ta = t0 + span * j / steps
        tb = t0 + span * (j + 1) / steps if j + 1 < steps else t1
        x = rk4_step(f, ta, x, tb - ta)
    return x
