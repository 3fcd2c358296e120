"""Archives whose directory is intact but whose bytes are damaged (a download cut or bit-flipped
in transit): every command says so in one line naming the file and the damaged entry, and the
API raises ConfigurationError; no traceback, nothing half-extracted left behind."""
import zipfile
import zlib

import pytest
from archives import damaged_copy

from cosim.master import ConfigurationError, simulate
from cosim.master.archive import extract_archive

pytestmark = pytest.mark.slow  # starts processes of its own

ENTRIES = ("modelDescription.xml", "binaries/linux64/TwoLinkArm.so")


@pytest.fixture(params=[(e, h) for e in ENTRIES for h in ("deflate", "crc")], ids=lambda p: f"{p[1]}-{p[0].split('/')[-1]}")
def damaged(request, fmus, tmp_path):
    entry, how = request.param
    return damaged_copy(fmus["TwoLinkArm"], tmp_path / "TwoLinkArm.fmu", entry, how), entry


def expected(path, entry):
    return f"{str(path)!r}: entry {entry!r} is damaged ("


def test_the_damage_is_real(damaged):
    path, entry = damaged
    with zipfile.ZipFile(path) as z, pytest.raises((zipfile.BadZipFile, zlib.error)):
        z.read(entry)


def test_every_command_names_the_file_and_the_damaged_entry_in_one_line(cosim, damaged, tmp_path):
    path, entry = damaged
    work = tmp_path / "work"
    work.mkdir()
    for args, shown in ((["run", path, "--stop-time", "0.01"], path), (["export", "--fmu", f"arm={path}", "--out", "x.ssp"], path)):
        done = cosim(*args, cwd=work)
        lines = done.stderr.strip().splitlines()
        assert done.returncode != 0 and len(lines) == 1, done.stderr
        assert expected(shown, entry) in lines[0] and "Traceback" not in done.stderr
    done = cosim("validate", path, cwd=work)
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 2 and lines[0] == f"{path}: 1 error" and lines[1].startswith(f"  - error: {expected(path, entry)}")
    assert sorted(p.name for p in work.iterdir()) == []


def test_an_ssp_holding_a_damaged_fmu_names_the_archive_and_the_fmu_within(cosim, damaged, tmp_path):
    path, entry = damaged
    ssd = ('<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
           'version="1.0" name="s"><ssd:System name="s"><ssd:Elements><ssd:Component name="arm" source="resources/arm.fmu"/>'
           '</ssd:Elements></ssd:System></ssd:SystemStructureDescription>')
    archive = tmp_path / "holding.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.write(path, "resources/arm.fmu")
    done = cosim("run", archive.name, cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1, done.stderr
    assert f"'holding.ssp:resources/arm.fmu': entry {entry!r} is damaged (" in lines[0]


def test_a_damaged_ssp_entry_is_named_too(cosim, fmus, tmp_path):
    from cosim.master.ssp import write_ssp
    from cosim.paper.system import paper_system

    system = paper_system("apidsm", fmus["TwoLinkArm"].parent)
    good = write_ssp(system, tmp_path / "good.ssp")
    bad = damaged_copy(good, tmp_path / "bad.ssp", "resources/TwoLinkArm.fmu", "crc")
    done = cosim("run", bad.name, cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1 and lines[0].startswith(f"cosim: error: {expected('bad.ssp', 'resources/TwoLinkArm.fmu')}")


def test_the_api_raises_configuration_error(damaged, tmp_path):
    path, entry = damaged
    with pytest.raises(ConfigurationError, match=f"entry '{entry}' is damaged"):
        simulate(path, stop_time=0.01)
    target = tmp_path / "out"
    target.mkdir()
    with pytest.raises(ConfigurationError, match=f"entry '{entry}' is damaged"):
        extract_archive(path, target)
