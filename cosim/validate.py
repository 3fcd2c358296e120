"""`cosim validate`: FMPy's checks of an FMU plus ours.

Ours are what an importer of a co-simulation FMU relies on beyond the schema: a safe archive,
output dependencies stated (without them every input is assumed to feed every output and a
plant-controller pair looks like an algebraic loop), a description on every variable, units
that are defined, a DefaultExperiment, and - run, not read - that the FMU instantiates,
initializes, steps, and, where it claims canGetAndSetFMUstate, restores a saved state exactly.
"""
from __future__ import annotations

from pathlib import Path

from fmpy import read_model_description
from fmpy.validation import validate_fmu

from .archive import extract_archive, parse_xml, remove_temporary, temporary_folder
from .errors import CosimError


def static_problems(path: str | Path) -> list[str]:
    work = temporary_folder("cosim-validate-")
    try:  # untrusted: a safe archive and XML without DTD or entities before FMPy reads it
        extract_archive(path, work, required="modelDescription.xml")
        parse_xml(Path(work) / "modelDescription.xml")
    except CosimError as exc:
        return [str(exc)]
    finally:
        remove_temporary(work)
    problems = list(validate_fmu(str(path)))
    if problems:
        return problems
    md = read_model_description(str(path))
    if md.coSimulation is None:
        problems.append("not a co-simulation FMU")
    for u in md.outputs:
        if u.dependencies is None:
            problems.append(f"output {u.variable.name!r} declares no dependencies: importers will assume it depends on every input")
    for v in md.modelVariables:
        if not v.description:
            problems.append(f"variable {v.name!r} has no description")
    defined = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        if v.unit and v.unit not in defined:
            problems.append(f"variable {v.name!r}: unit {v.unit!r} is not in UnitDefinitions")
    if md.defaultExperiment is None or md.defaultExperiment.stepSize is None:
        problems.append("no DefaultExperiment with a stepSize")
    return problems


def dynamic_problems(path: str | Path, steps: int = 10) -> list[str]:
    """Instantiate, initialize with the start values, step; check a saved state restores exactly."""
    from .component import Component

    md = read_model_description(str(path))
    step = float(md.defaultExperiment.stepSize) if md.defaultExperiment and md.defaultExperiment.stepSize else 1e-3
    comp = Component("validate", path)
    outputs = [v for v in comp.outputs if v.type == "Real"]
    problems = []
    try:
        comp.instantiate(0.0, steps * step)
        comp.call("exitInitializationMode")
        for k in range(steps // 2):
            comp.time = k * step
            comp.call("doStep", k * step, step, True)
        if md.coSimulation.canGetAndSetFMUstate:
            state = comp.call("getFMUstate")
            first = _run(comp, outputs, steps // 2, steps, step)
            comp.call("setFMUstate", state)
            again = _run(comp, outputs, steps // 2, steps, step)
            comp.call("freeFMUstate", state)
            if first != again:
                problems.append("canGetAndSetFMUstate: stepping again from a restored state gave different outputs")
    except CosimError as exc:
        problems.append(str(exc))
    finally:
        comp.free()
    return problems


def _run(comp, outputs, start: int, stop: int, step: float) -> list[float]:
    values = []
    for k in range(start, stop):
        comp.time = k * step
        comp.call("doStep", k * step, step, True)
        values.extend(comp.call("getReal", [v.value_reference for v in outputs]))
    return values


def problems(path: str | Path) -> list[str]:
    found = static_problems(path)
    return found if found else dynamic_problems(path)
