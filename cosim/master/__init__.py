"""A fixed-step co-simulation master for FMI 2.0 co-simulation FMUs, with SSP 1.0 systems.

It knows only FMI and SSP: nothing here imports the paper's models, their FMUs or the command
line (tests/test_layering.py checks it).  The names below load on first use, so that importing a
part (``cosim.master.errors``) costs only that part.

    simulate(system, stop_time=..., step=..., parameters={...}, record=[...], algorithm=...)
    Master(system, algorithm, record)  .initialize()  .run(observers, keep_rows)  .stop(reason)
    Observer: started(columns, steps, start_time, step), rows(block), finished(result)
    System, Connection, open_system (SSP), write_ssp, Result, Status, the errors
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "simulate": "api", "SimulationResult": "api", "EndedEarly": "api", "Master": "execution", "Observer": "execution", "Result": "execution", "ALGORITHMS": "algorithms", "GaussSeidel": "algorithms", "Jacobi": "algorithms",
    "System": "system", "Connection": "system", "open_system": "ssp", "write_ssp": "ssp", "Status": "component",
    "CsvWriter": "recording", "CosimError": "errors", "UsageError": "errors", "ConfigurationError": "errors",
    "AlgebraicLoopError": "errors", "FMUError": "errors",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
