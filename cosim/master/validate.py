"""`cosim validate`: FMPy's checks of an FMU plus ours, in two kinds.

Errors break the FMI standard or make the FMU unusable: an unsafe archive or XML, what FMPy's
validator finds (schema, units that are not defined, ...), neither interface offered, and - run,
not read - an FMU that does not instantiate, initialize or step (its co-simulation interface),
or integrate through its events (its model exchange interface, by explicit Euler at the
default experiment's step), or that claims canGetAndSetFMUstate (canSerializeFMUstate) and does
not restore a saved (serialized) state exactly.  FMI 2.0 and FMI 3.0 FMUs alike: FMPy's
validator knows both schemas.

Warnings are what we recommend and the standard allows: output dependencies stated (without them
an importer assumes every input feeds every output, and a plant-controller pair looks like an
algebraic loop), a description on every variable, a DefaultExperiment with a stepSize.  Our own
FMUs are held to both (``--strict``).

The dynamic checks run the FMU's own code, so they run in a child process with a time limit: an
FMU that crashes, aborts, hangs or ends its process is an error naming the signal, the time limit
or the exit code, and the static findings still stand.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from .archive import extract_archive, parse_xml, remove_temporary, temporary_folder
from .errors import CosimError

DYNAMIC_TIMEOUT = 60.0  # s: instantiating, initializing and 20 steps of any sane FMU take far less


def static_errors(path: str | Path) -> list[str]:
    from fmpy import read_model_description  # here: the command line reads DYNAMIC_TIMEOUT at every start
    from fmpy.validation import validate_fmu

    work = temporary_folder("cosim-validate-")
    try:  # untrusted: a safe archive and XML without DTD or entities before FMPy reads it
        extract_archive(path, work, required="modelDescription.xml")
        parse_xml(Path(work) / "modelDescription.xml", shown=f"{str(path)!r}: modelDescription.xml")
    except CosimError as exc:
        return [str(exc)]
    finally:
        remove_temporary(work)
    errors = list(validate_fmu(str(path)))
    if errors:
        return errors
    md = read_model_description(str(path))
    if md.coSimulation is None and md.modelExchange is None:
        errors.append("offers neither a co-simulation nor a model exchange interface")
    defined = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        if v.unit and v.unit not in defined:
            errors.append(f"variable {v.name!r}: unit {v.unit!r} is not in UnitDefinitions")
    return errors


def warnings(path: str | Path) -> list[str]:
    """What we recommend beyond the standard (read an FMU without static errors only)."""
    from fmpy import read_model_description

    md = read_model_description(str(path))
    found = []
    has_inputs = any(v.causality == "input" for v in md.modelVariables)
    for u in md.outputs:
        if u.dependencies is None and has_inputs:  # without inputs there is nothing to assume
            found.append(f"output {u.variable.name!r} declares no dependencies: importers will assume it depends on every input")
    for v in md.modelVariables:
        if not v.description:
            found.append(f"variable {v.name!r} has no description")
    if md.defaultExperiment is None or md.defaultExperiment.stepSize is None:
        found.append("no DefaultExperiment with a stepSize")
    return found


def dynamic_errors(path: str | Path, steps: int = 10, timeout: float = DYNAMIC_TIMEOUT) -> list[str]:
    """The dynamic checks of ``_dynamic``, in a child process that has ``timeout`` seconds."""
    package_root = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (package_root, os.environ.get("PYTHONPATH")) if p)}
    code = "import json, sys; from cosim.master.validate import _dynamic; print(json.dumps(_dynamic(sys.argv[1], int(sys.argv[2]))))"
    what = f"its dynamic checks (instantiate, initialize, {steps} steps, a state restored)"
    try:
        done = subprocess.run([sys.executable, "-c", code, str(Path(path).absolute()), str(steps)], capture_output=True, text=True,
                              timeout=timeout, env=env, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return [f"{what} did not finish within {timeout:g} s: the FMU hangs"]
    said = done.stderr.strip().splitlines()
    tail = f"; its last words: {said[-1]}" if said else ""
    if done.returncode < 0:
        try:
            name = signal.Signals(-done.returncode).name
        except ValueError:
            name = f"signal {-done.returncode}"
        return [f"the FMU's code killed the process running {what} with {name}{tail}"]
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        return [f"the process running {what} ended with exit code {done.returncode} before reporting{tail}"]
    try:
        return json.loads(lines[-1])
    except ValueError:
        return [f"the process running {what} reported nothing readable: {lines[-1][:200]!r}"]


def _dynamic(path: str | Path, steps: int = 10) -> list[str]:
    """The dynamic checks of each interface the FMU offers, each problem naming the interface
    when it offers both."""
    from fmpy import read_model_description

    md = read_model_description(str(path))
    step = float(md.defaultExperiment.stepSize) if md.defaultExperiment and md.defaultExperiment.stepSize else 1e-3
    both = md.coSimulation is not None and md.modelExchange is not None
    problems = []
    for part, check, said in ((md.coSimulation, _co_simulation, "co-simulation"), (md.modelExchange, _model_exchange, "model exchange")):
        if part is not None:
            problems += [f"{said}: {problem}" if both else problem for problem in check(path, md, steps, step)]
    return problems


def _with_log(exc: CosimError) -> str:
    """A failed check's problem: the error, and beneath it what the FMU logged of it (a traceback included)."""
    logged = getattr(exc, "logged", "")
    return str(exc) + ("".join(f"\n    {line}" for line in logged.splitlines()) if logged != getattr(exc, "detail", "") else "")


def _model_exchange(path, md, steps: int, step: float) -> list[str]:
    """Instantiate the model exchange interface, initialize, integrate ``steps`` steps by
    explicit Euler through its events."""
    from . import solvers
    from .component import Component
    from .status import Status

    try:
        comp = Component(md.modelExchange.modelIdentifier, path, "me", solvers.make("euler"))
    except CosimError as exc:
        return [f"its dynamic checks cannot run: {exc}"]
    try:
        comp.instantiate(0.0, steps * step)
        comp.end_initialization()
        step_once = comp.step_function()
        for k in range(steps):
            status = step_once(None, k * step, step, True)
            if status > Status.WARNING:
                if comp.discard_details()[0] and status == Status.DISCARD and not comp.log.errors:
                    break  # it asked to end the simulation: a model may
                raise comp.step_error(status, k * step)
        return []
    except CosimError as exc:
        return [_with_log(exc)]
    finally:
        comp.free()


def _co_simulation(path, md, steps: int, step: float) -> list[str]:
    """Instantiate the co-simulation interface, initialize with the start values, step; check a
    saved state restores exactly, and a serialized one too where the FMU says it can serialize
    (FMI 2.0 or 3.0 alike)."""
    from .component import Component

    try:
        comp = Component(md.coSimulation.modelIdentifier, path, "cs")  # named as `cosim run` names a lone FMU's instance
    except CosimError as exc:  # a binary for another machine, say: the static checks ran, these cannot
        return [f"its dynamic checks cannot run: {exc}"]
    outputs = [v for v in comp.outputs if v.kind is not None and v.kind.family == "Float64"]
    problems = []
    try:
        comp.instantiate(0.0, steps * step)
        comp.end_initialization()
        for k in range(steps // 2):
            comp.time = k * step
            comp.call("doStep", k * step, step, True)
        if md.coSimulation.canGetAndSetFMUstate:
            state = comp.call("getFMUState")
            serialize = bool(md.coSimulation.canSerializeFMUstate)
            first = _run(comp, outputs, steps // 2, steps, step, restored_after=True)
            comp.call("setFMUState", state)
            again = _run(comp, outputs, steps // 2, steps, step, restored_after=serialize)
            if first != again:
                problems.append("canGetAndSetFMUstate: stepping again from a restored state gave different outputs")
            if serialize:
                data = comp.call("serializeFMUState", state)
                restored = comp.call(comp.standard.deserialize, data)
                comp.call("setFMUState", restored)
                if _run(comp, outputs, steps // 2, steps, step, restored_after=False) != first:
                    problems.append("canSerializeFMUstate: stepping again from a serialized and restored state gave different outputs")
                comp.call("freeFMUState", restored)
            comp.call("freeFMUState", state)
    except CosimError as exc:
        problems.append(_with_log(exc))
    finally:
        comp.free()
    return problems


def _run(comp, outputs, start: int, stop: int, step: float, restored_after: bool) -> list[float]:
    """Steps ``start`` to ``stop``, the Float64 outputs after each; ``restored_after``: the state
    of ``start`` is set again after them, so no step past it may be told that no earlier state
    will be set (noSetFMUStatePriorToCurrentPoint, the standard's promise to the FMU)."""
    values = []
    vrs = [v.value_reference for v in outputs]
    count = sum(v.size for v in outputs)
    for k in range(start, stop):
        comp.time = k * step
        comp.call("doStep", k * step, step, not restored_after or k == start)
        if outputs:
            values.extend(comp.standard.floats(comp.call, vrs, count))
    return values


def problems(path: str | Path, dynamic: bool = True, timeout: float = DYNAMIC_TIMEOUT) -> tuple[list[str], list[str]]:
    """(errors, warnings) of the FMU at ``path``; ``dynamic``: run its code too (in a child
    process with ``timeout`` seconds)."""
    errors = static_errors(path)
    if errors:
        return errors, []
    return (dynamic_errors(path, timeout=timeout) if dynamic else []), warnings(path)
