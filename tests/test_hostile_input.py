"""Untrusted archives and XML: refused with a clear message before anything runs; nothing is
written outside the extraction folder, and the temporary folders are gone afterwards."""
import tempfile
import zipfile
from pathlib import Path

import pytest
from archives import zipped as archive

from cosim.master import Master
from cosim.master.errors import UsageError
from cosim.master.ssp import SSD, open_system
from cosim.master.system import System

ENTITY_XXE = b'<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY secret SYSTEM "file:///etc/passwd">]>\n<fmiModelDescription>&secret;</fmiModelDescription>\n'
DOCTYPE_ONLY = b'<?xml version="1.0"?>\n<!DOCTYPE fmiModelDescription>\n<fmiModelDescription/>\n'  # a DTD, no entity: refused too
ENTITY_BOMB = (b'<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY a "aaaaaaaaaa">' + b"".join(
    f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">'.encode() for i in range(8)) + b']>\n<fmiModelDescription>&i;</fmiModelDescription>\n')


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """Temporary folders go to sandbox/tmp; the escape targets would land in sandbox/."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    yield tmp_path
    assert list(tmp.iterdir()) == [], "a temporary folder was left behind"
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "tmp" and not p.name.endswith((".fmu", ".ssp", ".ssd"))) == []


def good_fmu_entries(fmus):
    with zipfile.ZipFile(fmus["TwoLinkArm"]) as z:
        return {name: z.read(name) for name in z.namelist()}


def load(path):
    Master(System(components={"x": str(path)}, connections=[])).close()


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda e, d: archive(d / "up.fmu", {**e, "../escaped.txt": b"x"}), "entry '../escaped.txt' leaves the extraction folder"),
        (lambda e, d: archive(d / "deep.fmu", {**e, "resources/../../escaped.txt": b"x"}), "leaves the extraction folder"),
        (lambda e, d: archive(d / "abs.fmu", {**e, str(d / "escaped.txt"): b"x"}), "is an absolute path"),
        (lambda e, d: archive(d / "link.fmu", e, symlinks=[("resources/link", str(d))]), "entry 'resources/link' is a symbolic link"),
        (lambda e, d: (d / "text.fmu").write_text("not a zip") and d / "text.fmu", "not a zip archive"),
        (lambda e, d: archive(d / "empty.fmu", {"resources/x.txt": b"x"}), "holds no modelDescription.xml"),
        (lambda e, d: archive(d / "xxe.fmu", {**e, "modelDescription.xml": ENTITY_XXE}), "declares a DTD or entities"),
        (lambda e, d: archive(d / "bomb.fmu", {**e, "modelDescription.xml": ENTITY_BOMB}), "declares a DTD or entities"),
        (lambda e, d: archive(d / "dtd.fmu", {**e, "modelDescription.xml": DOCTYPE_ONLY}), "declares a DTD or entities (DTDForbidden)"),
        (lambda e, d: archive(d / "drive.fmu", {**e, "C:/escaped.txt": b"x"}), "entry 'C:/escaped.txt' is an absolute path"),
        (lambda e, d: archive(d / "back.fmu", {**e, "\\escaped.txt": b"x"}), "entry '\\\\escaped.txt' is an absolute path"),
        (lambda e, d: archive(d / "dots.fmu", {**e, "resources\\..\\..\\escaped.txt": b"x"}), "leaves the extraction folder"),
    ],
)
def test_a_hostile_fmu_is_refused_before_anything_runs(fmus, sandbox, make, words):
    path = make(good_fmu_entries(fmus), sandbox)
    with pytest.raises(UsageError) as info:
        load(path)
    assert words in str(info.value) and "instance 'x'" in str(info.value)
    assert not (sandbox / "escaped.txt").exists()


def test_a_good_fmu_loads_and_runs_in_the_sandbox(fmus, sandbox):
    """The control case of the hostile ones: the same archive, rewritten without a hostile entry,
    loads, runs like the original and leaves nothing behind (the sandbox fixture checks that)."""
    copy = archive(sandbox / "good.fmu", good_fmu_entries(fmus))
    results = []
    for path in (copy, fmus["TwoLinkArm"]):
        with Master(System(components={"x": str(path)}, connections=[], stop_time=0.01)) as master:
            results.append(master.run().rows)
    assert results[0] == results[1] and len(results[0]) == 11


SSD_TEXT = (b'<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
            b'version="1.0" name="s"><ssd:System name="s"><ssd:Elements/></ssd:System></ssd:SystemStructureDescription>')


@pytest.mark.parametrize(
    "entries, words",
    [
        ({SSD: SSD_TEXT, "../escaped.txt": b"x"}, "leaves the extraction folder"),
        ({"resources/a.fmu": b"x"}, "holds no SystemStructure.ssd"),
        ({SSD: ENTITY_XXE}, "declares a DTD or entities"),
        ({SSD: ENTITY_BOMB}, "declares a DTD or entities"),
        ({SSD: SSD_TEXT}, "the system has no components"),
    ],
)
def test_a_hostile_ssp_is_refused_and_its_folder_removed(sandbox, entries, words):
    path = archive(sandbox / "bad.ssp", entries)
    with pytest.raises(UsageError, match=None) as info:
        with open_system(path):
            pass
    assert words in str(info.value)
    assert not (sandbox / "escaped.txt").exists()


def test_validate_refuses_hostile_xml_before_fmpy_reads_it(fmus, sandbox):
    from cosim.master.validate import problems

    path = archive(sandbox / "xxe.fmu", {**good_fmu_entries(fmus), "modelDescription.xml": ENTITY_XXE})
    found, _ = problems(path)
    assert len(found) == 1 and "declares a DTD or entities" in found[0]


def test_temporary_folders_are_registered_until_removed_and_all_removed_in_an_emergency(sandbox):
    from cosim.master import archive as arc

    kept, gone = arc.temporary_folder("cosim-test-"), arc.temporary_folder("cosim-test-")
    assert {kept, gone} <= arc._LIVE
    arc.remove_temporary(gone)
    assert gone not in arc._LIVE and not Path(gone).exists()
    arc.remove_all_temporary()
    assert kept not in arc._LIVE and not Path(kept).exists()
