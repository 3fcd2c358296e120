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
    from .paper.sweeps import sweep  # noqa: F401
    from .paper.system import paper_system  # noqa: F401
    from .studies.metrics import per_output  # noqa: F401

_EXPORTS = {
    "simulate": "cosim.master.api", "Master": "cosim.master.execution", "Observer": "cosim.master.execution",
    "System": "cosim.master.system", "Connection": "cosim.master.system", "open_system": "cosim.master.ssp",
    "write_ssp": "cosim.master.ssp", "paper_system": "cosim.paper.system", "SimulationResult": "cosim.master.api",
    "EndedEarly": "cosim.master.api", "sweep": "cosim.paper.sweeps", "per_output": "cosim.studies.metrics",
}  # one name, one thing: none of these is also a submodule's name (tests/test_api.py)
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The API's names and the subpackages, for dir() and tab completion."""
    loaded = {name for name, value in globals().items() if getattr(value, "__package__", "").startswith(__name__)}
    return sorted(set(_EXPORTS) | loaded)
