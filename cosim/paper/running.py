"""The figures of cosim.paper.metrics (IAE, ITAE over [0, horizon], TV after t_from) of a run whose
samples arrive in blocks: the same trapezoid sums and total variation, summed sample by sample in
constant memory, in plain Python (a run of the command line needs no NumPy).  They equal
``metrics.joint_figures`` over the same samples up to rounding (tests/test_metrics.py)."""
from __future__ import annotations


class RunningFigures:
    """``add(time, error, tau)``: one block, a sequence of times and per-sample sequences of the
    joints' errors and torques; ``figures()``: {"joint1": {"IAE", "ITAE", "TV"}, ...}."""

    def __init__(self, horizon: float, tv_from: float = 0.5):
        self.horizon, self.tv_from = horizon, tv_from
        self._window_end = horizon + 1e-9 * max(1.0, abs(horizon))
        self._tail_start = tv_from - 1e-9 * max(1.0, abs(tv_from))
        self._last = None  # (t, |e|, tau) of the last sample
        self._iae = self._itae = self._tv = None
        self._in_window = 0
        self._in_tail = 0
        self._tv_first = None
        self._t_end = None

    def add(self, time, error, tau) -> None:
        last, end, start = self._last, self._window_end, self._tail_start
        for t, e, u in zip(time, error, tau):
            e = [abs(x) for x in e]
            if last is None:
                n = len(e)
                self._iae, self._itae, self._tv = [0.0] * n, [0.0] * n, [0.0] * n
            else:
                t0, e0, u0 = last
                if t <= end:
                    dt = t - t0
                    for i, (a, b) in enumerate(zip(e0, e)):
                        self._iae[i] += 0.5 * dt * (a + b)
                        self._itae[i] += 0.5 * dt * (t0 * a + t * b)
                if t0 >= start:
                    for i, (a, b) in enumerate(zip(u0, u)):
                        self._tv[i] += abs(b - a)
            if t <= end:
                self._in_window += 1
            if t >= start:
                self._in_tail += 1
                if self._tv_first is None:
                    self._tv_first = t
            last = (t, e, tuple(u))
        self._last = last
        if last is not None:
            self._t_end = last[0]

    def figures(self) -> dict:
        if self._in_window < 2:
            raise ValueError(f"need at least two samples in [-inf, {self.horizon:g}] s, got {self._in_window}")
        has_tail = self._t_end > self.tv_from
        if has_tail and self._in_tail < 2:
            raise ValueError(f"need at least two samples in [{self.tv_from:g}, {self._t_end:g}] s, got {self._in_tail}")
        return {
            f"joint{i + 1}": {
                "IAE": self._iae[i],
                "ITAE": self._itae[i],
                "TV": self._tv[i] / (self._t_end - self._tv_first) if has_tail else None,
            }
            for i in range(len(self._iae))
        }
