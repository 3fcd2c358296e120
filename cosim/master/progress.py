"""A one-line progress bar on stderr, for runs that take longer than a moment.

Shown only on a terminal, only once a run has lasted half a second, and redrawn at most ten
times a second, so it costs nothing measurable per step (one integer test)."""
from __future__ import annotations

import sys
import time

from .execution import Observer


class Progress(Observer):
    """A master observer: the bar follows the blocks of rows the run hands over."""

    def __init__(self, enabled: bool = True, stream=None, delay: float = 0.5):
        self.stream = stream or sys.stderr
        self.enabled = enabled and self.stream.isatty()
        self.delay = delay
        self._start = time.perf_counter()
        self._next_check = 0
        self._next_draw = self._start + delay
        self._drawn = False
        self._k = -1
        self._n = 0

    def started(self, columns, steps, start_time, step) -> None:
        self._n = steps

    def rows(self, block) -> None:
        self._k += len(block)
        self.update(self._k, self._n)

    def finished(self, result) -> None:
        self.__exit__()

    def update(self, k: int, n: int) -> None:
        if not self.enabled or (k < self._next_check and k < n):  # the last row always gets through
            return
        self._next_check = k + max(1, n // 1000)
        now = time.perf_counter()
        if now < self._next_draw and k < n:
            return
        self._next_draw = now + 0.1
        if now - self._start < self.delay:
            return
        fraction = k / n if n else 1.0
        bar = "#" * int(30 * fraction)
        elapsed = now - self._start
        eta = elapsed * (1.0 - fraction) / fraction if fraction > 0 else 0.0
        self.stream.write(f"\r[{bar:<30}] {100 * fraction:5.1f}%  {elapsed:5.1f} s elapsed, {eta:5.1f} s left")
        self.stream.flush()
        self._drawn = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._drawn:  # once: the bar is both an observer (finished) and a context manager
            self._drawn = False
            self.stream.write("\r" + " " * 79 + "\r")
            self.stream.flush()
