"""Running independent tasks where the user says: in this process, in worker processes on this
machine's cores, or on a dask.distributed cluster.  Written once, for every study (cosim sweep,
cosim robustness).

``distribute(function, tasks, bundle, ...)`` calls ``function(task, bundle)`` for each task (any
object that pickles: a study's PointTask, robustness's), and hands each result, a dict with an
``"index"``, to ``on_result`` as it arrives (in the order they finish); it returns the results in
index order.  ``function`` must never raise: a
task that fails returns a result saying so.  ``bundle`` maps names to FMU paths; on a cluster the
FMUs travel to the workers once, as bytes, and are written there once per worker process
(``materialize``).

The function and each task travel to a worker pickled by value (cloudpickle), not by the name of
their module: a metric, a lambda or a class defined in a notebook's cell, whose module is the
kernel's ``__main__``, reaches a spawned worker (or a Dask one) as it reaches a forked one.

Worker processes are forked from this one when that is safe (Linux, no other thread running):
they start in milliseconds with everything imported and every FMU extracted, where a spawned
worker first imports FMPy and NumPy and loads the FMUs (about 0.2 s; measured in
benchmarks/bench_sweep.py).  Otherwise they are spawned.  Either way a worker ignores SIGINT,
which reaches the whole process group: the parent alone decides, through ``stop``.
"""
from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import signal
import sys
import tempfile
import threading
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path

from ..master.errors import UsageError


class Stop:
    """A study's cooperative stop: ``stop(reason)`` (from a signal handler, say) lets the tasks
    under way finish, starts no other, and the study returns the finished ones."""

    def __init__(self):
        self.reason: str | None = None

    def stop(self, reason: str = "stopped") -> None:
        self.reason = self.reason or reason


_materialized: dict[str, str] = {}


def materialize(bundle: dict) -> dict[str, str]:
    """FMU paths from a bundle of paths, or of bytes (written once per worker process, removed
    when it ends)."""
    paths = {}
    for name, content in bundle.items():
        if isinstance(content, (bytes, bytearray)):
            key = hashlib.sha256(content).hexdigest()
            if key not in _materialized or not Path(_materialized[key]).exists():
                folder = tempfile.mkdtemp(prefix="cosim-study-")
                atexit.register(shutil.rmtree, folder, True)
                Path(folder, f"{name}.fmu").write_bytes(content)
                _materialized[key] = str(Path(folder, f"{name}.fmu"))
            paths[name] = _materialized[key]
        else:
            paths[name] = str(content)
    return paths


def _packed(function: Callable, task) -> bytes:
    import cloudpickle

    return cloudpickle.dumps((function, task))


def _run_packed(packed: bytes, bundle: dict) -> dict:
    """In a worker: the task ``packed`` holds, run by the function it holds."""
    import pickle

    function, task = pickle.loads(packed)  # cloudpickle's output is read by pickle itself
    return function(task, bundle)


def _worker_signals() -> None:
    """In a worker: Ctrl-C reaches the whole process group; the parent alone decides.  SIGTERM
    is the default again (a forked worker would otherwise run the parent's handler)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def start_method() -> str:
    """"fork" where forking is safe (Linux, one thread in this process), else "spawn"."""
    return "fork" if sys.platform.startswith("linux") and threading.active_count() == 1 else "spawn"


def distribute(function: Callable[[object, dict], dict], tasks: list, bundle: dict, workers: int | None = None,
               scheduler: str | None = None, stop: Stop | None = None, on_result: Callable[[dict], None] | None = None) -> list[dict]:
    """Every task's result, in index order; after ``stop.stop()``, those finished by then.
    ``workers``: processes (default one per core; 1: this process); ``scheduler``: the address
    of a dask.distributed scheduler instead."""
    stop = stop or Stop()
    note = on_result or (lambda result: None)
    if scheduler:
        return _on_dask(function, tasks, bundle, scheduler, stop, note)
    workers = min(workers or os.cpu_count() or 1, max(1, len(tasks)))
    results = []
    if workers == 1:
        for task in tasks:
            if stop.reason:
                break
            results.append(function(task, bundle))
            note(results[-1])
        return results
    context = get_context(start_method())
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_worker_signals) as pool:
        pending = {pool.submit(_run_packed, _packed(function, task), bundle) for task in tasks}
        while pending:
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for future in done:
                results.append(future.result())
                note(results[-1])
            if stop.reason:
                for future in pending:
                    future.cancel()
                for future in wait(pending)[0]:
                    if not future.cancelled():
                        results.append(future.result())
                        note(results[-1])
                break
    return sorted(results, key=lambda r: r["index"])


def _on_dask(function, tasks: list, bundle: dict, scheduler: str, stop: Stop, note) -> list[dict]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise UsageError("--scheduler needs dask.distributed: pip install 'apidsm-cosim[dask]'") from None
    try:
        client = Client(scheduler, timeout=3)
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"--scheduler {scheduler!r}: cannot connect: {exc}") from None
    results = []
    with client:
        shipped = client.scatter({name: Path(path).read_bytes() for name, path in bundle.items()}, broadcast=True) if bundle else {}
        futures = client.map(_run_packed, [_packed(function, task) for task in tasks], bundle=shipped, pure=False)
        for future in as_completed(futures):
            results.append(future.result())
            note(results[-1])
            if stop.reason:
                client.cancel([f for f in futures if not f.done()])
                break
    return sorted(results, key=lambda r: r["index"])
