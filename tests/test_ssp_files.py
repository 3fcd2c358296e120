"""cosim/master/ssp.py in process, at the edges: each mistake in a system file is one UsageError
naming the file, the element and the rule, word for word; what `cosim export` writes (the values
of its bindings, the masters' step and tolerances) and what it refuses (a name that is no
identifier, an archive not named .ssp, two FMUs of one name, a connection SSP 1.0 cannot carry)."""
import shutil
import xml.etree.ElementTree as ET
import zipfile

import pytest

from cosim.master.errors import UsageError
from cosim.master.ssp import NS, SSD, open_system, read_ssd, ssd_text, write_ssp
from cosim.master.system import Connection, System

HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
        'version="1.0" name="s">')


def ssd(folder, body: str, experiment: str = "") -> str:
    (folder / SSD).write_text(f"{HEAD}<ssd:System name=\"s\">{body}</ssd:System>{experiment}</ssd:SystemStructureDescription>")
    return folder / SSD


def component(name="a", source="a.fmu", bindings="", kind=None) -> str:
    typed = f' type="{kind}"' if kind else ""
    return f'<ssd:Component name="{name}" source="{source}"{typed}>{bindings}</ssd:Component>'


def parameter(name: str, inner: str) -> str:
    return ("<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version=\"1.0\" name=\"p\">"
            f"<ssv:Parameters><ssv:Parameter name=\"{name}\">{inner}</ssv:Parameter></ssv:Parameters></ssv:ParameterSet>"
            "</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>")


@pytest.fixture
def folder(tmp_path, toy_fmus):
    shutil.copy(toy_fmus["Integrator"], tmp_path / "a.fmu")
    shutil.copy(toy_fmus["Gain"], tmp_path / "b.fmu")
    return tmp_path


def refused(path) -> str:
    with pytest.raises(UsageError) as info:
        read_ssd(path)
    return str(info.value)


def elements(*parts) -> str:
    return f"<ssd:Elements>{''.join(parts)}</ssd:Elements>"


def test_each_mistake_of_a_system_file_is_named(folder):
    cases = [
        (elements(component(), component()), "SystemStructure.ssd: component 'a' is defined twice"),
        (elements(component(kind="application/x-other")), "SystemStructure.ssd: component 'a': type 'application/x-other' is not supported "
                                                           "(only application/x-fmu-sharedlibrary)"),
        (elements('<ssd:Component source="a.fmu"/>'), "SystemStructure.ssd: a Component: attribute 'name' is missing"),
        (elements('<ssd:Component name="a"/>'), "SystemStructure.ssd: component 'a': attribute 'source' is missing"),
        (elements(component(source="../x.fmu")), "SystemStructure.ssd: component 'a': source '../x.fmu' points outside the system's folder"),
        (elements(component(source="file://a.fmu")), "SystemStructure.ssd: component 'a': source 'file://a.fmu' points outside the system's folder"),
        (elements(component(source="none.fmu")), "SystemStructure.ssd: component 'a': source 'none.fmu' does not exist"),
        (elements(component(bindings='<ssd:ParameterBindings><ssd:ParameterBinding source="p.ssv"/></ssd:ParameterBindings>')),
         "SystemStructure.ssd: component 'a': parameter files (ParameterBinding source=) are not supported; bind values inline"),
        (elements(component(bindings=parameter("x0", ""))),
         "SystemStructure.ssd: component 'a': parameter 'x0' needs exactly one of ssv:Real, ssv:Integer, ssv:Boolean, ssv:String, ssv:Enumeration, ssv:Binary"),
        (elements(component(bindings=parameter("x0", '<ssv:Real value="1"/><ssv:Real value="2"/>'))),
         "SystemStructure.ssd: component 'a': parameter 'x0' needs exactly one of ssv:Real, ssv:Integer, ssv:Boolean, ssv:String, ssv:Enumeration, ssv:Binary"),
        (elements(component(bindings=parameter("x0", "<ssv:Real/>"))), "SystemStructure.ssd: component 'a': parameter 'x0': the value attribute is missing"),
        (elements(component(bindings=parameter("x0", '<ssv:Real value="one"/>'))),
         "SystemStructure.ssd: component 'a': parameter 'x0': 'one' is not a valid Real"),
        (elements(component(bindings=parameter("n", '<ssv:Integer value="1.5"/>'))),
         "SystemStructure.ssd: component 'a': parameter 'n': '1.5' is not a valid Integer"),
        (elements(component(bindings=parameter("b", '<ssv:Boolean value="yes"/>'))),
         "SystemStructure.ssd: component 'a': parameter 'b': 'yes' is not a valid Boolean"),
        ("<ssd:Elements/>", "SystemStructure.ssd: the system has no components"),
        (elements(component()) + '<ssd:Connections><ssd:Connection startElement="a" startConnector="y" endElement="c" endConnector="u"/>'
         "</ssd:Connections>", "SystemStructure.ssd: connection a.y -> c.u: no component named 'c'"),
        (elements(component()) + '<ssd:Connections><ssd:Connection startElement="c" startConnector="y" endElement="a" endConnector="u"/>'
         "</ssd:Connections>", "SystemStructure.ssd: connection c.y -> a.u: no component named 'c'"),
        (elements(component()) + '<ssd:Connections><ssd:Connection startElement="a" endElement="a" endConnector="u"/></ssd:Connections>',
         "SystemStructure.ssd: a Connection: attribute 'startConnector' is missing"),
    ]
    for body, message in cases:
        assert refused(ssd(folder, body)) == message, body
    experiment = '<ssd:DefaultExperiment startTime="zero"/>'
    assert refused(ssd(folder, elements(component()), experiment)) == "SystemStructure.ssd: DefaultExperiment startTime: 'zero' is not a valid Real"
    experiment = '<ssd:DefaultExperiment stopTime="never"/>'
    assert refused(ssd(folder, elements(component()), experiment)) == "SystemStructure.ssd: DefaultExperiment stopTime: 'never' is not a valid Real"
    step = ('<ssd:DefaultExperiment><ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">'
            '<osp:Algorithm xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"><osp:FixedStepAlgorithm/></osp:Algorithm>'
            '</ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>')
    assert refused(ssd(folder, elements(component()), step)) == "SystemStructure.ssd: FixedStepAlgorithm baseStepSize: the value attribute is missing"
    (folder / SSD).write_text('<?xml version="1.0"?><other/>')
    assert refused(folder / SSD) == "SystemStructure.ssd: the root element is 'other', not ssd:SystemStructureDescription"
    (folder / SSD).write_text(f"{HEAD}</ssd:SystemStructureDescription>")
    assert refused(folder / SSD) == "SystemStructure.ssd: no ssd:System element"


def test_a_good_file_gives_its_components_parameters_and_time_grid(folder):
    bindings = parameter("x0", '<ssv:Real value="2.5"/>')
    gain = parameter("k", '<ssv:Real value="-1"/>')
    step = ('<ssd:DefaultExperiment startTime="0.5" stopTime="3"><ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">'
            '<osp:Algorithm xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"><osp:FixedStepAlgorithm baseStepSize="0.25"/>'
            '</osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>')
    body = elements(component(bindings=bindings), component("b", "b.fmu", gain)) + \
        '<ssd:Connections><ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/></ssd:Connections>'
    system = read_ssd(ssd(folder, body, step))
    assert system.components == {"a": str((folder / "a.fmu").resolve()), "b": str((folder / "b.fmu").resolve())}
    assert system.parameters == {"a.x0": 2.5, "b.k": -1.0} and system.connections == [Connection("a.y", "b.u")]
    assert (system.start_time, system.stop_time, system.step) == (0.5, 3.0, 0.25)
    plain = read_ssd(ssd(folder, elements(component())))
    assert (plain.start_time, plain.stop_time, plain.step) == (0.0, 10.0, 1e-3)  # no DefaultExperiment: the System's own
    booleans = read_ssd(ssd(folder, elements(component(bindings=parameter("b", '<ssv:Boolean value="1"/>')))))
    assert booleans.parameters == {"a.b": True}
    texts = read_ssd(ssd(folder, elements(component(bindings=parameter("s", '<ssv:String value="x y"/>')))))
    assert texts.parameters == {"a.s": "x y"}
    numbers = read_ssd(ssd(folder, elements(component(bindings=parameter("n", '<ssv:Integer value="-7"/>')))))
    assert numbers.parameters == {"a.n" : -7} and type(numbers.parameters["a.n"]) is int


def test_a_system_path_is_a_file_of_a_known_kind_or_a_folder_with_an_ssd(tmp_path):
    for path, message in ((tmp_path / "none.ssp", f"system {str(tmp_path / 'none.ssp')!r} does not exist"),
                          (tmp_path, f"folder {str(tmp_path)!r} holds no {SSD}")):
        with pytest.raises(UsageError) as info:
            with open_system(path):
                pass
        assert str(info.value) == message
    (tmp_path / "x.txt").write_text("")
    with pytest.raises(UsageError) as info:
        with open_system(tmp_path / "x.txt"):
            pass
    assert str(info.value) == (f"system {str(tmp_path / 'x.txt')!r}: SYSTEM must be an .fmu, an .ssp archive, an .ssd file or a folder "
                               f"holding {SSD}")


def test_an_archives_mistake_is_named_inside_the_archive_not_in_a_temporary_folder(folder, tmp_path):
    archive = tmp_path / "bad.ssp"
    ssd(folder, elements(component(source="resources/none.fmu")))
    with zipfile.ZipFile(archive, "w") as z:
        z.write(folder / SSD, SSD)
    with pytest.raises(UsageError) as info:
        with open_system(archive):
            pass
    assert str(info.value) == "SystemStructure.ssd: component 'a': source 'resources/none.fmu' does not exist"


def test_export_writes_each_value_as_it_reads_back_and_the_masters_step(folder, tmp_path):
    system = System(components={"a": str(folder / "a.fmu"), "b": str(folder / "b.fmu")}, connections=[Connection("a.y", "b.u")],
                    parameters={"a.x0": 0.1, "b.k": 3}, start_time=0.0, stop_time=2.0, step=0.005)
    out = write_ssp(system, tmp_path / "x.ssp", name="my_system")
    with zipfile.ZipFile(out) as z:
        assert sorted(z.namelist()) == [SSD, "resources/a.fmu", "resources/b.fmu"]
        assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in z.infolist())
        text = z.read(SSD).decode()
    assert text.startswith('<?xml version="1.0" encoding="UTF-8"?>\n') and text.endswith("\n")
    root = ET.fromstring(text)
    assert root.get("name") == "my_system" and root.find("ssd:System", NS).get("name") == "my_system"
    values = {p.get("name"): p[0].get("value") for p in root.iter("{http://ssp-standard.org/SSP1/SystemStructureParameterValues}Parameter")}
    assert values == {"x0": "0.1", "k": "3.0"}  # the Gain's k is a Real: 3 written as the Real it is
    fixed = next(root.iter(f"{{{NS['oms']}}}FixedStepMaster"))
    assert (fixed.get("stepSize"), fixed.get("absoluteTolerance"), fixed.get("relativeTolerance")) == ("0.005", "0.0001", "0.0001")
    with open_system(out) as back:
        assert back.parameters == {"a.x0": 0.1, "b.k": 3.0} and back.step == 0.005 and back.stop_time == 2.0
    assert write_ssp(system, tmp_path / "UPPER.SSP").is_file()


def test_export_refuses_what_an_ssp_cannot_hold(folder, tmp_path, toy_fmus, foreign3):
    system = System(components={"a": str(folder / "a.fmu")}, connections=[])
    for call, message in ((lambda: write_ssp(system, tmp_path / "x.zip"), f"--out {str(tmp_path / 'x.zip')!r}: an SSP archive must end in .ssp"),
                          (lambda: ssd_text(system, {"a": "a.fmu"}, "1st"),
                           "system name '1st' must be an identifier (a letter, then letters, digits or _)")):
        with pytest.raises(UsageError) as info:
            call()
        assert str(info.value) == message
    (tmp_path / "other").mkdir()
    shutil.copy(toy_fmus["Gain"], tmp_path / "other" / "a.fmu")
    twins = System(components={"a": str(folder / "a.fmu"), "b": str(tmp_path / "other" / "a.fmu")}, connections=[])
    with pytest.raises(UsageError) as info:
        write_ssp(twins, tmp_path / "t.ssp")
    assert str(info.value) == "two different FMUs are both named 'a.fmu'"
    same = System(components={"a": str(folder / "a.fmu"), "b": str(folder / "a.fmu")}, connections=[])
    assert write_ssp(same, tmp_path / "same.ssp").is_file()  # one FMU twice: one file
    arrays = System(components={"x": str(foreign3["Types3"]), "y": str(foreign3["Types3"])},
                    connections=[Connection("x.vector_out", "y.vector_in")])
    with pytest.raises(UsageError) as info:
        write_ssp(arrays, tmp_path / "v.ssp")
    assert str(info.value) == ("cannot write the connection x.vector_out -> y.vector_in into an SSP: x.vector_out is an array, which SSP 1.0 "
                               "connectors do not carry (Real, Integer, Boolean, String, Enumeration and Binary scalars do); run the "
                               "system from the command line or the Python API instead")
    assert not (tmp_path / "v.ssp").exists()
