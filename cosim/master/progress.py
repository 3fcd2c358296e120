"""A progress bar for runs that take longer than a moment: one line on stderr when it is a
terminal, or the notebook's own bar (an HTML <progress> element updated in place) in Jupyter.

Shown only once a run has lasted half a second, and redrawn at most ten times a second (five in
a notebook, where each redraw is a message to the front end), so it costs nothing measurable per
step (one integer test).  Without a bar (--quiet, or neither a terminal nor a notebook) the
command line says once instead that a run will take long: how many steps, and how long at the
pace of its first second."""
from __future__ import annotations

import sys
import time

from .execution import Observer


class Progress(Observer):
    """A master observer: the bar follows the blocks of rows the run hands over; ``update(k, n)``
    moves it for anything else that counts (a sweep's points).

    ``stream``: where the terminal's bar goes (default stderr; in a Jupyter kernel, with no
    stream given, the notebook's bar instead).  ``note``: without a bar, say once that a run will
    take long (the command line does; the Python API does not write to stderr unasked)."""

    LONG = 60.0  # s: a run expected to take longer is said once when no bar shows

    def __init__(self, enabled: bool = True, stream=None, delay: float = 0.5, label: str | None = None, note: bool = True):
        self.label = label  # the bar counts these (k/n points) rather than a run's steps
        self.bar = None
        if enabled:
            self.bar = NotebookBar() if stream is None and in_notebook() else TerminalBar.on(stream or sys.stderr)
        self.stream = stream or sys.stderr
        self._noted = self.bar is not None or not note  # with a bar, the bar says it
        self.delay = delay
        self._start = time.perf_counter()
        self._next_check = 0
        self._next_draw = self._start + delay
        self._drawn = False
        self._k = -1
        self._n = 0

    @property
    def enabled(self) -> bool:
        return self.bar is not None

    def started(self, columns, steps, start_time, step) -> None:
        self._n = steps
        self._stop_time = start_time + steps * step
        self._start = time.perf_counter()
        self._next_draw = self._start + self.delay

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
        self._k, self._n = k, n
        if self.bar is None or (k < self._next_check and k < n):  # the last row always gets through
            return
        self._next_check = k + max(1, n // 1000)
        now = time.perf_counter()
        if now < self._next_draw and k < n:
            return
        self._next_draw = now + self.bar.interval
        if now - self._start < self.delay:
            return
        self.bar.draw(k, n, now - self._start, self.label)
        self._drawn = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._drawn:  # once: the bar is both an observer (finished) and a context manager
            self._drawn = False
            self.bar.close(self._k, self._n, time.perf_counter() - self._start, self.label)


class TerminalBar:
    """One line redrawn with a carriage return, cleared at the end."""

    interval = 0.1  # s between redraws at most

    def __init__(self, stream):
        self.stream = stream

    @classmethod
    def on(cls, stream):
        return cls(stream) if stream.isatty() else None

    def draw(self, k: int, n: int, elapsed: float, label: str | None) -> None:
        fraction = k / n if n else 1.0
        bar = "#" * int(30 * fraction)
        eta = elapsed * (1.0 - fraction) / fraction if fraction > 0 else 0.0
        count = f"  {k}/{n} {label}" if label else ""
        self.stream.write(f"\r[{bar:<30}] {100 * fraction:5.1f}%{count}  {elapsed:5.1f} s elapsed, {eta:5.1f} s left")
        self.stream.flush()

    def close(self, k: int, n: int, elapsed: float, label: str | None) -> None:
        self.stream.write("\r" + " " * 79 + "\r")
        self.stream.flush()


class NotebookBar:
    """The notebook's bar: one display (an HTML <progress> and its text, with a text/plain twin)
    updated in place, left at the end saying how far the run got and how long it took."""

    interval = 0.2  # s between redraws at most

    def __init__(self):
        self.handle = None

    def draw(self, k: int, n: int, elapsed: float, label: str | None) -> None:
        fraction = k / n if n else 1.0
        eta = elapsed * (1.0 - fraction) / fraction if fraction > 0 else 0.0
        self._show(k, n, f"{100 * fraction:.1f}%  {k}/{n} {label or 'steps'}  {elapsed:.1f} s elapsed, {eta:.1f} s left")

    def close(self, k: int, n: int, elapsed: float, label: str | None) -> None:
        done = "done" if k >= n else "stopped"
        self._show(k, n, f"{done}: {k}/{n} {label or 'steps'} in {elapsed:.1f} s")

    def _show(self, k: int, n: int, text: str) -> None:
        import html  # here: 1.7 ms of every command line's start otherwise

        from IPython.display import display

        shown = {"text/plain": f"[{'#' * int(30 * (k / n if n else 1.0)):<30}] {text}",
                 "text/html": f'<progress value="{k}" max="{max(n, 1)}" style="width: 30em"></progress> {html.escape(text)}'}
        if self.handle is None:
            self.handle = display(shown, raw=True, display_id=True)
        else:
            self.handle.update(shown, raw=True)


def in_notebook() -> bool:
    """Whether this process is a Jupyter kernel (IPython with a kernel, not a terminal IPython)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None and hasattr(ipython, "get_ipython") else None
    return shell is not None and getattr(shell, "kernel", None) is not None


def _duration(seconds: float) -> str:
    for unit, size in (("years", 365.25 * 86400.0), ("days", 86400.0), ("hours", 3600.0), ("minutes", 60.0)):
        if seconds >= 2 * size:
            return f"{seconds / size:.0f} {unit}"
    return f"{seconds:.0f} s"
