"""SSP: the paper's system written as .ssp and read back is the same system and runs the same."""
import zipfile

import pytest
from fmpy import read_model_description

from cosim.master.errors import UsageError
from cosim.master import Master
from cosim.master.ssp import SSD, open_system, ssd_text, write_ssp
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
