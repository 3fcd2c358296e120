"""The ModelStructure of a user's FMU (`cosim build-fmu`): what its outputs depend on.

pythonfmu writes an FMI 2.0 model's Outputs with no ``dependencies`` (FMI 2.0 reads that as "on
every input") and no InitialUnknowns; PythonFMU3 writes an FMI 3.0 model's Output and
InitialUnknown elements the same way.  A model that knows better says so in one class attribute,
read from the model the builder instantiated:

    class DCMotor(Fmi2Slave):
        output_dependencies = {"omega": (), "current": ()}   # states: no input reaches them at once

    class SpeedPI(Fmi2Slave):
        output_dependencies = {"V": ("omega",)}              # V = kp e + ki x, e = omega_ref - omega

each named output mapped to the inputs it depends on at the same instant (``()``: none, no direct
feedthrough).  A class attribute, as pythonfmu's own ``description``, ``author`` and
``default_experiment`` are (it reads them by ``getattr``, class or instance), leaves the script a
valid pythonfmu model for ``pythonfmu build``, which ignores it; a decorator would have to come
from a package of ours, which the script could then not be built without.  An output it does not
name keeps "every input".  In initialization mode a named output depends on its inputs and on
every parameter, as our own FMUs declare (fmu_glue.slave): written out, since a tool reads no
attribute as "every known" and then reports an algebraic loop at initialization (OMSimulator
does)."""
from __future__ import annotations

import xml.etree.ElementTree as ET

from ..master.errors import UsageError

ATTRIBUTE = "output_dependencies"


def with_initial_unknowns(description: bytes) -> bytes:
    """pythonfmu's modelDescription.xml with the ModelStructure's InitialUnknowns it leaves out:
    every output whose initial is approx or calculated (calculated when unsaid, as the standard
    has it for an output) and every calculatedParameter, in index order, each depending on every
    known (no dependencies given: nothing is claimed that the model does not say).  A description
    that has InitialUnknowns is left as it is."""
    root = ET.fromstring(description)
    structure = root.find("ModelStructure")
    if structure is None or structure.find("InitialUnknowns") is not None:
        return description
    unknowns = []
    for index, variable in enumerate(root.iter("ScalarVariable"), start=1):
        causality, initial = variable.get("causality"), variable.get("initial")
        if (causality == "output" and (initial or "calculated") in ("approx", "calculated")) or causality == "calculatedParameter":
            unknowns.append(index)
    if not unknowns:
        return description
    element = ET.Element("InitialUnknowns")
    element.text, element.tail = "\n\t\t\t", "\n\t"
    for k, index in enumerate(unknowns):
        ET.SubElement(element, "Unknown", index=str(index)).tail = "\n\t\t" if k == len(unknowns) - 1 else "\n\t\t\t"
    place = max((i for i, child in enumerate(structure) if child.tag in ("Outputs", "Derivatives")), default=-1) + 1
    if place > 0:
        structure[place - 1].tail = "\n\t\t"
    structure.insert(place, element)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def checked(declared, outputs: list[str], inputs: list[str], where: str) -> dict[str, tuple[str, ...]]:
    """``declared`` (the model's output_dependencies, as JSON brought it from the builder) as
    {output: inputs}, or a UsageError naming the entry, its value and the rule."""
    rule = f"{ATTRIBUTE} maps an output's name to the names of the inputs it depends on at the same instant, e.g. " \
           f"{{{(outputs or ['y'])[0]!r}: ({(inputs or ['u'])[0]!r},)}}, () for none"
    if not isinstance(declared, dict):
        raise UsageError(f"{where}: {ATTRIBUTE} is {declared!r}: {rule}")
    out = {}
    for output, depends in declared.items():
        if output not in outputs:
            raise UsageError(f"{where}: {ATTRIBUTE} names {output!r}, which is not an output of the model (its outputs: "
                             f"{', '.join(outputs) or 'none'})")
        if not isinstance(depends, list) or not all(isinstance(name, str) for name in depends):
            raise UsageError(f"{where}: {ATTRIBUTE}[{output!r}] is {depends!r}: {rule}")
        for name in depends:
            if name not in inputs:
                raise UsageError(f"{where}: {ATTRIBUTE}[{output!r}] names {name!r}, which is not an input of the model (its "
                                 f"inputs: {', '.join(inputs) or 'none'})")
        out[output] = tuple(dict.fromkeys(depends))
    return out


def with_dependencies(description: bytes, declared, where: str) -> bytes:
    """The modelDescription.xml (FMI 2.0 with its InitialUnknowns, or FMI 3.0) with the
    dependencies ``declared`` (None: the model declares none, and the description stays)."""
    if declared is None:
        return description
    root = ET.fromstring(description)
    fmi3 = root.get("fmiVersion", "").startswith("3.")
    variables = list(root.find("ModelVariables"))
    # FMI 2.0 refers to a variable by its index (from 1), FMI 3.0 by its value reference
    key = {v.get("name"): v.get("valueReference") if fmi3 else str(i) for i, v in enumerate(variables, start=1)}
    of = {causality: [v.get("name") for v in variables if v.get("causality") == causality] for causality in ("output", "input")}
    depends = checked(declared, of["output"], of["input"], where)
    parameters = [v.get("name") for v in variables if v.get("causality") == "parameter"]
    name_of = {k: name for name, k in key.items()}
    structure = root.find("ModelStructure")
    parts = (("Output", False), ("InitialUnknown", True)) if fmi3 else (("Outputs/Unknown", False), ("InitialUnknowns/Unknown", True))
    for path, initial in parts:
        for unknown in structure.findall(path):
            name = name_of[unknown.get("valueReference" if fmi3 else "index")]
            if name in depends:
                knowns = (*depends[name], *parameters) if initial else depends[name]
                unknown.set("dependencies", " ".join(sorted({key[k] for k in knowns}, key=int)))
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
