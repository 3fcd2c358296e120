"""SSP: the paper's system written as .ssp and read back is the same system and runs the same."""
import zipfile

import pytest
from fmi_helpers import REFERENCE_FMUS
from fmpy import read_model_description

from cosim.master import Master
from cosim.master.errors import UsageError
from cosim.master.ssp import SSD, open_system, ssd_text, write_ssp
from cosim.master.system import Connection, System
from cosim.paper.system import paper_system


@pytest.fixture
def paper(fmus, fmu_dir):
    system = paper_system("itsm", fmu_dir)
    system.stop_time, system.step = 0.3, 5e-4
    system.parameters.update({"plant.m2": 1.8, "plant.substeps": 2, "controller.d": 0.6, "plant.disturbance": False})
    return system


def test_an_exported_archive_reads_back_as_the_same_system(paper, tmp_path):
    out = write_ssp(paper, tmp_path / "paper.ssp")
    with zipfile.ZipFile(out) as z:
        assert set(z.namelist()) == {SSD, "resources/TwoLinkArm.fmu", "resources/ITSMController.fmu"}
        assert '<ssd:System name="system"' in z.read(SSD).decode()  # the default name
    with open_system(out) as back:
        assert back.connections == paper.connections
        assert (back.start_time, back.stop_time, back.step) == (0.0, 0.3, 5e-4)
        for instance, path in paper.components.items():
            assert open(back.components[instance], "rb").read() == open(path, "rb").read()
            md = read_model_description(path)
            parse = {"Real": float, "Integer": int, "Boolean": lambda text: text == "true"}
            for v in md.modelVariables:
                if v.causality == "parameter":  # every parameter bound: the override, else the start value
                    expected = paper.parameters.get(f"{instance}.{v.name}", parse[v.type](v.start))
                    assert back.parameters[f"{instance}.{v.name}"] == expected, v.name
        assert back.parameters["plant.m2"] == 1.8 and back.parameters["plant.substeps"] == 2
        assert back.parameters["plant.disturbance"] is False and back.parameters["controller.external_reference"] is False
        extracted = back.components["plant"]
    assert not __import__("os").path.exists(extracted)  # the temporary folder is gone


def test_the_archive_runs_exactly_as_the_built_in_system(paper, tmp_path):
    with Master(paper) as m:
        direct = m.run()
    with open_system(write_ssp(paper, tmp_path / "p.ssp")) as back, Master(back) as m:
        from_file = m.run()
    assert from_file.columns == direct.columns and from_file.rows == direct.rows


def test_the_system_name_must_be_an_identifier_and_the_step_is_written_for_omsimulator_too(paper):
    with pytest.raises(UsageError, match=r"system name 'paper-itsm' must be an identifier"):
        ssd_text(paper, {i: f"resources/{i}.fmu" for i in paper.components}, name="paper-itsm")
    text = ssd_text(paper, {i: f"resources/{i}.fmu" for i in paper.components}, name="paper_itsm")
    assert 'name="paper_itsm"' in text and '<osp:FixedStepAlgorithm baseStepSize="0.0005"' in text
    assert '<ssc:Annotation type="org.openmodelica">' in text and '<oms:FixedStepMaster description="oms-ma" stepSize="0.0005"' in text


def test_a_bare_ssd_and_a_folder_are_read_too(paper, tmp_path):
    (tmp_path / "fmus").mkdir()
    sources = {}
    for instance, path in paper.components.items():
        target = tmp_path / "fmus" / f"{instance}.fmu"
        target.write_bytes(open(path, "rb").read())
        sources[instance] = f"fmus/{instance}.fmu"
    (tmp_path / SSD).write_text(ssd_text(paper, sources))
    for where in (tmp_path / SSD, tmp_path):
        with open_system(where) as back:
            assert back.components["plant"] == str((tmp_path / "fmus" / "plant.fmu").resolve())


def _ssd_with(paper, tmp_path, edit):
    sources = {i: f"resources/{i}.fmu" for i in paper.components}
    (tmp_path / "resources").mkdir(exist_ok=True)
    for instance, path in paper.components.items():
        (tmp_path / "resources" / f"{instance}.fmu").write_bytes(open(path, "rb").read())
    (tmp_path / SSD).write_text(edit(ssd_text(paper, sources)))
    return tmp_path / SSD


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda t: t.replace('source="resources/plant.fmu"', 'source="resources/gone.fmu"'), "'resources/gone.fmu' does not exist"),
        (lambda t: t.replace('source="resources/plant.fmu"', 'source="../../etc/passwd"'), "points outside the system's folder"),
        (lambda t: t.replace('endElement="plant"', 'endElement="arm"', 1), "no component named 'arm'"),
        (lambda t: t.replace('<ssv:Real value="1.8" />', '<ssv:Real value="heavy" />'), "'heavy' is not a valid Real"),
        (lambda t: t.replace("<ssd:System ", "<ssd:Sys ").replace("</ssd:System>", "</ssd:Sys>"), "no ssd:System"),
        (lambda t: t.replace("</ssd:SystemStructureDescription>", ""), "not well-formed XML"),
    ],
)
def test_a_broken_system_file_is_refused_with_the_culprit_named(paper, tmp_path, edit, words):
    ssd = _ssd_with(paper, tmp_path, edit)
    with pytest.raises(UsageError, match=None) as info:
        with open_system(ssd):
            pass
    assert words in str(info.value)


def test_a_mismatching_override_in_the_file_is_caught_by_the_master(paper, tmp_path):
    ssd = _ssd_with(paper, tmp_path, lambda t: t.replace('<ssv:Parameter name="m2">', '<ssv:Parameter name="m3">'))
    with open_system(ssd) as back:
        with pytest.raises(UsageError, match="no variable 'm3'"):
            Master(back)


def test_the_ssd_has_what_ssp_1_0_asks_for_and_what_the_other_masters_read(paper):
    """Element by element against SSP 1.0 (SystemStructureDescription, System, Elements, Component
    of type application/x-fmu-sharedlibrary, a typed Connector per FMU input and output,
    ParameterSet version 1.0, Connections, DefaultExperiment) and the annotations libcosim
    (OSP FixedStepAlgorithm) and OMSimulator (FixedStepMaster) take the step from."""
    from xml.etree import ElementTree as ET

    from fmpy import read_model_description

    from cosim.master.ssp import NS, ssd_text

    paper.parameters.update({"plant.m2": 1.8, "plant.substeps": 3, "controller.external_reference": False})
    root = ET.fromstring(ssd_text(paper, {n: f"resources/{n}.fmu" for n in paper.components}, "paper"))
    def q(tag):
        prefix, name = tag.split(":")
        return f"{{{NS[prefix]}}}{name}"

    assert root.tag == q("ssd:SystemStructureDescription") and root.get("version") == "1.0" and root.get("name") == "paper"
    system = root.find("ssd:System", NS)
    assert system.get("name") == "paper"
    components = system.findall("ssd:Elements/ssd:Component", NS)
    assert [c.get("name") for c in components] == list(paper.components)
    kinds = {"Real": "ssc:Real", "Integer": "ssc:Integer", "Boolean": "ssc:Boolean", "String": "ssc:String"}
    for comp in components:
        assert comp.get("type") == "application/x-fmu-sharedlibrary" and comp.get("source") == f"resources/{comp.get('name')}.fmu"
        md = read_model_description(paper.components[comp.get("name")])
        expected = [(v.name, v.causality, kinds[v.type]) for v in md.modelVariables if v.causality in ("input", "output")]
        got = [(c.get("name"), c.get("kind"), next(iter(c)).tag) for c in comp.findall("ssd:Connectors/ssd:Connector", NS)]
        assert sorted(got) == sorted((n, k, q(t)) for n, k, t in expected)
        (pset,) = comp.findall("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet", NS)
        assert pset.get("version") == "1.0" and pset.get("name") == f"{comp.get('name')}-parameters"
        bound = {p.get("name"): (next(iter(p)).tag, next(iter(p)).get("value")) for p in pset.findall("ssv:Parameters/ssv:Parameter", NS)}
        if comp.get("name") == "plant":
            assert bound["m2"] == (q("ssv:Real"), "1.8") and bound["substeps"] == (q("ssv:Integer"), "3")
        else:
            assert bound["external_reference"] == (q("ssv:Boolean"), "false")
    connections = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
                   for c in system.findall("ssd:Connections/ssd:Connection", NS)]
    assert connections == [(*c.src.split(".", 1), *c.dst.split(".", 1)) for c in paper.connections]
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert (float(experiment.get("startTime")), float(experiment.get("stopTime"))) == (paper.start_time, paper.stop_time)
    osp = experiment.find("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert float(osp.get("baseStepSize")) == paper.step
    oms = system.find("ssd:Annotations/ssc:Annotation[@type='org.openmodelica']/oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", NS)
    assert float(oms.get("stepSize")) == paper.step


FEEDTHROUGH = REFERENCE_FMUS / "Feedthrough.fmu"


@pytest.mark.skipif(not FEEDTHROUGH.is_file(), reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")
def test_string_connectors_are_declared_only_where_connected_for_omsimulator_reports_each_as_an_error():
    system = System(components={"a": str(FEEDTHROUGH), "b": str(FEEDTHROUGH)},
                    connections=[Connection("a.Float64_continuous_output", "b.Float64_continuous_input")], stop_time=0.2, step=0.1)
    text = ssd_text(system, {"a": "resources/a.fmu", "b": "resources/b.fmu"})
    assert "String_input" not in text and "String_output" not in text and 'name="Int32_output"' in text
    system.connections.append(Connection("a.String_output", "b.String_input"))
    text = ssd_text(system, {"a": "resources/a.fmu", "b": "resources/b.fmu"})
    assert text.count('name="String_output"') == 1 and text.count('name="String_input"') == 1  # a's output, b's input


def schema_problems(text: str) -> list[str]:
    """What SSP 1.0's own schema (FMPy's copy of SystemStructureDescription.xsd) finds wrong in an SSD."""
    import os

    import fmpy
    etree = pytest.importorskip("lxml.etree", reason="lxml validates the SSD against SSP 1.0's schema")
    schema = etree.XMLSchema(file=os.path.join(os.path.dirname(fmpy.__file__), "ssp", "schema", "SystemStructureDescription.xsd"))
    return [] if schema.validate(etree.fromstring(text.encode())) else [str(e) for e in schema.error_log]


def test_the_ssd_is_valid_by_ssp_1_0s_schema(paper):
    assert schema_problems(ssd_text(paper, {n: f"resources/{n}.fmu" for n in paper.components}, "paper")) == []


@pytest.mark.skipif(not FEEDTHROUGH.is_file(), reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")
def test_an_enumeration_connection_and_binding_go_through_an_ssp_and_run(tmp_path):
    """Feedthrough's Enumeration (its type Option, items "Option 1" = 1 and "Option 2" = 2): a
    connector naming the type, the SSD's Enumerations holding the FMU's items, a binding by the
    item's number; read back, and run: b's output is a's input."""
    from xml.etree import ElementTree as ET

    from cosim.master.ssp import NS

    system = System(components={"a": str(FEEDTHROUGH), "b": str(FEEDTHROUGH)},
                    connections=[Connection("a.Enumeration_output", "b.Enumeration_input")],
                    parameters={"a.Enumeration_input": 2}, stop_time=0.2, step=0.1)
    text = ssd_text(system, {"a": "resources/a.fmu", "b": "resources/b.fmu"})
    assert schema_problems(text) == []
    root = ET.fromstring(text)
    connector = root.find("ssd:System/ssd:Elements/ssd:Component[@name='b']/ssd:Connectors/ssd:Connector[@name='Enumeration_input']", NS)
    assert [(child.tag.rpartition("}")[2], child.get("name")) for child in connector] == [("Enumeration", "Option")]
    (option,) = root.findall("ssd:Enumerations/ssc:Enumeration", NS)
    assert option.get("name") == "Option"
    assert [(i.get("name"), i.get("value")) for i in option.findall("ssc:Item", NS)] == [("Option 1", "1"), ("Option 2", "2")]
    (bound,) = root.find("ssd:System/ssd:Elements/ssd:Component[@name='a']//ssv:Parameter[@name='Enumeration_input']", NS)
    assert (bound.tag.rpartition("}")[2], bound.get("value")) == ("Integer", "2")  # the item's number, as OMSimulator reads it

    archive = write_ssp(system, tmp_path / "e.ssp")
    with open_system(archive) as read:
        assert read.parameters["a.Enumeration_input"] == 2 and read.connections == system.connections
        with Master(read) as master:
            result = master.run()
    assert result.column("b.Enumeration_output")[-1] == 2 and result.column("a.Enumeration_output")[0] == 2


@pytest.mark.skipif(not FEEDTHROUGH.is_file(), reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")
def test_an_enumeration_value_that_is_no_item_is_refused_naming_the_items(tmp_path):
    system = System(components={"a": str(FEEDTHROUGH)}, connections=[], parameters={"a.Enumeration_input": 3}, stop_time=0.2, step=0.1)
    with pytest.raises(UsageError, match=r"^a.Enumeration_input: 3 is none of the items of Option: 'Option 1' \(1\), 'Option 2' \(2\)$"):
        write_ssp(system, tmp_path / "e.ssp")
    assert list(tmp_path.iterdir()) == []
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "a.fmu").write_bytes(FEEDTHROUGH.read_bytes())
    system.parameters["a.Enumeration_input"] = 1
    by_name = ssd_text(system, {"a": "a.fmu"}).replace('<ssv:Integer value="1" />', '<ssv:Enumeration value="{}" name="Option" />')
    assert by_name.count("ssv:Enumeration") == 1 and schema_problems(by_name.format("Option 2")) == []
    (bad / SSD).write_text(by_name.format("Option 2"))  # another tool's binding, by the item's name (SSP 1.0's way)
    with open_system(bad) as read:
        assert read.parameters["a.Enumeration_input"] == 2
    (bad / SSD).write_text(by_name.format("Option 9"))
    with pytest.raises(UsageError, match=r"parameter 'Enumeration_input': 'Option 9' is none of the items of Option: 'Option 1', 'Option 2'"):
        with open_system(bad):
            pass


@pytest.mark.skipif(not FEEDTHROUGH.is_file(), reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")
def test_an_enumeration_is_set_by_its_items_name_too_and_a_wrong_name_gets_the_items():
    from cosim.master.errors import UsageError as Refused

    system = System(components={"a": str(FEEDTHROUGH)}, connections=[], parameters={"a.Enumeration_input": "Option 2"},
                    stop_time=0.2, step=0.1)
    with Master(system) as master:
        assert master.run().column("a.Enumeration_output") == [2, 2, 2]
    system.parameters["a.Enumeration_input"] = "Option 9"
    with pytest.raises(Refused, match=r"^cannot set 'a.Enumeration_input' to 'Option 9': Enumeration 'a.Enumeration_input' takes one of "
                                      r"its items 'Option 1' \(1\), 'Option 2' \(2\), or a whole number$"):
        Master(system)


def test_a_binary_connection_and_binding_go_through_an_ssp_and_run(foreign3, tmp_path):
    """Types3's Binary (FMI 3.0): ssc:Binary connectors, an ssv:Binary binding in hexadecimal,
    read back as the bytes; b's output holds them two steps on (each Types3 delays by one)."""
    types3 = str(foreign3["Types3"])
    system = System(components={"a": types3, "b": types3}, connections=[Connection("a.Binary_out", "b.Binary_in")],
                    parameters={"a.Binary_in": b"\x00\xffcosim"}, stop_time=0.3, step=0.1)
    text = ssd_text(system, {"a": "resources/a.fmu", "b": "resources/b.fmu"})
    assert schema_problems(text) == []
    assert '<ssv:Binary value="00ff636f73696d" />' in text and text.count("<ssc:Binary />") == 4  # each FMU's input and output
    with open_system(write_ssp(system, tmp_path / "b.ssp")) as read, Master(read) as master:
        assert read.parameters["a.Binary_in"] == b"\x00\xffcosim"
        result = master.run()
    assert result.column("b.Binary_out")[-1] == b"\x00\xffcosim"

