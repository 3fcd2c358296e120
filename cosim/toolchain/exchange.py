"""The model exchange interface of a user's FMU (`cosim build-fmu`): a pythonfmu model that
names its continuous states gets one beside its co-simulation interface, served by our libraries
(cosim/runtime/shim/python_slave_exchange.inc calls its methods by PythonFMU3's names).

The model says it in two class attributes, read from the model the builder instantiated, as
``output_dependencies`` is (structure.py):

    class Ball(Fmi2Slave):
        continuous_states = {"h": "der(h)", "v": "der(v)"}   # each state -> its derivative, both Real variables
        event_indicators = ("h",)                             # the variable each of get_event_indicators' values is

and the methods the slave library calls: ``get_continuous_states()``,
``set_continuous_states(values)``, ``get_continuous_state_derivatives()`` (each a list in the
states' order), ``get_event_indicators()`` (when there are any), and where it needs them
``set_time(t)`` (else its attribute ``time`` is set), ``update_discrete_states()``,
``enter_event_mode()``, ``enter_continuous_time_mode()``, ``completed_integrator_step()``,
``get_nominals_of_continuous_states(n)``.  The description then has ModelExchange (the same
model identifier and library), each derivative's ``derivative`` attribute, ModelStructure's
Derivatives, the derivatives (and the states not given exactly) among the InitialUnknowns, and
``numberOfEventIndicators``.  ``event_indicators`` may also be a count (default 0): FMI 2.0 counts
them, but FMI 3.0 names each one's variable (its ModelStructure's EventIndicator), so an FMI 3.0
build asks for the names.  The FMI 2.0 description carries the names to the FMI 3.0 translation
(fmi3.py) in a vendor annotation of ours (``TOOL``).  A model without ``continuous_states`` stays
co-simulation only.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

from fmu_glue.slave import insert_model_exchange

from ..master.errors import UsageError

STATES, INDICATORS = "continuous_states", "event_indicators"
NEEDED = ("get_continuous_states", "set_continuous_states", "get_continuous_state_derivatives")
METHODS = (*NEEDED, "get_event_indicators", "completed_integrator_step")
"""What the builder's probe reports of the model: which of these methods it has."""
TOOL = "apidsm-cosim"
"""The VendorAnnotations Tool that names the event indicators' variables: <EventIndicator name="h"/> each."""


def checked(exchange: dict, variables: list, where: str) -> tuple[dict[str, str], int, tuple[str, ...]]:
    """(states -> derivatives, the count of event indicators, their variables' names where the
    model names them) the model declares, or a UsageError naming the entry, its value and the
    rule; ``variables``: the ScalarVariables."""
    declared, indicators, methods = exchange.get(STATES), exchange.get(INDICATORS, 0), exchange.get("methods", [])
    real = {v.get("name"): v for v in variables if v[0].tag == "Real"}
    example = "{'h': 'der(h)'}, each a Real variable of the model"
    if not isinstance(declared, dict) or not declared:
        raise UsageError(f"{where}: {STATES} is {declared!r}: it maps each continuous state's name to its derivative's, e.g. {example}")
    for state, derivative in declared.items():
        for name, what in ((state, "state"), (derivative, "derivative")):
            if not isinstance(name, str) or name not in real:
                raise UsageError(f"{where}: {STATES} names the {what} {name!r}, which is not a Real variable of the model (its Real "
                                 f"variables: {', '.join(real) or 'none'})")
            if real[name].get("variability", "continuous") != "continuous":
                raise UsageError(f"{where}: {STATES}: the {what} {name!r} has variability {real[name].get('variability')!r}; a "
                                 "continuous state and its derivative are continuous")
        if real[derivative].get("causality") in ("input", "parameter", "calculatedParameter"):
            raise UsageError(f"{where}: {STATES}: the derivative {derivative!r} has causality {real[derivative].get('causality')!r}; "
                             "the model computes a derivative (a local or an output)")
    if len(set(declared.values())) != len(declared):
        raise UsageError(f"{where}: {STATES} gives two states one derivative: {declared!r}")
    names: tuple[str, ...] = ()
    if isinstance(indicators, (list, tuple)):
        names = tuple(indicators)
        unknown = [n for n in names if not isinstance(n, str) or n not in real]
        if unknown:
            raise UsageError(f"{where}: {INDICATORS} names {unknown[0]!r}, which is not a Real variable of the model")
        indicators = len(names)
    elif isinstance(indicators, bool) or not isinstance(indicators, int) or indicators < 0:
        raise UsageError(f"{where}: {INDICATORS} is {indicators!r}: the names of the variables get_event_indicators returns, "
                         "e.g. ('h',), or how many it returns")
    missing = [m for m in (*NEEDED, *(("get_event_indicators",) if indicators else ())) if m not in methods]
    if missing:
        raise UsageError(f"{where}: the model declares {STATES} but has no {', '.join(missing)}: a host integrating it calls "
                         f"{'them' if len(missing) > 1 else 'it'} (docs/own-model.md, model exchange)")
    return declared, indicators, names


def with_model_exchange(description: bytes, exchange: dict | None, where: str = "the model") -> bytes:
    """The FMI 2.0 modelDescription.xml (its InitialUnknowns complete) with the model exchange
    interface the model declares; unchanged when it declares none."""
    if not exchange or exchange.get(STATES) is None:
        return description
    root = ET.fromstring(description)
    variables = list(root.find("ModelVariables"))
    states, indicators, names = checked(exchange, variables, where)
    index = {v.get("name"): i for i, v in enumerate(variables, start=1)}
    insert_model_exchange(root, completed_step_needed="completed_integrator_step" in exchange.get("methods", []))
    root.set("numberOfEventIndicators", str(indicators))
    for state, derivative in states.items():
        variables[index[derivative] - 1][0].set("derivative", str(index[state]))
    structure = root.find("ModelStructure")
    derivatives = ET.Element("Derivatives")
    for derivative in states.values():
        ET.SubElement(derivatives, "Unknown", index=str(index[derivative]))
    outputs = structure.find("Outputs")
    structure.insert(list(structure).index(outputs) + 1 if outputs is not None else 0, derivatives)
    initial = structure.find("InitialUnknowns")
    if initial is None:
        initial = ET.SubElement(structure, "InitialUnknowns")
    listed = {int(u.get("index")) for u in initial}
    unknown = {index[d] for d in states.values()} | {index[s] for s in states if variables[index[s] - 1].get("initial", "calculated")
                                                     in ("approx", "calculated") and variables[index[s] - 1].get("causality") != "input"}
    for k in sorted(unknown - listed):
        ET.SubElement(initial, "Unknown", index=str(k))
    initial[:] = sorted(initial, key=lambda u: int(u.get("index")))
    if names:  # for the FMI 3.0 translation; where the standard puts a tool's own: after the DefaultExperiment, before the variables
        annotations = root.find("VendorAnnotations")
        if annotations is None:
            annotations = ET.Element("VendorAnnotations")
            root.insert(list(root).index(root.find("ModelVariables")), annotations)
        tool = ET.SubElement(annotations, "Tool", name=TOOL)
        for name in names:
            ET.SubElement(tool, "EventIndicator", name=name)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def event_indicator_names(md2) -> list[str] | None:
    """The event indicators' variables an FMI 2.0 description (an ElementTree element) of ours
    names, or None where it names none."""
    for tool in md2.findall("VendorAnnotations/Tool"):
        if tool.get("name") == TOOL and tool.find("EventIndicator") is not None:
            return [e.get("name") for e in tool.findall("EventIndicator")]
    return None
