"""Systems in the standard SSP 1.0 form: ``SystemStructure.ssd`` alone, or a ``.ssp`` archive
holding it with the FMUs under ``resources/``.

Written so that libcosim and OMSimulator read it as it is: the prefixes ssd/ssc/ssv/osp exactly
(libcosim's parser matches them literally), model and system names that are identifiers
(OMSimulator's importer refuses others), a Connector for every input and output of each
component (a String one only where it is connected: OMSimulator reports an error for each it
meets), parameter values bound inline, connections only between connectors the SSD declares, and the communication step twice: as the OSP
FixedStepAlgorithm annotation of the DefaultExperiment (libcosim's, and where this module reads
it from) and as OpenModelica's FixedStepMaster annotation of the System (OMSimulator's; without
it its command line fails with "[NewSystem] internal error").  The stop time is the
DefaultExperiment's; OMSimulator's command line takes it only as --stopTime.  A system made for
one master algorithm (System.algorithm: Jacobi for a loop of direct feedthrough) names it in an
annotation of ours beside OSP's, which other tools skip (as SSP asks of unknown annotations;
libcosim steps as Jacobi does, and OMSimulator in dependency order, whatever it says).
"""
from __future__ import annotations

import contextlib
import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from .archive import extract_archive, parse_xml, read_fmu_description, remove_temporary, temporary_folder
from .errors import UsageError
from .files import AtomicFile
from .system import Connection, System

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
    "cosim": "urn:apidsm-cosim:ssp",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)
SSD = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
OSP_ANNOTATION = "com.opensimulationplatform"
OMS_ANNOTATION = "org.openmodelica"
COSIM_ANNOTATION = "org.apidsm-cosim"  # the master algorithm a system was exported for: ours to read, others' to ignore
IDENTIFIER = re.compile(r"[a-zA-Z][a-zA-Z0-9_]*")  # OMSimulator's rule for model and system names
_KINDS = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
SSP_TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration",  # FMI 2.0
             "Float64": "Real", "Float32": "Real", "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer",  # FMI 3.0
             "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer", "UInt64": "Integer",
             "Binary": "Binary"}
"""The SSP 1.0 type of a scalar variable of each FMI type an SSD carries (SSP 1.0 has no arrays
and no clocks: those are left out).  An Enumeration connector names its type, which the SSD's
Enumerations define with the FMU's items; a parameter of one is bound by its item's number as an
ssv:Integer (what FMI transfers, and what OMSimulator reads: it skips an ssv:Enumeration with an
error), and read from an ssv:Enumeration's item name too."""


IMPLEMENTATIONS = {"cs": "CoSimulation", "me": "ModelExchange"}
"""ssd:Component's implementation attribute of each interface ("any", the default: ours to choose)."""


def _ssp_type(v) -> str | None:
    return None if getattr(v, "shape", None) else SSP_TYPES.get(v.type)


def _q(tag: str) -> str:
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


# -- writing ---------------------------------------------------------------------------------
def _check_connections(system: System) -> None:
    """Every connection's ends are variables an SSD can declare as connectors; else a UsageError
    naming the connection (a file that connects what it never declares is refused by OMSimulator)."""
    for c in system.connections:
        for end in (c.src, c.dst):
            instance, variable = Connection.split(end)
            v = next((v for v in read_fmu_description(system.components[instance]).modelVariables if v.name == variable), None)
            if v is not None and not _ssp_type(v):
                what = "an array" if getattr(v, "shape", None) else f"of type {v.type}"
                raise UsageError(f"cannot write the connection {c.src} -> {c.dst} into an SSP: {end} is {what}, which SSP 1.0 "
                                 "connectors do not carry (Real, Integer, Boolean, String, Enumeration and Binary scalars do); run the system from "
                                 "the command line or the Python API instead")

class _Enumerations:
    """The SSD's Enumerations: each FMU's enumeration type under its own name, or under
    "instance.name" where another FMU has a type of that name with other items."""

    def __init__(self):
        self.items: dict[str, list[tuple[str, int]]] = {}
        self._named: dict[tuple[str, str], str] = {}

    def name(self, instance: str, v) -> str:
        declared = v.declaredType
        items = [(item.name, int(item.value)) for item in declared.items]
        key = (instance, declared.name)
        if key not in self._named:
            name = declared.name if self.items.get(declared.name, items) == items else f"{instance}.{declared.name}"
            self.items[name] = items
            self._named[key] = name
        return self._named[key]

    def write(self, root) -> None:
        if self.items:
            node = ET.SubElement(root, _q("ssd:Enumerations"))
            for name, items in self.items.items():
                enumeration = ET.SubElement(node, _q("ssc:Enumeration"), name=name)
                for item, value in items:
                    ET.SubElement(enumeration, _q("ssc:Item"), name=item, value=str(value))


def _item_name(v, value, where: str) -> str:
    """The name of the item of the enumeration variable ``v`` that ``value`` (its number, as
    text or not, or its name) is."""
    for item in v.declaredType.items:
        if value == item.name or (not isinstance(value, bool) and str(value).strip() == str(item.value)):
            return item.name
    names = ", ".join(f"{item.name!r} ({item.value})" for item in v.declaredType.items)
    raise UsageError(f"{where}: {value!r} is none of the items of {v.declaredType.name}: {names}")


def _hex(value, where: str) -> str:
    """A Binary value as ssv:Binary writes it: bytes, or text of hexadecimal digits."""
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).hex()
    try:
        return bytes.fromhex(str(value)).hex()
    except ValueError:
        raise UsageError(f"{where}: {value!r} is not a Binary's hexadecimal digits") from None


def _connector_type(connector, instance: str, v, enumerations: _Enumerations) -> None:
    kind = _ssp_type(v)
    if kind == "Enumeration":
        ET.SubElement(connector, _q("ssc:Enumeration"), name=enumerations.name(instance, v))
    elif kind == "Binary" and getattr(v, "mimeType", None):
        ET.SubElement(connector, _q("ssc:Binary"), {"mime-type": v.mimeType})
    else:
        ET.SubElement(connector, _q(f"ssc:{kind}"))


def _bound_value(parent, instance: str, v, value) -> None:
    """The ssv: element of the parameter ``v`` bound to ``value`` (an override, or its start
    value as fmpy read it from modelDescription.xml)."""
    kind, where = _ssp_type(v), f"{instance}.{v.name}"
    if kind == "Enumeration":  # by its item's number: OMSimulator binds only ssv:Real, ssv:Integer and ssv:Boolean
        name = _item_name(v, value, where)
        number = next(item.value for item in v.declaredType.items if item.name == name)
        ET.SubElement(parent, _q("ssv:Integer"), value=str(int(number)))
    elif kind == "Binary":
        ET.SubElement(parent, _q("ssv:Binary"), value=_hex(value, where))
    else:
        if isinstance(value, str) and kind != "String":
            value = _parse_value(kind, value, f"{where} start")
        ET.SubElement(parent, _q(f"ssv:{kind}"), value=_value_text(_KINDS[kind](value)))


def _value_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def ssd_text(system: System, sources: dict[str, str], name: str = "system") -> str:
    """The SystemStructure.ssd of ``system``; ``sources`` maps instance -> its FMU's path as
    written in the file.  Every parameter is bound: its start value, or the system's override."""
    if not IDENTIFIER.fullmatch(name):
        raise UsageError(f"system name {name!r} must be an identifier (a letter, then letters, digits or _)")
    _check_connections(system)
    connected = {end for c in system.connections for end in (c.src, c.dst)}
    enumerations = _Enumerations()
    interfaces = {}  # instance -> "cs" or "me", where its implementation attribute says one
    root = ET.Element(_q("ssd:SystemStructureDescription"), version="1.0", name=name)
    sysnode = ET.SubElement(root, _q("ssd:System"), name=name)
    elements = ET.SubElement(sysnode, _q("ssd:Elements"))
    for instance, path in system.components.items():
        md = read_fmu_description(path)
        comp = ET.SubElement(elements, _q("ssd:Component"), name=instance, type=FMU_TYPE, source=sources[instance])
        implementation = _implementation(system, instance, md)
        if implementation is not None:
            interfaces[instance] = implementation
            comp.set("implementation", IMPLEMENTATIONS[implementation])
        connectors = ET.SubElement(comp, _q("ssd:Connectors"))
        for v in md.modelVariables:
            if v.causality in ("input", "output") and _ssp_type(v) and (_ssp_type(v) != "String" or f"{instance}.{v.name}" in connected):
                connector = ET.SubElement(connectors, _q("ssd:Connector"), name=v.name, kind=v.causality)
                _connector_type(connector, instance, v, enumerations)
        parameters = []  # every override (parameters and start values of inputs), every other parameter's start
        for v in md.modelVariables:
            ref = f"{instance}.{v.name}"
            if _ssp_type(v) and ref in system.parameters:
                parameters.append((v, system.parameters[ref]))
            elif _ssp_type(v) and v.causality == "parameter" and v.start is not None:
                parameters.append((v, v.start))
        if parameters:
            bindings = ET.SubElement(comp, _q("ssd:ParameterBindings"))
            binding = ET.SubElement(bindings, _q("ssd:ParameterBinding"))
            values = ET.SubElement(binding, _q("ssd:ParameterValues"))
            pset = ET.SubElement(values, _q("ssv:ParameterSet"), version="1.0", name=f"{instance}-parameters")
            plist = ET.SubElement(pset, _q("ssv:Parameters"))
            for v, value in parameters:
                _bound_value(ET.SubElement(plist, _q("ssv:Parameter"), name=v.name), instance, v, value)
        if interfaces.get(instance) == "me":
            _solver_annotations(comp, instance, system.solver_of(instance))
    connections = ET.SubElement(sysnode, _q("ssd:Connections")) if system.connections else None  # the schema: none is no element
    for c in system.connections:
        (se, sc), (ee, ec) = Connection.split(c.src), Connection.split(c.dst)
        ET.SubElement(connections, _q("ssd:Connection"), startElement=se, startConnector=sc, endElement=ee, endConnector=ec)
    oms = ET.SubElement(ET.SubElement(sysnode, _q("ssd:Annotations")), _q("ssc:Annotation"), type=OMS_ANNOTATION)
    oms_annotations = ET.SubElement(oms, _q("oms:Annotations"))
    me = [instance for instance, interface in interfaces.items() if interface == "me"]
    for instance in me:  # OMSimulator's solver of each (its importer nests each in a system of its own)
        ET.SubElement(oms_annotations, _q("oms:SimulationInformation"), **_oms_solver(instance, system.solver_of(instance)))
    if not me:  # its older form, which its importer of model exchange FMUs refuses beside the newer
        information = ET.SubElement(oms_annotations, _q("oms:SimulationInformation"))
        ET.SubElement(information, _q("oms:FixedStepMaster"), description="oms-ma", stepSize=repr(system.step),
                      absoluteTolerance="0.0001", relativeTolerance="0.0001")
    enumerations.write(root)  # after the System, before the DefaultExperiment, as the schema orders them
    experiment = ET.SubElement(root, _q("ssd:DefaultExperiment"), startTime=repr(system.start_time), stopTime=repr(system.stop_time))
    annotations = ET.SubElement(experiment, _q("ssd:Annotations"))
    annotation = ET.SubElement(annotations, _q("ssc:Annotation"), type=OSP_ANNOTATION)
    algorithm = ET.SubElement(annotation, _q("osp:Algorithm"))
    ET.SubElement(algorithm, _q("osp:FixedStepAlgorithm"), baseStepSize=repr(system.step))
    if system.algorithm is not None:
        ours = ET.SubElement(annotations, _q("ssc:Annotation"), type=COSIM_ANNOTATION)
        ET.SubElement(ours, _q("cosim:Algorithm"), name=system.algorithm)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _implementation(system: System, instance: str, md) -> str | None:
    """"cs" or "me" where the component's interface is asked, or its FMU (described by ``md``)
    offers model exchange alone: what its implementation attribute says; else None ("any")."""
    from .component import chosen_interface

    asked = system.interface_of(instance)
    chosen = chosen_interface(md, asked)
    if asked is not None or chosen == "me":
        return asked if chosen is None else chosen
    return None


def _oms_solver(instance: str, spec: str | None) -> dict:
    """OMSimulator's SimulationInformation of a model exchange component's solver: its euler, or
    its cvode (for our cvode, and for rk4, which it has not), with our relative tolerance."""
    from . import solvers

    made = solvers.make(spec or solvers.DEFAULT)
    said = {"name": f"me_{instance}", "method": "euler" if made.name == "euler" else "cvode"}
    if getattr(made, "rtol", None) is not None and spec:
        said["tolerance"] = repr(made.rtol)
    return said


def _solver_annotations(comp, instance: str, spec: str | None) -> None:
    """A model exchange component's annotations: OMSimulator's name of its solver, and ours, the
    spec exactly (which OMSimulator's two solvers cannot all say)."""
    annotations = ET.SubElement(comp, _q("ssd:Annotations"))
    oms = ET.SubElement(ET.SubElement(annotations, _q("ssc:Annotation"), type=OMS_ANNOTATION), _q("oms:Annotations"))
    ET.SubElement(oms, _q("oms:SimulationInformation"), name=f"me_{instance}")
    if spec is not None:
        ET.SubElement(ET.SubElement(annotations, _q("ssc:Annotation"), type=COSIM_ANNOTATION), _q("cosim:Solver"), spec=spec)


def write_ssp(system: System, out: str | Path, name: str = "system") -> Path:
    """Write ``system`` as a .ssp archive with its FMUs inside (resources/<file>.fmu); the file
    appears whole or not at all.

    Parameters
    ----------
    system : System
        The system: its FMUs, connections (each end a variable an SSD declares: a Real, Integer,
        Boolean, String, Enumeration or Binary scalar), parameter values and experiment.
    out : str or Path
        The archive to write; its name ends in ``.ssp``.
    name : str
        The system's name in the archive, an identifier (a letter, then letters, digits or _), as
        OMSimulator asks (default "system").

    Returns
    -------
    Path
        ``out``.
    """
    out = Path(out)
    if out.suffix.lower() != ".ssp":
        raise UsageError(f"--out {str(out)!r}: an SSP archive must end in .ssp")
    sources, files = {}, {}
    for instance, path in system.components.items():
        entry = f"resources/{Path(path).name}"
        if entry in files and files[entry] != Path(path).resolve():
            raise UsageError(f"two different FMUs are both named {Path(path).name!r}")
        files[entry] = Path(path).resolve()
        sources[instance] = entry
    with AtomicFile(out, binary=True) as partial, zipfile.ZipFile(partial.file, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(SSD, ssd_text(system, sources, name))
        for entry, path in files.items():
            z.write(path, entry)
    return out


# -- reading ---------------------------------------------------------------------------------
def _parse_value(kind: str, text: str | None, where: str):
    if text is None:
        raise UsageError(f"{where}: the value attribute is missing")
    if kind == "String":
        return text
    try:
        if kind == "Boolean":
            if text not in ("true", "false", "1", "0"):
                raise ValueError
            return text in ("true", "1")
        return int(text) if kind == "Integer" else float(text)
    except ValueError:
        raise UsageError(f"{where}: {text!r} is not a valid {kind}") from None


def _attribute(node, name: str, where: str) -> str:
    value = node.get(name)
    if value is None:
        raise UsageError(f"{where}: attribute {name!r} is missing")
    return value


def _algorithm(annotation, where: str) -> str:
    from .algorithms import make

    node = annotation.find("cosim:Algorithm", NS)
    name = None if node is None else node.get("name")
    if name is None:
        raise UsageError(f"{where}: the {COSIM_ANNOTATION} annotation has no Algorithm name")
    make(name, f"{where}: the {COSIM_ANNOTATION} annotation's Algorithm name")  # refused here, before anything runs
    return name


def _solver(annotation, where: str) -> str:
    from .solvers import make

    spec = annotation.find("cosim:Solver", NS).get("spec")
    if not spec:
        raise UsageError(f"{where}: the {COSIM_ANNOTATION} annotation's Solver has no spec")
    make(spec, f"{where}: the {COSIM_ANNOTATION} annotation's Solver spec")
    return spec


READ_KINDS = (*_KINDS, "Enumeration", "Binary")


def _item_value(fmu: str, variable: str, item: str, where: str) -> int:
    """The number of the enumeration variable's item ``item`` (an ssv:Enumeration's value, the
    item's name), from the FMU's own type."""
    v = next((v for v in read_fmu_description(fmu).modelVariables if v.name == variable), None)
    if v is None or v.type != "Enumeration" or v.declaredType is None:
        raise UsageError(f"{where}: ssv:Enumeration binds {variable!r}, which is no Enumeration variable of the FMU")
    for candidate in v.declaredType.items:
        if candidate.name == item:
            return int(candidate.value)
    names = ", ".join(repr(candidate.name) for candidate in v.declaredType.items)
    raise UsageError(f"{where}: {item!r} is none of the items of {v.declaredType.name}: {names}")


def read_ssd(ssd: Path) -> System:
    """The system described by ``ssd``; FMU sources are resolved against the .ssd's folder (the
    root of an .ssp archive) and must stay inside it."""
    root = parse_xml(ssd, shown=str(ssd))
    if root.tag != _q("ssd:SystemStructureDescription"):
        raise UsageError(f"{ssd.name}: the root element is {root.tag!r}, not ssd:SystemStructureDescription")
    sysnode = root.find("ssd:System", NS)
    if sysnode is None:
        raise UsageError(f"{ssd.name}: no ssd:System element")
    base = ssd.parent.resolve()
    components, parameters, interfaces, solvers = {}, {}, {}, {}
    for comp in sysnode.findall("ssd:Elements/ssd:Component", NS):
        name = _attribute(comp, "name", f"{ssd.name}: a Component")
        where = f"{ssd.name}: component {name!r}"
        if name in components:
            raise UsageError(f"{where} is defined twice")
        kind = comp.get("type", FMU_TYPE)
        if kind != FMU_TYPE:
            raise UsageError(f"{where}: type {kind!r} is not supported (only {FMU_TYPE})")
        source = _attribute(comp, "source", where)
        path = (base / source).resolve()
        if "://" in source or not path.is_relative_to(base):
            raise UsageError(f"{where}: source {source!r} points outside the system's folder")
        if not path.is_file():
            raise UsageError(f"{where}: source {source!r} does not exist")
        components[name] = str(path)
        implementation = comp.get("implementation", "any")
        chosen = {v: k for k, v in IMPLEMENTATIONS.items()}.get(implementation)
        if chosen is not None:
            interfaces[name] = chosen
        elif implementation != "any":
            raise UsageError(f"{where}: implementation {implementation!r} is not one of {', '.join(IMPLEMENTATIONS.values())} or any")
        for annotation in comp.findall("ssd:Annotations/ssc:Annotation", NS):
            if annotation.get("type") == COSIM_ANNOTATION and annotation.find("cosim:Solver", NS) is not None:
                solvers[name] = _solver(annotation, where)
        for binding in comp.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            if binding.get("source"):
                raise UsageError(f"{where}: parameter files (ParameterBinding source=) are not supported; bind values inline")
            for p in binding.findall("ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS):
                pname = _attribute(p, "name", f"{where}: a Parameter")
                value = [child for child in p if child.tag in {_q(f"ssv:{k}") for k in READ_KINDS}]
                if len(value) != 1:
                    raise UsageError(f"{where}: parameter {pname!r} needs exactly one of {', '.join('ssv:' + k for k in READ_KINDS)}")
                kind = value[0].tag.rpartition("}")[2]
                text, said = value[0].get("value"), f"{where}: parameter {pname!r}"
                if kind == "Enumeration":
                    parameters[f"{name}.{pname}"] = _item_value(str(path), pname, _attribute(value[0], "value", said), said)
                elif kind == "Binary":
                    parameters[f"{name}.{pname}"] = bytes.fromhex(_hex(_attribute(value[0], "value", said), said))
                else:
                    parameters[f"{name}.{pname}"] = _parse_value(kind, text, said)
    if not components:
        raise UsageError(f"{ssd.name}: the system has no components")
    connections = []
    for c in sysnode.findall("ssd:Connections/ssd:Connection", NS):
        ends = [_attribute(c, a, f"{ssd.name}: a Connection") for a in ("startElement", "startConnector", "endElement", "endConnector")]
        for element in (ends[0], ends[2]):
            if element not in components:
                raise UsageError(f"{ssd.name}: connection {ends[0]}.{ends[1]} -> {ends[2]}.{ends[3]}: no component named {element!r}")
        connections.append(Connection(f"{ends[0]}.{ends[1]}", f"{ends[2]}.{ends[3]}"))
    system = System(components=components, connections=connections, parameters=parameters, interfaces=interfaces, solvers=solvers)
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is not None:
        system.start_time = _parse_value("Real", experiment.get("startTime", "0"), f"{ssd.name}: DefaultExperiment startTime")
        if experiment.get("stopTime") is not None:
            system.stop_time = _parse_value("Real", experiment.get("stopTime"), f"{ssd.name}: DefaultExperiment stopTime")
        for annotation in experiment.findall("ssd:Annotations/ssc:Annotation", NS):
            if annotation.get("type") == OSP_ANNOTATION:
                fixed = annotation.find("osp:Algorithm/osp:FixedStepAlgorithm", NS)
                if fixed is not None:
                    system.step = _parse_value("Real", fixed.get("baseStepSize"), f"{ssd.name}: FixedStepAlgorithm baseStepSize")
            elif annotation.get("type") == COSIM_ANNOTATION:
                system.algorithm = _algorithm(annotation, ssd.name)
    return system


@contextlib.contextmanager
def open_system(path: str | Path):
    """Yield the System in ``path``: a .ssp archive, a .ssd file, a folder holding
    SystemStructure.ssd, or one FMU (cosim.master.single: a system of that FMU alone).  An
    archive is extracted, checked entry by entry, into a temporary folder that is removed
    afterwards, also on error.

    Parameters
    ----------
    path : str or Path
        The system's file or folder; it must exist.

    Yields
    ------
    System
        Valid inside the ``with`` block (the FMUs of an archive lie in its temporary folder).
    """
    path = Path(path)
    if not path.exists():
        raise UsageError(f"system {str(path)!r} does not exist")
    if path.is_dir():
        path = path / SSD
        if not path.is_file():
            raise UsageError(f"folder {str(path.parent)!r} holds no {SSD}")
    elif path.suffix.lower() == ".fmu":
        from .single import fmu_system

        yield fmu_system(path)
        return
    elif path.suffix.lower() not in (".ssp", ".ssd"):
        raise UsageError(f"system {str(path)!r}: SYSTEM must be an .fmu, an .ssp archive, an .ssd file or a folder holding {SSD}")
    if path.suffix.lower() != ".ssp":
        yield read_ssd(path)
        return
    work = temporary_folder("cosim-ssp-")
    try:
        extract_archive(path, work, required=SSD)
        yield read_ssd(Path(work) / SSD)
    except UsageError as exc:  # the user's archive, not a temporary folder that is gone by the time they read this
        text = str(exc)
        for inside in (str(Path(work).resolve()), work):
            text = text.replace(inside + "/", f"{path}:").replace(inside, str(path))
        if text == str(exc):
            raise
        raise type(exc)(text) from None
    finally:
        remove_temporary(work)
