"""A one-line progress bar on stderr, for runs that take longer than a moment.

Shown only on a terminal, only once a run has lasted half a second, and redrawn at most ten
times a second, so it costs nothing measurable per step (one integer test).  Without the bar
(--quiet, or no terminal) a run that will take long is said once instead: how many steps, and
how long at the pace of its first second."""
from __future__ import annotations

import sys
import time

from .execution import Observer


class Progress(Observer):
    """A master observer: the bar follows the blocks of rows the run hands over."""

    LONG = 60.0  # s: a run expected to take longer is said once when no bar shows

    def __init__(self, enabled: bool = True, stream=None, delay: float = 0.5, label: str | None = None):
        self.label = label  # the bar counts these (k/n points) rather than a run's steps
        self.stream = stream or sys.stderr
        self.enabled = enabled and self.stream.isatty()
        self._noted = self.enabled  # with a bar, the bar says it
        self.delay = delay
        self._start = time.perf_counter()
        self._next_check = 0
        self._next_draw = self._start + delay
        self._drawn = False
        self._k = -1
        self._n = 0

    def started(self, columns, steps, start_time, step) -> None:
        self._n = steps
        self._stop_time = start_time + steps * step
        self._start = time.perf_counter()

    def rows(self, block) -> None:
        self._k += len(block)
        if not self._noted:
            self._note(self._k, self._n)
        self.update(self._k, self._n)

    def _note(self, k: int, n: int) -> None:
        """Once the run has lasted a second: if the rest will take longer than LONG, say so."""
        elapsed = time.perf_counter() - self._start
        if elapsed < 1.0 or k < 1:
            return
        self._noted = True
        left = elapsed * (n - k) / k
        if left > self.LONG:
            self.stream.write(f"note: this run has {n:,} steps to t = {self._stop_time:g} s; at the pace of its first "
                              f"{elapsed:.0f} s it needs about {_duration(left)} more (no progress bar: --quiet or no terminal; "
                              "Ctrl-C stops it and keeps what it recorded)\n")
            self.stream.flush()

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
        count = f"  {k}/{n} {self.label}" if self.label else ""
        self.stream.write(f"\r[{bar:<30}] {100 * fraction:5.1f}%{count}  {elapsed:5.1f} s elapsed, {eta:5.1f} s left")
        self.stream.flush()
        self._drawn = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._drawn:  # once: the bar is both an observer (finished) and a context manager
            self._drawn = False
            self.stream.write("\r" + " " * 79 + "\r")
            self.stream.flush()


def _duration(seconds: float) -> str:
    for unit, size in (("years", 365.25 * 86400.0), ("days", 86400.0), ("hours", 3600.0), ("minutes", 60.0)):
        if seconds >= 2 * size:
            return f"{seconds / size:.0f} {unit}"
    return f"{seconds:.0f} s"
