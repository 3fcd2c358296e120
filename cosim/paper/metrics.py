"""Performance figures of a tracking run: IAE and ITAE (paper Table 3) and a chattering figure.

    IAE  = integral_0^T |e_i| dt,   ITAE = integral_0^T t |e_i| dt       (trapezoidal rule)
    TV   = sum_k |tau_i[k+1] - tau_i[k]| / duration, over t >= t_from   (N m / s)

The paper gives no chattering number; the total variation of the held torque per second is
ours.  It is near zero for a smooth torque and grows with every sign flip of a switching law.
"""
from __future__ import annotations

import numpy as np


def _window(time: np.ndarray, values: np.ndarray, start: float, stop: float):
    tol = 1e-9 * max(1.0, abs(stop))
    keep = (time >= start - tol) & (time <= stop + tol)
    if np.count_nonzero(keep) < 2:
        raise ValueError(f"need at least two samples in [{start:g}, {stop:g}] s, got {np.count_nonzero(keep)}")
    return time[keep], values[keep]


def iae(time, error, horizon: float) -> float:
    """Integral of |error| over [time[0], horizon]."""
    t, e = _window(np.asarray(time, float), np.abs(np.asarray(error, float)), -np.inf, horizon)
    return float(np.trapezoid(e, t))


def itae(time, error, horizon: float) -> float:
    """Integral of t |error| over [time[0], horizon]."""
    t, e = _window(np.asarray(time, float), np.abs(np.asarray(error, float)), -np.inf, horizon)
    return float(np.trapezoid(t * e, t))


def total_variation_rate(time, tau, t_from: float = 0.5) -> float:
    """Total variation of the sampled torque per second over [t_from, time[-1]]."""
    time = np.asarray(time, float)
    t, u = _window(time, np.asarray(tau, float), t_from, time[-1])
    return float(np.sum(np.abs(np.diff(u))) / (t[-1] - t[0]))


def joint_figures(time, error, tau, horizon: float, tv_from: float = 0.5) -> dict:
    """{"joint1": {"IAE", "ITAE", "TV"}, "joint2": {...}} from per-joint columns of error and tau.

    TV is None when the run ends before ``tv_from`` (there is no steady part to measure)."""
    error = np.asarray(error, float)
    tau = np.asarray(tau, float)
    has_tail = float(np.asarray(time)[-1]) > tv_from
    return {
        f"joint{i + 1}": {
            "IAE": iae(time, error[:, i], horizon),
            "ITAE": itae(time, error[:, i], horizon),
            "TV": total_variation_rate(time, tau[:, i], tv_from) if has_tail else None,
        }
        for i in range(error.shape[1])
    }

