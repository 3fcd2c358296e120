"""The FMUs' documentation says what the FMUs do: the variable tables of docs/fmus.md are the built FMUs'
model descriptions, and every parameter's documented rule (its description, its FMI min and max)
is the rule the FMU enforces, read here from the text and tried on the FMU itself."""
import math
import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error

from cosim.toolchain import docs

PAGE = Path(__file__).resolve().parents[1] / "docs" / "fmus.md"


def test_the_documented_tables_are_the_built_fmus_model_descriptions(fmus):
    text = PAGE.read_text(encoding="utf-8")
    assert docs.BEGIN in text and docs.END in text
    written = text.split(docs.BEGIN)[1].split(docs.END)[0].strip()
    assert written == docs.section(fmus).strip(), "run `python -m cosim.toolchain.docs`"


def test_the_tables_list_every_variable_of_every_fmu_once(fmus):
    """The tables leave nothing out: each FMU's variables are in its own table or in the
    first controller's, which the others refer to."""
    section = docs.section(fmus)
    blocks = dict(re.findall(r"\*\*(\w+)\.fmu\*\*\n\n(.*?)(?=\n\*\*|\Z)", section, re.S))
    listed = {name: re.findall(r"^\| `([^`]+)` \|", block, re.M) for name, block in blocks.items()}
    for name, path in fmus.items():
        names = [row[0] for row in docs.variables(path)]
        own = listed[name]
        assert len(own) == len(set(own))
        assert set(own) <= set(names)
        missing = set(names) - set(own)
        assert missing <= set(listed["APIDSMController"]), (name, missing - set(listed["APIDSMController"]))
        for group in {docs._group(n) for n in missing}:
            assert f"`{group}`" in blocks[name], (name, group)


def _parameters(path):
    with zipfile.ZipFile(path) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    for node in root.iter("ScalarVariable"):
        if node.get("causality") == "parameter":
            yield node.get("name"), node[0].tag, node[0].attrib, node.get("description")


def _documented(description, kind):
    """(a value that breaks the rule, the rule's text, a value on its edge that keeps it or None),
    read from the description alone; None when no rule is stated."""
    if m := re.search(r"; (must be > 0)$", description):
        return 0.0, m.group(1), None
    if m := re.search(r"; (must be >= 0)$", description):
        return -1e-9, m.group(1), 0.0
    if m := re.search(r"; (must lie in \(([-\d.e]+), ([-\d.e]+)\))$", description):
        return float(m.group(2)), m.group(1), None
    if m := re.search(r"; (must be an integer in \[(\d+), (\d+)\])$", description):
        return int(m.group(3)) + 1, m.group(1), int(m.group(3))
    assert "must" not in description, description
    return None


@pytest.mark.parametrize("fmu", ["TwoLinkArm", "APIDSMController", "ITSMController", "ANFTSMController"])
def test_every_documented_rule_is_the_rule_the_fmu_enforces(fmus, fmu, new_instance):
    for name, kind, attrib, description in _parameters(fmus[fmu]):
        if kind == "Boolean":
            assert "must" not in description
            continue
        rule = _documented(description, kind)
        if rule is None:  # a real with no stated rule must still be finite
            bad, text, edge = math.inf, "must be a finite real number", None
        else:
            bad, text, edge = rule
        inst = new_instance(fmus[fmu], "doc")
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.set({name: bad})
        with pytest.raises(FMICallException) as info:
            inst.fmu.exitInitializationMode()
        assert info.value.status == fmi2Error
        assert f"parameter {name} = {bad!r} violates the rule: {text}" in inst.log[-1][1], (name, inst.log[-1])
        inst.free()
        if edge is not None:  # the closed edge is inside, and it is the FMI bound the FMU declares
            assert float(attrib["min" if edge == 0.0 else "max"]) == edge, (name, attrib)
            new_instance(fmus[fmu], "edge").initialize({name: edge}).fmu.doStep(0.0, 1e-3)
        else:
            assert "min" not in attrib and "max" not in attrib, (name, attrib)
