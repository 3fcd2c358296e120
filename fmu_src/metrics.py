"""Performance figures of a tracking run: IAE and ITAE (paper Table 3) and a chattering figure.

    IAE  = integral_0^T |e_i| dt,   ITAE = integral_0^T t |e_i| dt       (trapezoidal rule)
    TV   = sum_k |tau_i[k+1] - tau_i[k]| / duration, over t >= t_from   (N m / s)

The paper gives no chattering number; the total variation of the held torque per second is
ours.  It is near zero for a smooth torque and grows with every sign flip of a switching law.
"""
from __future__ import annotations

import numpy as np

TABLE3 = {
    "APIDSM": {"joint1": {"IAE": 0.03921, "ITAE": 0.00393}, "joint2": {"IAE": 0.07269, "ITAE": 0.007806}},
    "ITSM": {"joint1": {"IAE": 0.135, "ITAE": 0.03919}, "joint2": {"IAE": 0.2306, "ITAE": 0.06861}},
    "ANFTSM": {"joint1": {"IAE": 0.1272, "ITAE": 0.04142}, "joint2": {"IAE": 0.2415, "ITAE": 0.09188}},
}
"""The paper's Table 3, as printed."""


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


class RunningFigures:
    """``joint_figures`` of a run whose samples arrive in blocks, in constant memory: the same
    trapezoid sums and total variation, summed block by block (equal to it up to rounding).

    ``add(time, error, tau)`` takes one block (arrays of shape (n,), (n, joints), (n, joints));
    ``figures()`` returns what ``joint_figures`` would over every sample added."""

    def __init__(self, horizon: float, tv_from: float = 0.5):
        self.horizon, self.tv_from = horizon, tv_from
        self._tol = 1e-9 * max(1.0, abs(horizon))
        self._last = None  # the last sample: (t, |e|, tau)
        self._iae = self._itae = self._tv = None
        self._in_window = 0
        self._tv_first = None
        self._t_end = None

    def add(self, time, error, tau) -> None:
        t = np.asarray(time, float)
        e = np.abs(np.asarray(error, float))
        u = np.asarray(tau, float)
        if t.size == 0:
            return
        if self._last is not None:
            t, e, u = np.concatenate(([self._last[0]], t)), np.vstack((self._last[1], e)), np.vstack((self._last[2], u))
            first = 1
        else:
            self._iae = np.zeros(e.shape[1])
            self._itae = np.zeros(e.shape[1])
            self._tv = np.zeros(u.shape[1])
            first = 0
        keep = t <= self.horizon + self._tol
        self._in_window += int(np.count_nonzero(keep[first:]))
        if np.count_nonzero(keep) >= 2:
            tw, ew = t[keep], e[keep]
            self._iae += np.trapezoid(ew, tw, axis=0)
            self._itae += np.trapezoid(tw[:, None] * ew, tw, axis=0)
        tail = t >= self.tv_from - 1e-9 * max(1.0, abs(self.tv_from))
        if np.count_nonzero(tail):
            if self._tv_first is None:
                self._tv_first = float(t[tail][0])
            self._tv += np.sum(np.abs(np.diff(u[tail], axis=0)), axis=0)
        self._last = (t[-1], e[-1], u[-1])
        self._t_end = float(t[-1])

    def figures(self) -> dict:
        if self._in_window < 2:
            raise ValueError(f"need at least two samples in [-inf, {self.horizon:g}] s, got {self._in_window}")
        has_tail = self._t_end > self.tv_from
        return {
            f"joint{i + 1}": {
                "IAE": float(self._iae[i]),
                "ITAE": float(self._itae[i]),
                "TV": float(self._tv[i] / (self._t_end - self._tv_first)) if has_tail else None,
            }
            for i in range(len(self._iae))
        }
