"""A parameter study of any system: each point a co-simulation with some variables set, each
result row the varied values and the metrics of that run, in the points' order.

``Study`` holds what every point shares (the system, what to record, the metrics) and knows its
columns before anything runs; ``run_point`` co-simulates one point and never raises (a point that
fails is a row with its error); ``Study.run`` distributes the points (distribute.py) and keeps
the rows in order.  A row is the same whichever process computed it, so the same study gives the
same rows with 1 worker, N workers or a cluster.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..master.errors import CosimError, UsageError
from ..master.execution import Master
from ..master.kinds import element_names
from ..master.system import System
from .distribute import Stop, distribute, materialize
from .metrics import DEFAULT, Metric

ERROR = "error"  # the last column: empty, or why the point has no results


@dataclass
class Study:
    """``system``: the base of every point; ``points``: one {instance.variable: value} each;
    ``metrics``: what each run reports; ``record``: the outputs the per-output metrics read
    (None: every numeric output)."""

    system: System
    points: list[dict]
    metrics: tuple[Metric, ...] = DEFAULT
    record: list[str] | None = None
    algorithm: str | None = None  # None: the system's own, else ordered Jacobi (Master)
    varied: list[str] = field(init=False)
    signals: list[str] = field(init=False)  # the columns the per-output metrics read
    needed: list[str] = field(init=False)  # everything recorded

    def __post_init__(self):
        if not self.points:
            raise UsageError("a study needs at least one point")
        self.varied = list(self.points[0])
        if not self.varied:
            raise UsageError("a study varies at least one variable (--vary)")
        if not self.metrics:
            raise UsageError("a study reports at least one metric")
        self._check()

    def _check(self) -> None:
        """Everything a run checks before its first step, with the first point's values: the
        names, the types, the connections (no FMU code runs)."""
        system = _with(self.system, self.points[0])
        extra = [name for m in self.metrics if m.record for name in m.record]
        with Master(system, algorithm=self.algorithm, record=self.record) as master:
            numeric = [(ref, var) for ref, _, var in master.recorded if var.kind is not None and var.kind.python not in (str, bytes)]
            missing = [name for name in extra if not _has(master, name)]
        if missing:
            raise UsageError(f"the metrics need {missing[0]!r}, which this system does not have")
        used = self.record is not None or any(m.record is None for m in self.metrics)
        self.signals = [c for ref, var in numeric for c in element_names(ref, var.shape)] if used else []  # an array's elements each
        self.needed = list(dict.fromkeys([*(ref for ref, _ in numeric if used), *extra]))  # what the runs record, by variable

    @property
    def result_columns(self) -> list[str]:
        return [c for m in self.metrics for c in (m.columns(self.signals) if m.record is None else m.columns(list(m.record)))]

    @property
    def columns(self) -> list[str]:
        return [*self.varied, *self.result_columns, ERROR]

    def tasks(self, skip: set[int] = frozenset()) -> list[PointTask]:
        """One task per point (those in ``skip`` left out), all sharing one Shared."""
        shared = Shared(self.system.copy(components={}), self.algorithm, tuple(self.needed), tuple(self.signals), self.metrics,
                        len(self.result_columns))
        return [PointTask(i, point, shared) for i, point in enumerate(self.points) if i not in skip]

    def bundle(self) -> dict:
        """The FMUs, {instance: path}: they travel to the workers once, apart from the tasks."""
        return dict(self.system.components)

    def run(self, workers: int | None = None, scheduler: str | None = None, stop: Stop | None = None,
            on_result: Callable[[dict], None] | None = None, skip: set[int] = frozenset()) -> list[dict]:
        """Each point's result {"index", "values", "results", "error"}, in point order (those
        in ``skip`` left out); after ``stop.stop()``, the points finished by then."""
        return distribute(run_point, self.tasks(skip), self.bundle(), workers, scheduler, stop, on_result)


@dataclass(frozen=True)
class Shared:
    """What every point of a study shares: the system without its FMUs (``frame``: they travel
    once, in the bundle), the algorithm, what the runs record (``needed``), the columns the
    per-output metrics read (``signals``), the metrics and the count of result columns."""

    frame: System
    algorithm: str | None
    needed: tuple[str, ...]
    signals: tuple[str, ...]
    metrics: tuple[Metric, ...]
    width: int


@dataclass(frozen=True)
class PointTask:
    """One point of a study, as distribute() hands it to run_point: its index, its values."""

    index: int
    values: dict
    shared: Shared


def _with(system: System, values: dict, components: dict | None = None) -> System:
    """``system`` with ``values`` set (and its FMUs at ``components``), as a copy."""
    return system.copy(components=dict(components or system.components), parameters={**system.parameters, **values})


def _has(master: Master, name: str) -> bool:
    instance, _, variable = name.partition(".")
    return instance in master.components and variable in master.components[instance].variables


def run_point(task: PointTask, bundle: dict) -> dict:
    """Co-simulate one point with the FMUs of ``bundle``; never raises: a fault is a row with its error."""
    shared = task.shared
    system = _with(shared.frame, task.values, materialize(bundle))
    out = {"index": task.index, "values": task.values}
    try:
        with Master(system, algorithm=shared.algorithm, record=list(shared.needed)) as master:
            result = master.run()
        if result.stopped:
            raise CosimError(f"the run ended early: {result.stopped}")
        columns = result.columns
        rows = np.array(result.rows, dtype=object)
        time = rows[:, 0].astype(float)
        signals = {name: _column(rows[:, columns.index(name)]) for name in columns[1:]}
        results = []
        for metric in shared.metrics:
            chosen = {n: signals[n] for n in (shared.signals if metric.record is None else metric.record)}
            results.extend(metric.compute(time, chosen))
    except (CosimError, ValueError, ArithmeticError) as exc:
        return {**out, "results": [None] * shared.width, "error": " ".join(str(exc).split()) or type(exc).__name__}
    return {**out, "results": [_plain(v) for v in results], "error": ""}


def _column(values: np.ndarray) -> np.ndarray:
    """A recorded column as NumPy holds it best: floats and Booleans as such, integers as Python
    ints (a UInt64 does not fit NumPy's int64), anything else as it is."""
    if all(isinstance(v, float) for v in values):
        return values.astype(float)
    if all(isinstance(v, bool) for v in values):
        return values.astype(bool)
    return values


def _plain(value):
    return value.item() if hasattr(value, "item") else value
