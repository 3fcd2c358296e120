"""A fixed-step co-simulation master for FMI 2.0 and FMI 3.0 co-simulation FMUs, mixed as they come, with SSP 1.0 systems.

It knows only FMI and SSP: nothing here imports the paper's models, their FMUs or the command
line (tests/test_layering.py checks it).  The names below load on first use, so that importing a
part (``cosim.master.errors``) costs only that part.

    simulate(system, stop_time=..., step=..., parameters={...}, record=[...], algorithm=...)
    Master(system, algorithm, record)  .initialize()  .run(observers, keep_rows)  .stop(reason)
    Observer: described(columns), started(columns, steps, start_time, step), rows(block), finished(result)
    FixedStep and the algorithms OrderedJacobi (the default), Jacobi, GaussSeidel
    System, Connection, open_system (SSP), write_ssp, Result, Status, the errors
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .algorithms import FixedStep  # noqa: F401
    from .algorithms.gauss_seidel import GaussSeidel  # noqa: F401
    from .algorithms.jacobi import Jacobi  # noqa: F401
    from .algorithms.ordered_jacobi import OrderedJacobi  # noqa: F401
    from .api import EndedEarly, SimulationResult, simulate  # noqa: F401
    from .component import Status  # noqa: F401
    from .errors import AlgebraicLoopError, ConfigurationError, CosimError, FMUError, UsageError  # noqa: F401
    from .execution import Master, Observer, Result  # noqa: F401
    from .recording import CsvWriter, OutputError, ResultFile  # noqa: F401
    from .ssp import open_system, write_ssp  # noqa: F401
    from .system import Connection, System  # noqa: F401

_EXPORTS = {
    "simulate": "api", "SimulationResult": "api", "EndedEarly": "api",
    "Master": "execution", "Observer": "execution", "Result": "execution",
    "FixedStep": "algorithms", "OrderedJacobi": "algorithms.ordered_jacobi", "Jacobi": "algorithms.jacobi",
    "GaussSeidel": "algorithms.gauss_seidel",
    "System": "system", "Connection": "system", "open_system": "ssp", "write_ssp": "ssp", "Status": "component",
    "CsvWriter": "recording", "ResultFile": "recording", "OutputError": "recording",
    "CosimError": "errors", "UsageError": "errors", "ConfigurationError": "errors",
    "AlgebraicLoopError": "errors", "FMUError": "errors",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The API's names and the subpackages, for dir() and tab completion."""
    loaded = {name for name, value in globals().items() if getattr(value, "__package__", "").startswith(__name__)}
    return sorted(set(_EXPORTS) | loaded)
