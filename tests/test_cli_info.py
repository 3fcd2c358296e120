"""`cosim info FMU`: each variable with its causality, type, unit and start, the default
experiment, and the platforms the FMU's binaries are for, checked against the archive and its
modelDescription.xml read here with the standard library alone."""
import zipfile
from xml.etree import ElementTree

import pytest
from fmi_helpers import REFERENCE_FMUS

pytestmark = pytest.mark.slow


def description(fmu):
    root = ElementTree.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
    variables = []
    for sv in root.iter("ScalarVariable"):  # FMI 2.0
        typed = next(iter(sv))
        variables.append((sv.get("name"), sv.get("causality", "local"), typed.tag, typed.get("unit", ""), typed.get("start", "")))
    for child in root.find("ModelVariables") if root.get("fmiVersion", "").startswith("3") else ():
        variables.append((child.get("name"), child.get("causality", "local"), child.tag, child.get("unit", ""), child.get("start", "")))
    return root, variables


@pytest.mark.parametrize("which", ["ours 2.0", "ours 3.0", "Feedthrough"])
def test_info_lists_every_variable_the_experiment_and_the_platforms(which, fmus, fmus3, cosim, tmp_path):
    fmu = {"ours 2.0": fmus["TwoLinkArm"], "ours 3.0": fmus3["TwoLinkArm"], "Feedthrough": REFERENCE_FMUS / "Feedthrough.fmu"}[which]
    if not fmu.is_file():
        pytest.skip(f"the Reference FMUs are not at {REFERENCE_FMUS}")
    done = cosim("info", str(fmu), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    root, variables = description(fmu)
    assert lines[0].startswith(f"{fmu.name}: FMI {root.get('fmiVersion')}, co-simulation")
    identifier = next(e for e in root if e.tag == "CoSimulation").get("modelIdentifier")
    folders = sorted({n.split("/")[1] for n in zipfile.ZipFile(fmu).namelist()
                      if n.startswith("binaries/") and n.rsplit("/", 1)[-1] in (identifier + ".so", identifier + ".dll", identifier + ".dylib")})
    (said,) = [line for line in lines if line.startswith("  binaries for:       ")]
    assert [part.split(" (")[0] for part in said.split(":       ")[1].split("), ")] == folders, said  # each with its machine
    assert any(line.startswith("  runs here:          yes (") for line in lines), lines  # every one of these runs here: the tests run them
    experiment = root.find("DefaultExperiment")
    if experiment is not None and experiment.get("stopTime"):
        (said,) = [line for line in lines if line.startswith("  default experiment:")]
        assert f"stop {experiment.get('stopTime')}" in said, said
    assert f"{len(variables)} variables:" in lines
    table = lines[lines.index(f"{len(variables)} variables:") + 2:]
    assert len(table) == len(variables)
    for line, (name, causality, kind, unit, start) in zip(table, variables):
        words = line.split()
        assert words[0] == name and words[1] == causality, line
        assert words[2].startswith(kind), line
        if unit:
            assert unit in words, line
        if start:
            assert start in line, line


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("interfaces", [None, "me"])
def test_info_shows_the_model_exchange_interface_as_the_description_declares_it(cosim, tmp_path, version, interfaces):
    """BouncingBall (both interfaces, or model exchange alone): its states and event indicators
    counted from the XML here (FMI 2.0's attributes, FMI 3.0's ContinuousStateDerivative and
    EventIndicator elements) and how a run picks the interface."""
    import reference_build

    fmu = reference_build.built("BouncingBall", version, interfaces)
    root, _ = description(fmu)
    if version == 2:
        states, indicators = len(root.find("ModelStructure/Derivatives")), int(root.get("numberOfEventIndicators"))
    else:
        states, indicators = len(root.findall("ModelStructure/ContinuousStateDerivative")), len(root.findall("ModelStructure/EventIndicator"))
    done = cosim("info", str(fmu), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith(f"{fmu.name}: FMI {root.get('fmiVersion')}, {'model exchange' if interfaces else 'co-simulation and model exchange'}")
    (said,) = [line for line in lines if line.startswith("  model exchange:     ")]
    me = next(e for e in root if e.tag == "ModelExchange")  # FMI 2.0 says it the other way round
    needs = me.get("completedIntegratorStepNotNeeded", "false") != "true" if version == 2 else me.get("needsCompletedIntegratorStep") == "true"
    assert said.startswith(f"  model exchange:     {states} continuous states, {indicators} event indicator{'s' * (indicators != 1)}"
                           f"{', needs CompletedIntegratorStep' if needs else ''} (")
    assert ("runs as model exchange" if interfaces else "runs with --interface me") in said


def test_info_refuses_what_is_no_fmu_by_name(cosim, tmp_path):
    (tmp_path / "x.fmu").write_text("not a zip")
    for name, words in (("missing.fmu", "no such FMU file"), ("x.fmu", "is not an FMU: not a zip archive")):
        done = cosim("info", name, cwd=tmp_path)
        assert done.returncode == 1 and words in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
