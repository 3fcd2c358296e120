"""A sweep of any system on the study engine: its points (points.py) run as a Study (study.py),
with a bar counting them, and the rows as a NumPy structured array, the Python API's result
(cosim.sweep, which gives the defaults; the command line writes the table instead, table.py)."""
from __future__ import annotations

import numpy as np

from ..master.system import System
from .points import make_points
from .study import Study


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
