"""One FMU as a system of its own, run as ``fmpy.simulate_fmu`` runs it: one component, named by
the FMU's model identifier (its co-simulation interface's, else its model exchange one's),
nothing connected, and the time grid of its DefaultExperiment."""
from __future__ import annotations

from pathlib import Path

from .archive import read_fmu_description
from .errors import UsageError
from .system import System


def fmu_system(path: str | Path) -> System:
    """The System of the FMU at ``path``: instance ``<modelIdentifier>``; start time and stop time
    the DefaultExperiment's (else 0 and start + 1 s, as FMPy takes them); the step its stepSize
    (else FMPy's automatic output interval: 500 to 1000 steps of a round size)."""
    from fmpy.util import auto_interval

    md = read_fmu_description(path)
    interface = md.coSimulation or md.modelExchange
    if interface is None:
        raise UsageError(f"{str(path)!r} offers neither a co-simulation nor a model exchange interface")
    experiment = md.defaultExperiment
    start = float(experiment.startTime) if experiment is not None and experiment.startTime is not None else 0.0
    stop = float(experiment.stopTime) if experiment is not None and experiment.stopTime is not None else start + 1.0
    if experiment is not None and experiment.stepSize is not None:
        step = float(experiment.stepSize)
    else:
        step = float(auto_interval(stop - start))
    return System(components={interface.modelIdentifier: str(Path(path).absolute())}, connections=[],
                  start_time=start, stop_time=stop, step=step)
