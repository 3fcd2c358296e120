"""The master as a notebook user reaches for it: one call, FMPy's conventions."""
from __future__ import annotations

import logging
import os
import warnings

import numpy as np

from . import formats
from .errors import UsageError
from .execution import EveryNth, Master, Observer, interval_steps
from .files import check_writable
from .system import System

DTYPES = {"Float64": np.float64, "Float32": np.float32, "Int8": np.int8, "UInt8": np.uint8, "Int16": np.int16,
          "UInt16": np.uint16, "Int32": np.int32, "UInt32": np.uint32, "Int64": np.int64, "UInt64": np.uint64,
          "Enumeration": np.int64, "Boolean": np.bool_, "String": object, "Binary": object}
"""The column type of each Kind's family (FMI 2.0's Real is Float64, its Integer Int32)."""


def _dtype(kind):
    """A column's NumPy type: its family's; an enumeration's as wide as its standard moves it."""
    if kind.family == "Enumeration" and kind.bounds[1] < 2**31:
        return np.int32
    return DTYPES[kind.family]


class EndedEarly(RuntimeWarning):
    """simulate() warns with this when the run ended before its stop time without an error (an
    FMU asked to terminate, or ``stop()`` was called)."""


class SimulationResult(np.ndarray):
    """The structured array ``simulate`` returns, which also says how the run ended: ``stopped``
    (why it ended before the stop time, or None), ``terminated`` (an FMU asked to end it) and
    ``messages`` (what the FMUs logged at fmi2Warning or worse: ``cosim.master.modellog.Message``
    each, distinct ones once with their ``count``, in the order they first came)."""

    stopped: str | None = None
    terminated: bool = False
    messages: tuple = ()

    def __array_finalize__(self, obj) -> None:
        self.stopped = getattr(obj, "stopped", None)
        self.terminated = getattr(obj, "terminated", False)
        self.messages = getattr(obj, "messages", ())


LOGGER = logging.getLogger("cosim.fmu")
"""Where simulate() tells what the FMUs logged: each distinct message once after the run, at
WARNING (fmi2Warning, fmi2Discard) or ERROR (fmi2Error, fmi2Fatal).  Python shows WARNING and
worse on stderr with no configuration; ``LOGGER.setLevel(logging.CRITICAL)`` silences them."""


def _tell(messages: list) -> None:
    for message in messages:
        LOGGER.log(logging.ERROR if message.status >= 3 else logging.WARNING, "%s", message)


class _Columns(Observer):
    """Writes the rows into a structured array as they come, so that a run holds one copy of its
    result and a block of rows, never a list of every row."""

    def __init__(self, dtype: np.dtype, every: int = 1):
        self.dtype = dtype
        self.kept = EveryNth(every)  # every every-th row from the first, and the last in any case
        self.array: np.ndarray | None = None
        self.count = 0

    def started(self, columns, steps, start_time, step) -> None:
        rows = steps // self.kept.every + 2  # every point kept, the last, and a terminating FMU's last one
        try:  # pages are only touched as rows come
            self.array = np.zeros(rows, dtype=self.dtype)
        except MemoryError:
            need = rows * self.dtype.itemsize / 1e9
            raise UsageError(f"the result of {steps + 1:,} rows of {len(columns)} columns would take {need:,.0f} GB: record fewer "
                             "variables, a shorter run, or pass output= (a result file) or an observer and no result") from None

    def rows(self, block) -> None:
        _, block = self.kept.take(block)
        self.array[self.count:self.count + len(block)] = block
        self.count += len(block)

    def finished(self, result) -> None:
        if self.kept.held is not None:
            self.array[self.count] = self.kept.held[1]
            self.count += 1


def simulate(system: str | os.PathLike | System, stop_time: float | None = None, step: float | None = None,
             parameters: dict | None = None, record: list[str] | None = None, algorithm=None,
             start_time: float | None = None, observers=(), output_interval: float | None = None,
             progress: bool = True, output: str | os.PathLike | None = None, interface: str | dict | None = None,
             solver: str | dict | None = None) -> SimulationResult:
    """Co-simulate ``system`` with a fixed communication step; return what was recorded.

    Parameters
    ----------
    system : str, os.PathLike or System
        An ``.ssp`` archive, a ``SystemStructure.ssd`` file, a folder holding one, one ``.fmu``
        (run alone as ``fmpy.simulate_fmu`` runs it: its DefaultExperiment, its outputs recorded,
        the instance named by its model identifier, so its columns are "Model.variable"), or a
        System (which is left unchanged: the arguments below apply to a copy).
    stop_time : float, optional
        End of the run, s; a whole number of steps after the start time.  Default: the system's.
    step : float, optional
        Communication step, s, > 0.  Default: the system's.
    parameters : dict, optional
        Overrides ``{"instance.variable": value}`` of parameters and unconnected inputs, set
        before initialization ends.  Real: a finite number; Integer: a whole number in the
        fmi2Integer range; Boolean: True or False; String: a str.  NumPy scalars count as the
        Python values they hold.
    record : list of str, optional
        What to record: "instance.variable" names (any causality) or shell patterns over the
        outputs ("plant.*").  Default: every output.
    algorithm : str or an algorithm object, optional
        A name of ``cosim.master.algorithms.registry()`` with any options, as ``--algorithm``
        takes it ("jacobi", "gauss-seidel:order=plant,controller"; ``cosim run --help`` lists
        them).  Default: the system's own (an SSP written with one names it), else
        "ordered-jacobi" (the exchange in the order of the direct feedthrough); an object of your own (a
        ``cosim.master.algorithms.FixedStep``, see Extending) runs as it says.
    start_time : float, optional
        Start of the run, s.  Default: the system's.
    observers : sequence of Observer, optional
        Also told of the run (a ResultFile, a progress bar, ...).
    output_interval : float, optional
        Keep a row every ``output_interval`` s from the start, and the last row in any case; a
        whole multiple of the step.  Default: every communication point (``--output-interval``
        of the command line).
    progress : bool
        True (the default): a progress bar where one can be seen, once the run has lasted half a
        second: the notebook's own in Jupyter, one line on stderr when it is a terminal, none
        elsewhere; False: none.
    output : str or os.PathLike, optional
        Also write the rows returned to this file as they are computed, in the format its suffix
        names: ``.csv`` (as ``cosim run --output`` writes it) or ``.mat`` (the Dymola/OpenModelica
        result file: parameters in data_1, the rest in data_2, names, units and descriptions from
        the FMUs).  The file appears whole when the run ends, with every row before a failure.
    interface : str or dict, optional
        "cs" (co-simulation) or "me" (model exchange) for every FMU, or ``{"instance": "me"}``.
        Default: the system's (an SSP's ``implementation``), else co-simulation where an FMU
        offers it and model exchange where it offers only that.
    solver : str or dict, optional
        What integrates a model exchange FMU between communication points, as ``--solver``
        takes it: a name of ``cosim.master.solvers.registry()`` with any options ("cvode:rtol=1e-8",
        "rk4:step=1e-4", "euler"), for every model exchange FMU or as ``{"instance": spec}``.
        Default: "cvode" with FMPy's settings.

    Returns
    -------
    SimulationResult
        A structured array (a numpy.ndarray), one element per communication point: ``time`` (s)
        and one field per recorded "instance.variable", typed as the variable is (float64, int32,
        bool, object for String), as ``fmpy.simulate_fmu`` returns its results.  When the run
        ended early without an error (an FMU asked to terminate: the last row is at its last
        successful time, as FMPy records it), ``stopped`` says why, ``terminated`` is True, and
        an ``EndedEarly`` warning says so too.  ``messages``: what the FMUs logged at
        fmi2Warning or worse, each distinct message once with its count, also told (after the
        run, however it ended) to the ``cosim.fmu`` logger, which Python shows on stderr unless
        configured otherwise.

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
    if output is not None:  # before anything is loaded
        output = check_writable(output, "output")
        formats.for_path(output, "output")
    if isinstance(system, System):
        return _run(system, stop_time, step, parameters, record, algorithm, start_time, observers, output_interval, progress, output,
                    interface, solver)
    from .ssp import open_system

    with open_system(system) as opened:
        return _run(opened, stop_time, step, parameters, record, algorithm, start_time, observers, output_interval, progress, output,
                    interface, solver)


def _per_instance(chosen, what: str) -> dict:
    """``interface=`` or ``solver=`` as the System holds it: {instance or "*": value}."""
    if chosen is None:
        return {}
    if isinstance(chosen, str):
        return {"*": chosen}
    if isinstance(chosen, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in chosen.items()):
        return dict(chosen)
    raise UsageError(f"{what}={chosen!r} must be a str or a dict of instance names to str")


def _run(system: System, stop_time, step, parameters, record, algorithm, start_time, observers, output_interval,
         progress: bool, output, interface, solver) -> SimulationResult:
    from .progress import Progress
    from .recording import ResultFile

    system = system.override(start_time=start_time, stop_time=stop_time, step=step, parameters=parameters)
    if interface is not None or solver is not None:
        system = system.copy(interfaces={**system.interfaces, **_per_instance(interface, "interface")},
                             solvers={**system.solvers, **_per_instance(solver, "solver")})
    every = interval_steps(output_interval, system.step, ("output_interval", "the step"))
    if output is not None:
        observers = [*observers, ResultFile(output, every)]
    with Master(system, algorithm=algorithm, record=record) as master:
        dtypes = [np.float64] + [_dtype(kind) for kind in master.column_kinds]
        columns = _Columns(np.dtype(list(zip(master.columns, dtypes))), every)
        try:
            with Progress(enabled=progress, note=False) as bar:
                result = master.run([*observers, columns, bar], keep_rows=False)
        finally:  # a failed run's messages too: they say what led to it
            _tell(master.messages())
    array = columns.array[:columns.count].view(SimulationResult)
    array.stopped, array.terminated, array.messages = result.stopped, result.terminated, tuple(master.messages())
    if result.stopped:
        warnings.warn(f"the run ended early: {result.stopped}", EndedEarly, stacklevel=3)
    return array
