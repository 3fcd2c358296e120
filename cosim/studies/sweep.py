"""A sweep of any system on the study engine: its points (points.py) run as a Study (study.py),
with a bar counting them, and the rows as a NumPy structured array, the Python API's result
(``sweep``; ``cosim.sweep`` is it with the paper's defaults handed in; the command line writes
the table instead, table.py)."""
from __future__ import annotations

import contextlib

import numpy as np

from ..master.errors import UsageError
from ..master.system import System
from .metrics import DEFAULT
from .points import make_points
from .study import Study


class Defaults:
    """What a sweep uses where its caller says nothing: ``system()``, the system when none is
    given (here: none; one must be given), and ``metrics(system)``, what each point reports when
    no metrics are given (here: each recorded output's final and largest absolute value)."""

    def system(self) -> System:
        raise UsageError("sweep() needs a system: a System, an .ssp or .ssd file, a folder with one, or an .fmu")

    def metrics(self, system: System) -> tuple:
        return DEFAULT


def sweep(system: System | str | None = None, vary: dict | None = None, *, samples: int | None = None, seed: int = 0,
          metrics=None, record: list[str] | None = None, stop_time: float | None = None, step: float | None = None,
          parameters: dict | None = None, algorithm: str | None = None, workers: int | None = None, scheduler: str | None = None,
          progress: bool = True, defaults: Defaults | None = None) -> np.ndarray:
    """A parameter study of any system: every point a co-simulation, one row per point in the
    points' order.  The arguments are ``cosim.sweep``'s (which documents them), but ``controller``
    and ``horizon``, which are the paper's: what the sweep uses where the arguments say nothing
    comes from ``defaults`` instead (a ``Defaults``: the system when ``system`` is None, the
    metrics when ``metrics`` is None; by default, none and each recorded output's ``final`` and
    ``max_abs``).
    """
    from ..master.ssp import open_system

    defaults = defaults or Defaults()
    if not vary:
        raise UsageError("sweep() needs vary={'instance.variable': [values] or (start, stop, count)}")
    with contextlib.ExitStack() as stack:
        if system is None:
            base = defaults.system()
        elif isinstance(system, System):
            base = system
        else:
            base = stack.enter_context(open_system(system))
        base = base.override(stop_time=stop_time, step=step, parameters=parameters)
        chosen = tuple(metrics) if metrics else defaults.metrics(base)
        return run_sweep(base, vary, samples=samples, seed=seed, metrics=chosen, record=record, algorithm=algorithm,
                         workers=workers, scheduler=scheduler, progress=progress)


def run_sweep(system: System, vary, *, samples: int | None = None, seed: int = 0, metrics: tuple = (), record: list[str] | None = None,
              algorithm: str | None = None, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True) -> np.ndarray:
    """Every point of ``vary`` (make_points) co-simulated from ``system`` and measured by
    ``metrics``: one row per point, in the points' order (cosim.sweep says what each argument is)."""
    from ..master.progress import Progress

    _, points = make_points(vary, samples, seed)
    study = Study(system, points, tuple(metrics), record, algorithm)
    with Progress(enabled=progress, label="points") as bar:
        done = 0

        def on_result(result: dict) -> None:
            nonlocal done
            done += 1
            bar.update(done, len(points))

        results = study.run(workers=workers, scheduler=scheduler, on_result=on_result)
    return as_array(study.columns, [[*(r["values"][n] for n in study.varied), *r["results"], r["error"]] for r in results])


def as_array(columns: list[str], rows: list[list]) -> np.ndarray:
    """Rows as a structured array, each column as exact as its values allow: Booleans as bool;
    whole numbers as int64 (uint64 past int64's range, objects past that); floats, and whole
    numbers with a result missing, as float64 (a missing result: NaN) while every value is exact
    there, else objects; ``error`` and any text as objects."""
    dtypes = [(name, _dtype([row[j] for row in rows])) for j, name in enumerate(columns)]
    array = np.empty(len(rows), dtype=dtypes)
    for j, (name, _) in enumerate(dtypes):
        array[name] = [row[j] for row in rows]  # None is NaN in a float64 column
    return array


def _dtype(values: list):
    present = [v for v in values if v is not None]
    if not all(isinstance(v, (int, float)) for v in present):  # text (the error column among them), bytes, ...
        return object
    if present and all(isinstance(v, bool) for v in present) and len(present) == len(values):
        return np.bool_
    if any(isinstance(v, bool) for v in present):
        return object
    whole = [v for v in present if isinstance(v, int)]
    if present and len(whole) == len(present) == len(values):
        if all(-(2**63) <= v < 2**63 for v in whole):
            return np.int64
        if all(0 <= v < 2**64 for v in whole):
            return np.uint64
        return object
    return np.float64 if all(abs(v) <= 2**53 for v in whole) else object
