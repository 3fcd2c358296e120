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


def sweep(system=None, vary=None, *, controller: str = "apidsm", horizon: float | None = None, **options):
    """A parameter study (``cosim.studies.sweep.sweep``, whose arguments it takes) with the paper's
    defaults (``cosim.paper.sweeps.PaperDefaults``): with no ``system``, the paper's system with
    ``controller`` ("apidsm", "itsm" or "anftsm"); with no ``metrics``, the paper's figures over
    [0, ``horizon``] s (None: the paper's 2 s) for the paper's system, ``final`` and ``max_abs``
    of each recorded output for any other.  One row per point, as a NumPy structured array."""
    from .paper.sweeps import PaperDefaults
    from .studies.sweep import sweep as study

    return study(system, vary, defaults=PaperDefaults(controller, horizon), **options)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The API's names and the subpackages, for dir() and tab completion."""
    loaded = {name for name, value in globals().items() if getattr(value, "__package__", "").startswith(__name__)}
    return sorted(set(_EXPORTS) | loaded)
