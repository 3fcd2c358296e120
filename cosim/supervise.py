"""What the command line adds around a run of the master library: Ctrl-C and SIGTERM end the run
between two steps (the library installs no signal handler), a watchdog ends the process when one
fmi2DoStep overruns --step-timeout (a call into an FMU cannot be abandoned), and in every case the
output file holds exactly the rows the message reports and no temporary folder is left."""
from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time

from .master import archive

EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
TIMEOUT_EXIT = 124


class Signals:
    """While active (main thread only), SIGINT and SIGTERM ask the watched ``target`` (anything
    with a ``stop(reason)``: the master under way) to stop between two steps, and raise
    KeyboardInterrupt when nothing is watched (the command unwinds and cleans up as usual);
    ``received`` is the first signal caught, if any."""

    def __init__(self):
        self.received: int | None = None
        self._target = None
        self._previous = {}
        self._deferring = False
        self._deferred = False

    def watch(self, target) -> None:
        self._target = target

    @property
    def reason(self) -> str:
        return f"interrupted ({signal.Signals(self.received).name})"

    @property
    def exit_code(self) -> int:
        return EXIT_CODES[self.received]

    def _handle(self, signum, frame) -> None:
        if self.received is None:
            self.received = signum
        if self._target is not None:
            self._target.stop(self.reason)
        elif self._deferring:
            self._deferred = True
        else:
            raise KeyboardInterrupt(self.reason)

    @contextlib.contextmanager
    def deferred(self):
        """A signal within the block takes effect at its end: for work that must not be cut in
        the middle (loading FMUs creates temporary folders and registers them for removal)."""
        self._deferring, self._deferred = True, False
        try:
            yield
        finally:
            self._deferring = False
        if self._deferred:
            self._deferred = False
            raise KeyboardInterrupt(self.reason)

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in EXIT_CODES:
                if signum == signal.SIGINT and signal.getsignal(signum) is signal.SIG_IGN:
                    continue  # inherited as ignored (a job a script started in the background): it stays ignored, as POSIX shells mean it
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc):
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous.clear()


SIGNALS = Signals()  # the command line's, for the whole command: SIGINT and SIGTERM stop a run between two steps


class Interrupted(Exception):
    """A run ended by SIGINT/SIGTERM; the command line prints ``message`` and exits ``code``.
    ``result``: the master's result so far (a run's), for the command to show what it computed."""

    def __init__(self, message: str, code: int, result=None):
        super().__init__(message)
        self.code = code
        self.result = result


class Watchdog:
    """With a limit: a thread that, when the master's ``running`` step has lasted longer than
    ``limit`` seconds, calls ``on_timeout(instance, t)``, removes the temporary folders and ends
    the process with exit code 124."""

    def __init__(self, master, limit: float | None, on_timeout):
        self.master, self.limit, self.on_timeout = master, limit, on_timeout
        self.done = threading.Event()
        self.thread = None

    def __enter__(self):
        if self.limit is not None:
            self.thread = threading.Thread(target=self._run, name="cosim-step-watchdog", daemon=True)
            self.thread.start()
        return self

    def _run(self) -> None:
        while not self.done.wait(min(0.05, self.limit / 4)):
            running = self.master.running
            if running is not None and time.monotonic() - running[2] > self.limit:
                try:
                    self.on_timeout(running[0], running[1])
                finally:
                    archive.remove_all_temporary()
                    sys.stdout.flush()
                    sys.stderr.flush()
                    os._exit(TIMEOUT_EXIT)

    def __exit__(self, *exc):
        self.done.set()
        if self.thread is not None:
            self.thread.join()
