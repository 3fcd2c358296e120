"""Parameter studies of the paper's system (and of any other): the paper's figures as a study's
metric, and ``sweep``, the Python API of `cosim sweep`, which gives any system its defaults (the
paper's system when none is given, the paper's figures for it) and runs it on the study engine
(cosim.studies.sweep).

For the paper's system (a plant TwoLinkArm and one of our controllers) each point reports the
figures `cosim run` prints: IAE and ITAE of both joints over [0, horizon] (the paper's 2 s by
default) and the torque's total variation per second after 0.5 s, computed the same way (so
the paper's own point gives `cosim run`'s table to the bit).  For any other system, the final
value and the largest absolute value of each recorded output, or the metrics named.
"""
from __future__ import annotations

import numpy as np

from ..master.errors import UsageError
from ..master.system import System
from ..studies.metrics import DEFAULT, METRICS, Metric
from .report import ERROR_COLUMNS, TORQUE_COLUMNS, horizon_for
from .running import RunningFigures
from .system import identifiers_of, paper_law


class PaperFigures(Metric):
    """IAE[i], ITAE[i] over [0, horizon] and TV[i] after 0.5 s of joints 1 and 2."""

    name = "paper"
    record = ERROR_COLUMNS + TORQUE_COLUMNS

    def __init__(self, horizon: float):
        self.horizon = horizon

    def columns(self, recorded: list[str]) -> list[str]:
        return [f"{figure}[{j}]" for figure in ("IAE", "ITAE", "TV") for j in (1, 2)]

    def compute(self, time, signals) -> list:
        running = RunningFigures(self.horizon)
        error = list(zip(*(signals[c] for c in ERROR_COLUMNS)))
        tau = list(zip(*(signals[c] for c in TORQUE_COLUMNS)))
        running.add([float(t) for t in time], [[float(x) for x in e] for e in error], [[float(x) for x in u] for u in tau])
        figures = running.figures()
        return [figures[f"joint{j}"][figure] for figure in ("IAE", "ITAE", "TV") for j in (1, 2)]


def is_paper_system(system: System) -> bool:
    """A plant "plant" of our TwoLinkArm and a controller "controller" of one of our laws (system.paper_law)."""
    return paper_law(identifiers_of(system)) is not None


def default_metrics(system: System, horizon: float | None) -> tuple[Metric, ...]:
    if is_paper_system(system):
        return (PaperFigures(horizon_for(horizon, system.start_time, system.stop_time)),)
    if horizon is not None:
        raise UsageError("--horizon is the window of the paper's figures; this system is not the paper's")
    return DEFAULT


def metrics_named(names: list[str], system: System, horizon: float | None) -> tuple[Metric, ...]:
    """The metrics ``--metric`` names ("paper" for the paper's figures), or the defaults."""
    if not names:
        return default_metrics(system, horizon)
    chosen = []
    for name in names:
        if name == "paper":
            if not is_paper_system(system):
                raise UsageError("--metric paper: the paper's figures need the paper's system (a plant and one of our controllers)")
            chosen.append(PaperFigures(horizon_for(horizon, system.start_time, system.stop_time)))
        elif name in METRICS:
            chosen.append(METRICS[name])
        else:
            raise UsageError(f"--metric {name!r} is not one of paper, {', '.join(METRICS)}")
    return tuple(chosen)


def sweep(system: System | str | None = None, vary: dict | None = None, *, samples: int | None = None, seed: int = 0,
          controller: str = "apidsm", metrics=None, record: list[str] | None = None, stop_time: float | None = None,
          step: float | None = None, parameters: dict | None = None, horizon: float | None = None, algorithm: str | None = None,
          workers: int | None = None, scheduler: str | None = None, progress: bool = True) -> np.ndarray:
    """A parameter study: every point a co-simulation, one row per point in the points' order.

    Parameters
    ----------
    system : System, str or None
        A ``System``, an ``.ssp``/``.ssd`` (or a folder with one), one ``.fmu``; default: the
        paper's system with ``controller``.
    vary : dict
        ``{"instance.variable": [v1, v2, ...]}`` or ``{"instance.variable": (start, stop, count)}``:
        every combination (a grid, the first name varying slowest); or, with ``samples``,
        ``{"instance.variable": (start, stop)}``: points of a Latin hypercube of ``seed`` drawn
        from the ranges.
    samples : int or None
        The number of points of a Latin hypercube over ``vary``'s ranges (each ``(start, stop)``);
        None (the default): the grid of every combination.
    seed : int
        The Latin hypercube's seed (default 0): the same seed, the same points.
    controller : {"apidsm", "itsm", "anftsm"}
        The law of the paper's system when ``system`` is None (default "apidsm").
    metrics : list of Metric, optional
        What each point reports (``cosim.studies.metrics``: ``per_output(function)`` makes one);
        default: the paper's figures for the paper's system, else ``final`` and ``max_abs`` of
        each recorded output (``record`` patterns, default every numeric output).
    record : list of str or None
        Patterns of the outputs the default metrics read (``"plant.q*"``); None: every numeric
        output.
    stop_time : float or None
        The end of each run in s, a whole number of steps; None: the system's.
    step : float or None
        The communication step in s, > 0; None: the system's.
    parameters : dict or None
        ``{"instance.variable": value}`` set at every point before the varied values.
    horizon : float or None
        The paper's figures' window [0, horizon] in s; None: the paper's 2 s.
    algorithm : str, optional
        The master's algorithm at every point, as ``simulate`` takes it (default: the system's own,
        else ordered Jacobi).
    workers : int or None
        Worker processes, >= 1 (1: this process); None (the default): one per core.
    scheduler : str or None
        A dask.distributed scheduler's address (``"tcp://host:8786"``) to run the points on its
        workers instead; None (the default): this machine's processes.
    progress : bool
        True (the default): a bar counting the points where one can be seen, once the study has
        lasted half a second (the notebook's own in Jupyter, stderr when it is a terminal);
        False: none.

    Returns
    -------
    numpy structured array
        The CSV's content: the varied values under their names, each result, and ``error``
        (empty, or why the point has no results: a point that fails does not stop the others).
    """
    import contextlib

    from ..master.ssp import open_system
    from ..studies.sweep import run_sweep
    from .system import paper_system

    if not vary:
        raise UsageError("sweep() needs vary={'instance.variable': [values] or (start, stop, count)}")
    with contextlib.ExitStack() as stack:
        if system is None:
            base = paper_system(controller)
        elif isinstance(system, System):
            base = system
        else:
            base = stack.enter_context(open_system(system))
        base = base.override(stop_time=stop_time, step=step, parameters=parameters)
        chosen = tuple(metrics) if metrics else default_metrics(base, horizon)
        return run_sweep(base, vary, samples=samples, seed=seed, metrics=chosen, record=record, algorithm=algorithm,
                         workers=workers, scheduler=scheduler, progress=progress)
