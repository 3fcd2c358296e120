"""The FMI 3.0 modelDescription.xml of one of our FMUs, translated from its FMI 2.0 one.

One slave class describes each FMU (fmu_glue.slave.Slave.to_xml, from the same field metadata);
this module only re-says it in FMI 3.0's words, so the two standards' FMUs cannot drift apart:
the same names, value references, units, descriptions, start values, min/max, DefaultExperiment
and dependencies.

- ScalarVariable + Real/Integer/Boolean/String become Float64/Int32/Boolean/String, the type
  element's attributes moving onto the variable (a String's start as its <Start> element, as
  FMI 3.0 has it).
- Every variable stays a scalar under its 2.0 name (``q[1]``, ``tau[2]``): SSP connections,
  OMSimulator, Simulink's FMU block and fmusim's start values address scalars, and a user moving
  from 2.0 finds every name again.  (An FMI 3.0 array ``q`` of two would have given hosts one
  name where they need two, and the names would differ between the standards.)
- ``time`` is declared as the independent variable (FMI 3.0 asks for exactly one).
- ModelStructure lists Output and InitialUnknown by value reference (FMI 2.0 used indices), with
  the same dependencies.
- CoSimulation declares state saving and its serialization (the state is the slave's JSON,
  fmu_glue.slave.Slave._fmu_state_to_bytes), no event mode and no early return.
- A model with continuous states (its FMI 2.0 description has ModelExchange) gets FMI 3.0's
  ModelExchange, each derivative's ``derivative`` attribute naming its state by value reference,
  and the ModelStructure's ContinuousStateDerivative elements.
"""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from fmu_glue.units import unit_definitions

from ..master.errors import UsageError
from .exchange import event_indicator_names

TIME_VALUE_REFERENCE = 1_000_000
"""The independent variable ``time`` (FMI 3.0 asks for one): a value reference beyond the slave's,
served by the FMI 3.0 library itself (fmi3_front.c: it knows the time it stepped to)."""
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration"}
ROOT_ATTRIBUTES = ("modelName", "description", "author", "version", "copyright", "license", "generationDateAndTime",
                   "variableNamingConvention")


def description(md2: Element, tool: str) -> Element:
    """The FMI 3.0 <fmiModelDescription> saying what ``md2`` (an FMI 2.0 one) says."""
    root = Element("fmiModelDescription", fmiVersion="3.0")
    for key in ROOT_ATTRIBUTES[:2]:
        if md2.get(key) is not None:
            root.set(key, md2.get(key))
    root.set("instantiationToken", "{" + md2.get("guid").strip("{}") + "}")
    for key in ROOT_ATTRIBUTES[2:]:
        if md2.get(key) is not None:
            root.set(key, md2.get(key))
    root.set("generationTool", tool)
    cs2 = md2.find("CoSimulation")
    me2 = md2.find("ModelExchange")
    if me2 is not None:
        SubElement(root, "ModelExchange", {
            "modelIdentifier": me2.get("modelIdentifier"),
            "needsExecutionTool": me2.get("needsExecutionTool", "false"),
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canGetAndSetFMUState": me2.get("canGetAndSetFMUstate", "false"),
            "canSerializeFMUState": me2.get("canSerializeFMUstate", "false"),
            "providesDirectionalDerivatives": "false",
            "providesAdjointDerivatives": "false",
            "needsCompletedIntegratorStep": "false" if me2.get("completedIntegratorStepNotNeeded") == "true" else "true",
            "providesEvaluateDiscreteStates": "false",
        })
    SubElement(root, "CoSimulation", {
        "modelIdentifier": cs2.get("modelIdentifier"),
        "needsExecutionTool": cs2.get("needsExecutionTool", "false"),
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": cs2.get("canGetAndSetFMUstate", "false"),
        "canSerializeFMUState": cs2.get("canSerializeFMUstate", "false"),
        "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false",
        "canHandleVariableCommunicationStepSize": cs2.get("canHandleVariableCommunicationStepSize", "false"),
        "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "false",
        "providesIntermediateUpdate": "false",
    })
    units = {unit.get("name") for unit in md2.findall("UnitDefinitions/Unit")} | {"s"}  # "s": time's
    root.append(unit_definitions(units))
    categories = md2.find("LogCategories")
    if categories is not None:
        copy = SubElement(root, "LogCategories")
        for category in categories:
            SubElement(copy, "Category", name=category.get("name"),
                       description=(category.get("description") or "").replace("fmi2", "fmi3"))
    experiment = md2.find("DefaultExperiment")
    if experiment is not None:
        root.append(experiment)
    variables = SubElement(root, "ModelVariables")
    SubElement(variables, "Float64", name="time", valueReference=str(TIME_VALUE_REFERENCE), causality="independent",
               variability="continuous", description="simulation time", unit="s")
    vr_of_index = {str(index): scalar.get("valueReference") for index, scalar in enumerate(md2.find("ModelVariables"), start=1)}
    for scalar in md2.find("ModelVariables"):
        kind = scalar[0]
        assert int(scalar.get("valueReference")) < TIME_VALUE_REFERENCE, "time's value reference is beyond every other"
        variable = SubElement(variables, TYPES[kind.tag])
        for key in ("name", "valueReference", "description", "causality", "variability", "initial"):
            if scalar.get(key) is not None:
                variable.set(key, scalar.get(key))
        if kind.get("derivative") is not None:  # FMI 2.0 names the state by its index, FMI 3.0 by its value reference
            variable.set("derivative", vr_of_index[kind.get("derivative")])
        for key in ("declaredType", "quantity", "unit", "displayUnit", "min", "max", "nominal", "start"):
            if kind.get(key) is None:
                continue
            if key == "start" and kind.tag == "String":  # FMI 3.0: a String's start is an element, <Start value="..."/>
                SubElement(variable, "Start", value=kind.get(key))
            else:
                variable.set(key, kind.get(key))
    structure = SubElement(root, "ModelStructure")
    structure2 = md2.find("ModelStructure")
    indicators = int(md2.get("numberOfEventIndicators", "0"))
    named = event_indicator_names(md2) or []
    if len(named) != indicators:
        raise UsageError(f"the model has {indicators} event indicators, and FMI 3.0 names the variable of each (its "
                         "ModelStructure's EventIndicator): event_indicators = ('h',) and the like, not a count")
    for part, tag in (("Outputs", "Output"), ("Derivatives", "ContinuousStateDerivative"), ("InitialUnknowns", "InitialUnknown")):
        for unknown in structure2.findall(f"{part}/Unknown"):
            attributes = {"valueReference": vr_of_index[unknown.get("index")]}
            if unknown.get("dependencies") is not None:
                attributes["dependencies"] = " ".join(vr_of_index[i] for i in unknown.get("dependencies").split())
            SubElement(structure, tag, attributes)
    vr_of_name = {scalar.get("name"): scalar.get("valueReference") for scalar in md2.find("ModelVariables")}
    for name in named:
        SubElement(structure, "EventIndicator", valueReference=vr_of_name[name])
    return root
