"""Co-simulation of FMI 2.0 and 3.0 co-simulation FMUs with fixed communication steps (cosim.master),
parameter studies on it (cosim.studies; ``cosim.sweep`` is the function that runs one), the paper's application (cosim.paper), the toolchain that
builds our FMUs (cosim.toolchain) and the `cosim` command line (cosim.cli).

    import cosim
    result = cosim.simulate(cosim.paper_system("apidsm"), stop_time=2.0, record=["plant.q[1]"])

The names load on first use: importing the package costs nothing (the command line's start-up
would otherwise pay for NumPy and FMPy in every command); ``dir(cosim)``, tab completion and type
checkers see them all.
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .master.api import EndedEarly, SimulationResult, simulate  # noqa: F401
    from .master.execution import Master, Observer  # noqa: F401
    from .master.ssp import open_system, write_ssp  # noqa: F401
    from .master.system import Connection, System  # noqa: F401
    from .paper.system import paper_system  # noqa: F401
    from .studies.metrics import per_output  # noqa: F401

_EXPORTS = {
    "simulate": "cosim.master.api", "Master": "cosim.master.execution", "Observer": "cosim.master.execution",
    "System": "cosim.master.system", "Connection": "cosim.master.system", "open_system": "cosim.master.ssp",
    "write_ssp": "cosim.master.ssp", "paper_system": "cosim.paper.system", "SimulationResult": "cosim.master.api",
    "EndedEarly": "cosim.master.api", "per_output": "cosim.studies.metrics",
}  # one name, one thing: none of these is also a submodule's name (tests/test_api.py)
__all__ = sorted([*_EXPORTS, "sweep"])


def sweep(system=None, vary: dict | None = None, *, samples: int | None = None, seed: int = 0, controller: str = "apidsm",
          metrics=None, record: list[str] | None = None, stop_time: float | None = None, step: float | None = None,
          parameters: dict | None = None, horizon: float | None = None, algorithm: str | None = None, workers: int | None = None,
          scheduler: str | None = None, progress: bool = True):
    """A parameter study: every point a co-simulation, one row per point in the points' order: the
    study engine's sweep (``cosim.studies.sweep.sweep``) with the paper's defaults handed in
    (``cosim.paper.sweeps.PaperDefaults``).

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
    from .paper.sweeps import PaperDefaults
    from .studies.sweep import sweep as study

    return study(system, vary, samples=samples, seed=seed, metrics=metrics, record=record, stop_time=stop_time, step=step,
                 parameters=parameters, algorithm=algorithm, workers=workers, scheduler=scheduler, progress=progress,
                 defaults=PaperDefaults(controller, horizon))


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The API's names and the subpackages, for dir() and tab completion."""
    loaded = {name for name, value in globals().items() if getattr(value, "__package__", "").startswith(__name__)}
    return sorted(set(_EXPORTS) | loaded)
