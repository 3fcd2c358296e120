"""The master as a notebook user reaches for it: one call, FMPy's conventions."""
from __future__ import annotations

import dataclasses
import os

import numpy as np

from .execution import Master
from .system import System

DTYPES = {"Real": np.float64, "Integer": np.int32, "Enumeration": np.int32, "Boolean": np.bool_, "String": object}


def simulate(system: str | os.PathLike | System, stop_time: float | None = None, step: float | None = None,
             parameters: dict | None = None, record: list[str] | None = None, algorithm: str = "gauss-seidel",
             start_time: float | None = None, observers=()) -> np.ndarray:
    """Co-simulate ``system`` with a fixed communication step; return what was recorded.

    Parameters
    ----------
    system : str, os.PathLike or System
        An ``.ssp`` archive, a ``SystemStructure.ssd`` file, a folder holding one, or a System
        (which is left unchanged: the arguments below apply to a copy).
    stop_time : float, optional
        End of the run, s; a whole number of steps after the start time.  Default: the system's.
    step : float, optional
        Communication step, s, > 0.  Default: the system's.
    parameters : dict, optional
        Overrides ``{"instance.variable": value}`` of parameters and unconnected inputs, set
        before initialization ends.  Real: a finite number; Integer: a whole number in the
        fmi2Integer range; Boolean: True or False; String: a str.
    record : list of str, optional
        What to record: "instance.variable" names (any causality) or shell patterns over the
        outputs ("plant.*").  Default: every output.
    algorithm : {"gauss-seidel", "jacobi"}
        Gauss-Seidel transfers the connections in the order of the direct feedthrough; Jacobi
        reads every connected output before setting any input.
    start_time : float, optional
        Start of the run, s.  Default: the system's.
    observers : sequence of Observer, optional
        Also told of the run (a CsvWriter, a progress bar, ...).

    Returns
    -------
    numpy.ndarray
        A structured array, one element per communication point: ``time`` (s) and one field per
        recorded "instance.variable", typed as the variable is (float64, int32, bool, object for
        String), as ``fmpy.simulate_fmu`` returns its results.

    Raises
    ------
    UsageError, ConfigurationError
        Before anything runs: a bad argument, a name, a connection, an override that does not fit.
    FMUError
        An FMU failed; the message names the instance, the FMI function, the time and the FMU's
        own explanation.

    Examples
    --------
    >>> from cosim.master import simulate
    >>> result = simulate("paper.ssp", stop_time=2.0, parameters={"plant.m2": 1.8}, record=["plant.q[1]"])
    >>> result["time"][-1], result["plant.q[1]"][-1]
    """
    if isinstance(system, System):
        return _run(dataclasses.replace(system, components=dict(system.components), connections=list(system.connections),
                                        parameters=dict(system.parameters)),
                    stop_time, step, parameters, record, algorithm, start_time, observers)
    from .ssp import open_system

    with open_system(system) as opened:
        return _run(opened, stop_time, step, parameters, record, algorithm, start_time, observers)


def _run(system: System, stop_time, step, parameters, record, algorithm, start_time, observers) -> np.ndarray:
    for name, value in (("start_time", start_time), ("stop_time", stop_time), ("step", step)):
        if value is not None:
            setattr(system, name, value)
    system.parameters.update(parameters or {})
    with Master(system, algorithm=algorithm, record=record) as master:
        result = master.run(list(observers))
        kinds = ["Real"] + [var.type for _, _, var in master.recorded]
    dtype = np.dtype([(name, DTYPES[kind]) for name, kind in zip(result.columns, kinds)])
    return np.array(result.rows, dtype=dtype)
